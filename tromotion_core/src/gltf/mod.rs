//! glTF 2.0 import (with the `gltf` crate): skins become skeletons, animations
//! become clips, skinned primitives become [`SkinnedVertices`]es.
//!
//! - A skeleton holds the skin's joints **and their non-joint ancestors** up to
//!   the scene root (as joints with identity inverse bind matrices), so
//!   model space is the glTF scene-root space. Joints keep skin order where the
//!   hierarchy allows it; [`ImportedSkeleton::skin_joints`] maps skin joint
//!   indices to skeleton joints.
//! - **Animated nodes that are no joint** (a prop or weapon under a hand, a
//!   camera, a light, a rigid part) join the skeletons as joints too, with
//!   their ancestors: those of the skeletons holding their nearest ancestor,
//!   else the first skeleton (identity inverse binds; skinning ignores
//!   them). Their channels become tracks; engines write them like joints.
//! - An animation becomes one clip per skeleton it animates. Morph-weight
//!   channels become the clip's float curves named
//!   [`crate::morph_curve_name`]`(node, target)` (on the skeleton skinning
//!   the mesh, or holding the joint above a rigid mesh). Channels nothing can
//!   carry (a file without skins, weights of a mesh without targets) are
//!   reported as [`ImportWarning`]s. A clip's duration is the animation's last
//!   key over all its channels.
//! - Skinned vertices keep their bind-pose (mesh-local) positions; the skinned
//!   mesh node's own transform is ignored, as the glTF spec requires. JOINTS_0
//!   indices are remapped to skeleton joints.
//! - Quaternions are used as stored (not renormalised), as glTF viewers do.
//!
//! Entry points: [`import_file`] and [`import_slice`] (the importer reads
//! external buffers itself), [`import_slice_with_resolver`] (the caller reads
//! them), [`GltfSource`] (parse once, read the external buffers the parsed
//! document names however the engine reads files, then import), and
//! [`import_parsed`] / [`import_document`] (a document and buffers an
//! engine's own glTF loader already has: the file is parsed once in all).

mod accessor;
mod animation;
mod dequantize;
mod error;
mod external;
mod hierarchy;
mod mesh;
mod quantize;
mod scene;
mod shells;

pub use dequantize::dequantize_glb;
pub use quantize::{quantize_glb, QuantizedType};
pub use error::{ImportError, ImportWarning};
pub use scene::{Evaluation, SceneEvaluator, SkinMatrices};
pub use shells::shell_distances;

use crate::math::{GlamBackend, MathBackend};
use crate::{Clip, Interpolation, Skeleton, SkinnedVertices};
use std::path::{Path, PathBuf};

/// Upper bound on elements read from one accessor (guards against absurd counts).
pub(crate) const MAX_ACCESSOR_ELEMENTS: usize = 1 << 26;

/// Import limits.
#[derive(Clone, Debug)]
pub struct ImportOptions {
    /// Largest file accepted, in bytes (default 256 MiB); also the limit of
    /// each external buffer.
    pub max_file_bytes: u64,
    /// Read external buffers outside the model's folder too (`..`, absolute
    /// paths, symbolic links that leave the folder). Default false: a
    /// `.gltf` from an untrusted source can only read files beside it or
    /// below. Buffers are read from regular files only, up to their declared
    /// length, either way.
    pub allow_buffers_outside_model_folder: bool,
}

impl Default for ImportOptions {
    fn default() -> Self {
        Self { max_file_bytes: 256 << 20, allow_buffers_outside_model_folder: false }
    }
}

/// A skin imported as a skeleton.
#[derive(Clone, Debug)]
pub struct ImportedSkeleton<M: MathBackend = GlamBackend> {
    /// The glTF skin index.
    pub skin_index: usize,
    /// The skin's name (or `skin_<index>`).
    pub name: String,
    /// The runtime skeleton (skin joints plus their non-joint ancestors).
    pub skeleton: Skeleton<M>,
    /// Skeleton joint index of each skin joint, in skin order.
    pub skin_joints: Vec<u16>,
    /// glTF node index of each skeleton joint.
    pub joint_nodes: Vec<usize>,
}

