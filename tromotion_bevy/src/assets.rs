//! Assets: a glTF file imported by TroMotion (skeletons and clips, shared by
//! every character spawned from it) and state machines authored in RON.
//!
//! Which glTF data comes from where, and why: the crate docs
//! ("Where the data comes from").

use bevy::asset::io::Reader;
use bevy::asset::{Asset, AssetLoader, AssetPath, LoadContext};
use bevy::gltf::extensions::{ErasedGltfExtensionHandler, GltfExtensionHandler};
use bevy::gltf::GltfLoaderSettings;
use bevy::reflect::TypePath;
use std::collections::VecDeque;
use std::sync::Arc;
use tromotion_core::gltf::{external_uris, import_document, import_parsed, GltfImport, GltfSource, ImportError, ImportOptions, ImportWarning};
use tromotion_core::motion_matching::{DatabaseFileError, MotionDatabase, MAX_DATABASE_FILE_BYTES};
use tromotion_core::state_machine::{RonError, StateMachineDefinition};
use tromotion_core::{Clip, Skeleton};

/// A glTF file as TroMotion sees it: one skeleton per skin and its clips (the
/// glTF's animation names are the clip names). Load it from the same path as
/// the Bevy `Gltf`: `asset_server.load::<TroMotionGltf>("character.glb")` —
/// Bevy picks the loader by the requested asset type — or as a sub-asset of
/// Bevy's own load, [`TroMotionGltf::sub_asset`] (see the module docs for
/// which to use).
#[derive(Asset, TypePath, Debug, Clone)]
pub struct TroMotionGltf {
    /// Everything imported (skeletons, clips, meshes, nodes, warnings).
    pub import: Arc<GltfImport>,
    /// Per skeleton: the skeleton, shared.
    pub skeletons: Vec<Arc<Skeleton>>,
    /// Per skeleton: its clips, shared.
    pub clips: Vec<Arc<[Clip]>>,
}

impl TroMotionGltf {
    /// The label of the sub-asset [`TroMotionGltfExtension`] adds to Bevy's
    /// glTF loads.
    pub const LABEL: &'static str = "TroMotion";

    /// Wraps an import.
    pub fn new(import: GltfImport) -> Self {
        let skeletons = import.skeletons.iter().map(|s| Arc::new(s.skeleton.clone())).collect();
        let clips = (0..import.skeletons.len())
            .map(|s| import.clips.iter().filter(|c| c.skeleton == s).map(|c| c.clip.clone()).collect::<Vec<_>>().into())
            .collect();
        Self { import: Arc::new(import), skeletons, clips }
    }

    /// `path#TroMotion`: the [`TroMotionGltf`] made during Bevy's own glTF
    /// load of `path` (like `GltfAssetLabel::Scene(0).from_asset(path)`).
    pub fn sub_asset<'a>(path: impl Into<AssetPath<'a>>) -> AssetPath<'static> {
        path.into().into_owned().with_label(Self::LABEL)
    }
}