/// An animation imported for one skeleton.
#[derive(Clone, Debug)]
pub struct ImportedClip<M: MathBackend = GlamBackend> {
    /// The animation's name (or `animation_<index>`).
    pub name: String,
    /// The glTF animation index.
    pub animation_index: usize,
    /// Index into [`GltfImport::skeletons`].
    pub skeleton: usize,
    /// The clip.
    pub clip: Clip<M>,
    /// Number of glTF channels imported into this clip.
    pub channel_count: usize,
    /// Interpolation modes used by those channels.
    pub interpolations: Vec<Interpolation>,
    /// Size in bytes of the glTF key data behind this clip: the sum, over the
    /// distinct sampler input and output accessors of the channels imported
    /// into it, of each accessor's tightly packed data size (count ×
    /// components × component size, not its buffer view's length). An
    /// accessor shared by several samplers (typically the key times) counts
    /// once. Compare with [`Clip::memory_bytes`].
    pub source_accessor_bytes: usize,
}

/// A skinned primitive.
#[derive(Clone, Debug)]
pub struct ImportedMesh<M: MathBackend = GlamBackend> {
    /// The glTF node carrying the mesh.
    pub node: usize,
    /// The node's name.
    pub node_name: String,
    /// The glTF mesh index.
    pub mesh_index: usize,
    /// The primitive index within the mesh.
    pub primitive_index: usize,
    /// Index into [`GltfImport::skeletons`].
    pub skeleton: usize,
    /// Bind-pose vertices, JOINTS_0 remapped to skeleton joint indices.
    pub mesh: SkinnedVertices<M>,
    /// Its morph targets, if it has any (apply with
    /// [`crate::MorphedSkinningJob`]; the weights are the clips' curves named
    /// [`crate::morph_curve_name`]`(node_name, target)`).
    pub morph_targets: Option<crate::MorphTargets<M>>,
}

/// Everything imported from one glTF file.
#[derive(Clone, Debug)]
pub struct GltfImport<M: MathBackend = GlamBackend> {
    /// One per glTF skin, in glTF order.
    pub skeletons: Vec<ImportedSkeleton<M>>,
    /// One per (animation, skeleton it animates), in animation order.
    pub clips: Vec<ImportedClip<M>>,
    /// Skinned primitives, in node then primitive order.
    pub meshes: Vec<ImportedMesh<M>>,
    /// What was skipped or changed.
    pub warnings: Vec<ImportWarning>,
    /// Every glTF node, by glTF index.
    pub nodes: Vec<ImportedNode>,
    /// Root nodes of the default scene (the first scene when none is marked default).
    pub scene_roots: Vec<usize>,
    /// Every node whose mesh has morph targets (skinned or not), with the
    /// targets' names in order: their weights are the clips' curves named
    /// [`crate::morph_curve_name`]`(name, target)`.
    pub morph_nodes: Vec<MorphNode>,
}

/// A node whose mesh has morph targets.
#[derive(Clone, Debug, PartialEq)]
pub struct MorphNode {
    /// The glTF node index.
    pub node: usize,
    /// The node's (deduplicated) name.
    pub name: String,
    /// Target names in weight order (`extras.targetNames`, else indices).
    pub targets: Vec<String>,
    /// The mesh's default weights (`mesh.weights`, else 0).
    pub default_weights: Vec<f32>,
}

/// A glTF node, for tools that need the whole scene (not only skeletons).
#[derive(Clone, Debug, PartialEq)]
pub struct ImportedNode {
    /// The node name (`node_<index>` when unnamed).
    pub name: String,
    /// The parent node.
    pub parent: Option<usize>,
    /// Local rest translation.
    pub translation: [f32; 3],
    /// Local rest rotation `(x, y, z, w)`.
    pub rotation: [f32; 4],
    /// Local rest scale.
    pub scale: [f32; 3],
    /// The glTF mesh on this node.
    pub mesh: Option<usize>,
    /// The glTF skin used by the mesh.
    pub skin: Option<usize>,
}

impl<M: MathBackend> GltfImport<M> {
    /// The clip named `name` for skeleton `skeleton`.
    pub fn clip(&self, skeleton: usize, name: &str) -> Option<&ImportedClip<M>> {
        self.clips.iter().find(|c| c.skeleton == skeleton && c.name == name)
    }
}

/// Imports a `.glb` or `.gltf` file; external buffers are read relative to it.
pub fn import_file<M: MathBackend>(path: impl AsRef<Path>, options: &ImportOptions) -> Result<GltfImport<M>, ImportError> {
    let path = path.as_ref();
    let bytes = read_model(path, options)?;
    import_slice(&bytes, path.parent(), options)
}

/// The bytes of the model file at `path`, read once and never past
/// [`ImportOptions::max_file_bytes`] (a device or an endless stream stops at
/// the limit). Pass them to [`import_slice`] with the file's folder, e.g. to
/// hash or cache the file without reading it twice.
pub fn read_model(path: &Path, options: &ImportOptions) -> Result<Vec<u8>, ImportError> {
    use crate::bounded_read::{read_bounded, BoundedReadError};
    read_bounded(path, options.max_file_bytes).map_err(|e| match e {
        BoundedReadError::Io(source) => ImportError::Io { path: path.to_owned(), source },
        BoundedReadError::TooLarge { read } => ImportError::TooLarge { path: path.to_owned(), size: read, limit: options.max_file_bytes },
    })
}

/// Imports glTF or GLB bytes. `base` is the directory external buffer URIs are
/// relative to (`None`: only GLB-embedded and `data:` buffers are allowed).
pub fn import_slice<M: MathBackend>(bytes: &[u8], base: Option<&Path>, options: &ImportOptions) -> Result<GltfImport<M>, ImportError> {
    import_bytes(bytes, base, None, options)
}

/// Imports glTF or GLB bytes, reading external buffer URIs through `resolve`
/// (e.g. an engine's asset reader): it gets the URI as written in the file and
/// returns the bytes or a reason. `data:` URIs and GLB blobs need no resolver.
pub fn import_slice_with_resolver<M: MathBackend>(
    bytes: &[u8],
    resolve: &mut dyn FnMut(&str) -> Result<Vec<u8>, String>,
    options: &ImportOptions,
) -> Result<GltfImport<M>, ImportError> {
    import_bytes(bytes, None, Some(resolve), options)
}

fn import_bytes<M: MathBackend>(
    bytes: &[u8],
    base: Option<&Path>,
    resolve: Option<&mut dyn FnMut(&str) -> Result<Vec<u8>, String>>,
    options: &ImportOptions,
) -> Result<GltfImport<M>, ImportError> {
    let source = GltfSource::parse(bytes, options)?;
    match resolve {
        None => {
            // External buffers from the model's folder, bounded (see `external`).
            let lengths: Vec<(String, usize)> = source.document.buffers().filter_map(|b| match b.source() {
                ::gltf::buffer::Source::Uri(uri) if !uri.starts_with("data:") => Some((uri.to_owned(), b.length())),
                _ => None,
            }).collect();
            let mut read = |uri: &str| {
                let length = lengths.iter().filter(|(u, _)| u == uri).map(|l| l.1).max().unwrap_or(0);
                external::read_external_buffer(base, uri, length, options.max_file_bytes, options.allow_buffers_outside_model_folder)
            };
            source.import(&mut read)
        }
        Some(resolve) => source.import(resolve),
    }
}

/// A glTF or GLB file parsed once (its JSON document and GLB binary chunk),
/// before its external buffers are read. For an engine that reads files its
/// own way (asynchronously, through an asset server): parse, read
/// [`GltfSource::external_uris`], then [`GltfSource::import`] — one parse of
/// the JSON in all.
pub struct GltfSource {
    document: ::gltf::Document,
    blob: Option<Vec<u8>>,
}