/// Why a glTF file could not be loaded by TroMotion.
#[derive(Debug, thiserror::Error)]
pub enum GltfLoadError {
    /// Reading the file failed.
    #[error("cannot read the glTF: {0}")]
    Io(#[from] std::io::Error),
    /// Import failed.
    #[error(transparent)]
    Import(#[from] ImportError),
}

/// Loads [`TroMotionGltf`] from `.glb` / `.gltf` (external buffers through the
/// asset server): one parse of the file.
#[derive(Default, TypePath)]
pub struct TroMotionGltfLoader;

impl AssetLoader for TroMotionGltfLoader {
    type Asset = TroMotionGltf;
    type Settings = ();
    type Error = GltfLoadError;

    async fn load(&self, reader: &mut dyn Reader, _settings: &(), load_context: &mut LoadContext<'_>) -> Result<TroMotionGltf, GltfLoadError> {
        // At most the import's size limit (and one byte more, to tell).
        let limit = ImportOptions::default().max_file_bytes;
        let bytes = read_at_most(reader, limit).await?;
        if bytes.len() as u64 > limit {
            return Err(ImportError::TooLarge { path: load_context.path().path().to_owned(), size: bytes.len() as u64, limit }.into());
        }
        // One parse; the parsed document names the external buffers, read
        // here through the asset server (in buffer order, as the import asks
        // for them).
        let source = GltfSource::parse(&bytes, &ImportOptions::default())?;
        drop(bytes);
        let uris: Vec<String> = source.external_uris().map(str::to_owned).collect();
        let mut external: VecDeque<(String, Result<Vec<u8>, String>)> = VecDeque::with_capacity(uris.len());
        for uri in uris {
            let data = match load_context.path().resolve_embed_str(&uri) {
                Ok(path) => load_context.read_asset_bytes(AssetPath::clone(&path)).await.map_err(|e| e.to_string()),
                Err(e) => Err(e.to_string()),
            };
            external.push_back((uri, data));
        }
        let mut resolve = |uri: &str| match external.pop_front() {
            Some((read, data)) if read == uri => data,
            _ => Err(format!("'{uri}' was not read")),
        };
        let import = source.import(&mut resolve)?;
        for warning in ImportWarning::summarize(&import.warnings) {
            bevy::log::warn!("{}: {warning}", load_context.path());
        }
        Ok(TroMotionGltf::new(import))
    }

    fn extensions(&self) -> &[&str] {
        // None: picked only by asset type (`load::<TroMotionGltf>("x.glb")`), so
        // labeled loads such as `x.glb#Scene0` keep going to Bevy's glTF loader.
        &[]
    }
}

/// A Bevy glTF loader extension (registered by [`crate::TroMotionPlugin`]):
/// during Bevy's load of a glTF file with at least one skin for which
/// `#TroMotion` was requested (a live handle: other loads cost nothing), imports it with
/// the core from the document Bevy parsed and the buffers Bevy read, and adds
/// the result as the sub-asset `#TroMotion` ([`TroMotionGltf::LABEL`]). A
/// file whose buffers are all inside it (GLB chunk, `data:` URIs) is imported
/// at once; one with external buffers when Bevy has read them (at its first
/// mesh primitive; a file with external buffers and no mesh gets no
/// `#TroMotion`). Import errors are logged; the sub-asset is then missing.
#[derive(Clone, Default)]
pub struct TroMotionGltfExtension {
    /// Nothing (more) to do for this load.
    done: bool,
}

impl TroMotionGltfExtension {
    fn add(load_context: &mut LoadContext<'_>, import: Result<GltfImport, ImportError>) {
        match import {
            Ok(import) => {
                for warning in ImportWarning::summarize(&import.warnings) {
                    bevy::log::warn!("{}: {warning}", load_context.path());
                }
                load_context.add_labeled_asset(TroMotionGltf::LABEL.to_owned(), TroMotionGltf::new(import));
            }
            Err(e) => bevy::log::error!("{}: no #{}: {e}", load_context.path(), TroMotionGltf::LABEL),
        }
    }
}

impl GltfExtensionHandler for TroMotionGltfExtension {
    fn dyn_clone(&self) -> Box<dyn ErasedGltfExtensionHandler> {
        Box::new(self.clone())
    }

    fn on_root(&mut self, load_context: &mut LoadContext<'_>, gltf: &bevy::gltf::gltf::Gltf, _settings: &GltfLoaderSettings) {
        // Only when someone asked for `#TroMotion` (a live handle), and only
        // for files with a skin: other loads cost nothing.
        self.done = gltf.skins().len() == 0 || !load_context.has_labeled_asset(TroMotionGltf::LABEL);
        if self.done || external_uris(&gltf.document).next().is_some() {
            return;
        }
        // Every buffer is in the file: import now (Bevy's parse, the GLB chunk).
        let import = import_parsed(&gltf.document, gltf.blob.as_deref(), &mut |uri| Err(format!("'{uri}' is external")));
        Self::add(load_context, import);
        self.done = true;
    }

    fn on_gltf_primitive(
        &mut self,
        load_context: &mut LoadContext<'_>,
        gltf_document: &bevy::gltf::gltf::Gltf,
        _gltf_mesh: &bevy::gltf::gltf::Mesh,
        _gltf_primitive: &bevy::gltf::gltf::Primitive,
        buffer_data: &[Vec<u8>],
        _custom_vertex_attributes: &bevy::platform::collections::HashMap<Box<str>, bevy::mesh::MeshVertexAttribute>,
        _gltf_mesh_on_skinned_nodes: bool,
        _gltf_mesh_on_non_skinned_nodes: bool,
        _user_mesh: &mut Option<bevy::mesh::Mesh>,
    ) -> impl bevy::tasks::ConditionalSendFuture<Output = ()> {
        // External buffers: the first primitive is the first hook that has
        // the buffers Bevy read.
        if !self.done {
            self.done = true;
            let buffers: Vec<&[u8]> = buffer_data.iter().map(Vec::as_slice).collect();
            Self::add(load_context, import_document(&gltf_document.document, &buffers));
        }
        async {}
    }
}
/// A state machine definition loaded from a `.sm.ron` file. It is bound to a
/// character's skeleton and clips when the character is bound (and again on
/// every hot reload).
#[derive(Asset, TypePath, Debug, Clone)]
pub struct StateMachineAsset {
    /// The parsed definition.
    pub definition: Arc<StateMachineDefinition>,
    /// The file it came from.
    pub path: String,
    /// The motion databases its `MotionMatching(...)` states name, read from
    /// next to the file (`.mmdb`, see `tromotion mm-build`), by name.
    pub databases: Vec<(String, Arc<MotionDatabase>)>,
    /// Clips the machine plays besides the glTF's own, on its skeleton
    /// (e.g. retargeted motion capture a motion database was built from).
    pub extra_clips: Arc<[Clip]>,
}

impl StateMachineAsset {
    /// A machine with no motion databases.
    pub fn new(definition: Arc<StateMachineDefinition>, path: impl Into<String>) -> Self {
        Self { definition, path: path.into(), databases: Vec::new(), extra_clips: Arc::from(Vec::new()) }
    }
    /// With `clips` besides the glTF's (by name; the glTF's win a clash).
    pub fn with_extra_clips(mut self, clips: Vec<Clip>) -> Self {
        self.extra_clips = clips.into();
        self
    }
    /// With `databases` (name as the machine writes it, database).
    pub fn with_databases(mut self, databases: Vec<(String, Arc<MotionDatabase>)>) -> Self {
        self.databases = databases;
        self
    }
}

/// At most `limit + 1` bytes of `reader` (one past the limit, so the caller
/// can tell a file over it without reading all of a huge file or a device).
pub(crate) async fn read_at_most(reader: &mut dyn Reader, limit: u64) -> std::io::Result<Vec<u8>> {
    use bevy::tasks::futures_lite::AsyncReadExt;
    let mut bytes = Vec::new();
    AsyncReadExt::read_to_end(&mut AsyncReadExt::take(reader, limit.saturating_add(1)), &mut bytes).await?;
    Ok(bytes)
}

/// A motion-matching database file (`.mmdb`, written by `tromotion mm-build`),
/// read by [`MotionDatabaseLoader`] (state machines load the ones they name).
#[derive(Asset, TypePath, Debug, Clone)]
pub struct MotionDatabaseAsset(pub Arc<MotionDatabase>);

/// Loads [`MotionDatabaseAsset`] from `.mmdb`, reading at most
/// [`MAX_DATABASE_FILE_BYTES`] (a corrupted or truncated file is a typed error).
#[derive(Default, TypePath)]
pub struct MotionDatabaseLoader;

impl AssetLoader for MotionDatabaseLoader {
    type Asset = MotionDatabaseAsset;
    type Settings = ();
    type Error = DatabaseFileError;

    async fn load(&self, reader: &mut dyn Reader, _settings: &(), load_context: &mut LoadContext<'_>) -> Result<MotionDatabaseAsset, DatabaseFileError> {
        let path = load_context.path().to_string();
        let bytes = read_at_most(reader, MAX_DATABASE_FILE_BYTES).await.map_err(|e| DatabaseFileError::Io { path: path.clone(), message: e.to_string() })?;
        if bytes.len() as u64 > MAX_DATABASE_FILE_BYTES {
            return Err(DatabaseFileError::TooLarge { path, limit: MAX_DATABASE_FILE_BYTES });
        }
        Ok(MotionDatabaseAsset(Arc::new(MotionDatabase::from_bytes(&bytes)?)))
    }

    fn extensions(&self) -> &[&str] {
        &["mmdb"]
    }
}

/// Loads [`StateMachineAsset`] from `.sm.ron`.
#[derive(Default, TypePath)]
pub struct StateMachineLoader;

/// Why a state machine file could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum StateMachineLoadError {
    /// Reading the file failed.
    #[error("cannot read the state machine: {0}")]
    Io(#[from] std::io::Error),
    /// Not a valid definition (syntax, schema), with line and column.
    #[error(transparent)]
    Ron(#[from] RonError),
    /// A motion database it names could not be read.
    #[error("{machine}: {source}")]
    Database {
        /// The machine file.
        machine: String,
        /// Why.
        source: DatabaseFileError,
    },
}

impl AssetLoader for StateMachineLoader {
    type Asset = StateMachineAsset;
    type Settings = ();
    type Error = StateMachineLoadError;

    async fn load(&self, reader: &mut dyn Reader, _settings: &(), load_context: &mut LoadContext<'_>) -> Result<StateMachineAsset, StateMachineLoadError> {
        // At most one byte past the RON size limit is read (a device or a
        // huge file cannot exhaust memory); the limit and UTF-8 are checked
        // with the file's position in the error.
        let bytes = read_at_most(reader, tromotion_core::ron_file::MAX_RON_BYTES as u64).await?;
        let path = load_context.path().to_string();
        let text = tromotion_core::ron_file::text_from_bytes(bytes, &path)?;
        let definition = StateMachineDefinition::from_ron(&text, &path)?;
        // The databases it names, from next to it (bounded reads by the
        // `.mmdb` loader; a reload of one reloads the machine).
        let mut databases = Vec::new();
        for name in definition.motion_databases() {
            let fail = |source| StateMachineLoadError::Database { machine: path.clone(), source };
            let file = MotionDatabase::path_for_machine(load_context.path().path(), &name).map_err(fail)?;
            let asset_path = AssetPath::from_path_buf(file.clone()).with_source(load_context.path().source().clone_owned());
            let loaded = load_context.load_builder().load_value::<MotionDatabaseAsset>(asset_path).await.map_err(|e| {
                fail(DatabaseFileError::Io { path: file.display().to_string(), message: e.to_string() })
            })?;
            databases.push((name, loaded.take().0));
        }
        Ok(StateMachineAsset::new(Arc::new(definition), path).with_databases(databases))
    }

    fn extensions(&self) -> &[&str] {
        &["sm.ron"]
    }
}