impl GltfSource {
    /// Parses glTF or GLB bytes with the importer's limits and checks (the
    /// same as [`import_slice`]).
    pub fn parse(bytes: &[u8], options: &ImportOptions) -> Result<Self, ImportError> {
        if bytes.len() as u64 > options.max_file_bytes {
            return Err(ImportError::TooLarge { path: PathBuf::from("<memory>"), size: bytes.len() as u64, limit: options.max_file_bytes });
        }
        // The gltf crate computes `length - 12` unchecked for a GLB header (a panic
        // in debug builds when the declared length is below the header size).
        if let Some(header) = bytes.strip_prefix(b"glTF").and_then(|rest| rest.get(4..8)) {
            let length = u32::from_le_bytes([header[0], header[1], header[2], header[3]]);
            if length < 12 {
                return Err(::gltf::Error::Binary(::gltf::binary::Error::Length { length, length_read: bytes.len() }).into());
            }
        }
        let ::gltf::Gltf { document, blob } = ::gltf::Gltf::from_slice_without_validation(bytes)?;
        // gltf-json's validation indexes `accessors` with a primitive's POSITION
        // index before checking it (a panic when out of range): check it first.
        let mut json = document.into_json();
        // KHR_mesh_quantization (integer vertex attributes) is read by the
        // mesh import; the gltf crate does not know it, so it is taken off
        // the required list before the crate validates the rest.
        json.extensions_required.retain(|e| e != "KHR_mesh_quantization");
        for (m, mesh) in json.meshes.iter().enumerate() {
            for (p, primitive) in mesh.primitives.iter().enumerate() {
                let position = primitive.attributes.get(&::gltf::json::validation::Checked::Valid(::gltf::json::mesh::Semantic::Positions));
                if position.is_some_and(|index| index.value() >= json.accessors.len()) {
                    let path = ::gltf::json::Path::new().field("meshes").index(m).field("primitives").index(p).field("attributes").key("POSITION");
                    return Err(::gltf::Error::Validation(vec![(path, ::gltf::json::validation::Error::IndexOutOfBounds)]).into());
                }
            }
        }
        let document = ::gltf::Document::from_json(json)?;
        // External buffers must not escape the limit either.
        for buffer in document.buffers() {
            if buffer.length() as u64 > options.max_file_bytes {
                return Err(ImportError::TooLarge { path: PathBuf::from(format!("<buffer {}>", buffer.index())), size: buffer.length() as u64, limit: options.max_file_bytes });
            }
        }
        Ok(Self { document, blob })
    }

    /// The parsed document.
    pub fn document(&self) -> &::gltf::Document {
        &self.document
    }

    /// The URIs of the buffers that are neither the GLB binary chunk nor
    /// `data:` URIs, as written in the file, in buffer order.
    pub fn external_uris(&self) -> impl Iterator<Item = &str> + '_ {
        external_uris(&self.document)
    }

    /// Imports the parsed file. External buffers come from `resolve` (the
    /// URI as written in the file → its bytes, or why not), called once per
    /// external buffer in buffer order; the GLB chunk and `data:` URIs need
    /// no resolver.
    pub fn import<M: MathBackend>(&self, resolve: &mut dyn FnMut(&str) -> Result<Vec<u8>, String>) -> Result<GltfImport<M>, ImportError> {
        import_parsed(&self.document, self.blob.as_deref(), resolve)
    }
}

/// The URIs of `document`'s buffers that are neither the GLB binary chunk
/// nor `data:` URIs, as written in the file, in buffer order (what a
/// resolver will be asked for).
pub fn external_uris(document: &::gltf::Document) -> impl Iterator<Item = &str> + '_ {
    document.buffers().filter_map(|buffer| match buffer.source() {
        ::gltf::buffer::Source::Uri(uri) if !uri.starts_with("data:") => Some(uri),
        _ => None,
    })
}

/// Imports a document parsed elsewhere (e.g. by an engine's own glTF
/// loader) with its GLB binary chunk `blob`: like [`GltfSource::import`].
/// The caller is responsible for having parsed it safely (`gltf`'s validating
/// parse, or [`GltfSource::parse`]).
pub fn import_parsed<M: MathBackend>(document: &::gltf::Document, blob: Option<&[u8]>, resolve: &mut dyn FnMut(&str) -> Result<Vec<u8>, String>) -> Result<GltfImport<M>, ImportError> {
    // `None`: the GLB binary chunk, borrowed.
    let mut owned: Vec<Option<Vec<u8>>> = Vec::with_capacity(document.buffers().len());
    for buffer in document.buffers() {
        owned.push(match buffer.source() {
            ::gltf::buffer::Source::Bin => None,
            ::gltf::buffer::Source::Uri(uri) if !uri.starts_with("data:") => Some(resolve(uri).map_err(|reason| ImportError::ExternalBuffer { uri: uri.to_owned(), reason })?),
            source => Some(::gltf::buffer::Data::from_source_and_blob(source, None, &mut None)?.0),
        });
    }
    let mut buffers: Vec<&[u8]> = Vec::with_capacity(owned.len());
    for data in &owned {
        buffers.push(match data {
            Some(data) => data,
            None => blob.ok_or(::gltf::Error::MissingBlob)?,
        });
    }
    import_document(document, &buffers)
}

/// Imports a parsed document whose buffers are already read: `buffers[i]`
/// holds the bytes of glTF buffer `i` (what an engine's own glTF loader has
/// after reading a file, e.g. Bevy's, so the file is read and parsed only
/// once). Each buffer must be at least as long as the file declares.
pub fn import_document<M: MathBackend>(document: &::gltf::Document, buffers: &[&[u8]]) -> Result<GltfImport<M>, ImportError> {
    for buffer in document.buffers() {
        let actual = buffers.get(buffer.index()).map_or(0, |data| data.len());
        if actual < buffer.length() {
            return Err(::gltf::Error::BufferLength { buffer: buffer.index(), expected: buffer.length(), actual }.into());
        }
    }
    let mut warnings = Vec::new();
    let nodes = hierarchy::NodeTree::new(document)?;
    let skeletons = hierarchy::import_skeletons::<M>(document, buffers, &nodes, &mut warnings)?;
    let clips = animation::import_clips::<M>(document, buffers, &skeletons, &nodes, &mut warnings)?;
    let meshes = mesh::import_meshes::<M>(document, buffers, &skeletons, &nodes, &mut warnings)?;
    let scene_roots = document
        .default_scene()
        .or_else(|| document.scenes().next())
        .map(|scene| scene.nodes().map(|n| n.index()).collect())
        .unwrap_or_default();
    let nodes: Vec<ImportedNode> = document
        .nodes()
        .map(|node| {
            let i = node.index();
            let (translation, rotation, scale) = nodes.locals[i];
            ImportedNode {
                name: nodes.names[i].clone(),
                parent: nodes.parents[i],
                translation,
                rotation,
                scale,
                mesh: node.mesh().map(|m| m.index()),
                skin: node.skin().map(|s| s.index()),
            }
        })
        .collect();
    let morph_nodes = document
        .nodes()
        .filter_map(|node| {
            let mesh = node.mesh()?;
            let count = mesh.primitives().next().map_or(0, |p| p.morph_targets().len());
            let default_weights = (0..count).map(|t| mesh.weights().and_then(|w| w.get(t)).copied().unwrap_or(0.0)).collect();
            (count > 0).then(|| MorphNode { node: node.index(), name: nodes[node.index()].name.clone(), targets: animation::target_names(&mesh, count), default_weights })
        })
        .collect();
    Ok(GltfImport { skeletons, clips, meshes, warnings, nodes, scene_roots, morph_nodes })
}
