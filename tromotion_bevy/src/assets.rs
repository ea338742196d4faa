//! Assets: a glTF file imported by TroMotion (skeletons and clips, shared by
//! every character spawned from it) and state machines authored in RON.

use bevy::asset::io::Reader;
use bevy::asset::{Asset, AssetLoader, AssetPath, LoadContext};
use bevy::reflect::TypePath;
use std::collections::HashMap;
use std::sync::Arc;
use tromotion_core::gltf::{import_slice_with_resolver, GltfImport, ImportError, ImportOptions};
use tromotion_core::state_machine::{RonError, StateMachineDefinition};
use tromotion_core::{Clip, Skeleton};

/// A glTF file as TroMotion sees it: one skeleton per skin and its clips (the
/// glTF's animation names are the clip names). Load it from the same path as
/// the Bevy `Gltf`: `asset_server.load::<TroMotionGltf>("character.glb")` —
/// Bevy picks the loader by the requested asset type.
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
    /// Wraps an import.
    pub fn new(import: GltfImport) -> Self {
        let skeletons = import.skeletons.iter().map(|s| Arc::new(s.skeleton.clone())).collect();
        let clips = (0..import.skeletons.len())
            .map(|s| import.clips.iter().filter(|c| c.skeleton == s).map(|c| c.clip.clone()).collect::<Vec<_>>().into())
            .collect();
        Self { import: Arc::new(import), skeletons, clips }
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
/// asset server).
#[derive(Default, TypePath)]
pub struct TroMotionGltfLoader;

impl AssetLoader for TroMotionGltfLoader {
    type Asset = TroMotionGltf;
    type Settings = ();
    type Error = GltfLoadError;

    async fn load(&self, reader: &mut dyn Reader, _settings: &(), load_context: &mut LoadContext<'_>) -> Result<TroMotionGltf, GltfLoadError> {
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes).await?;
        // Collect external buffer URIs, read them through the asset server,
        // then import with a resolver over what was read.
        let mut external: HashMap<String, Result<Vec<u8>, String>> = HashMap::new();
        if let Ok(parsed) = gltf_uris(&bytes) {
            for uri in parsed {
                let path = load_context.path().resolve_embed_str(&uri).map_err(|e| e.to_string());
                let data = match path {
                    Ok(p) => load_context.read_asset_bytes(AssetPath::clone(&p)).await.map_err(|e| e.to_string()),
                    Err(e) => Err(e),
                };
                external.insert(uri, data);
            }
        }
        let mut resolve = |uri: &str| external.get(uri).cloned().unwrap_or_else(|| Err(format!("'{uri}' was not read")));
        let import = import_slice_with_resolver(&bytes, &mut resolve, &ImportOptions::default())?;
        for warning in &import.warnings {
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

/// External (non-`data:`) buffer URIs of a glTF / GLB file.
fn gltf_uris(bytes: &[u8]) -> Result<Vec<String>, ()> {
    let json: &[u8] = if bytes.starts_with(b"glTF") {
        // GLB: the JSON chunk follows the 12-byte header and 8-byte chunk header.
        let len = bytes.get(12..16).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize).ok_or(())?;
        bytes.get(20..20 + len).ok_or(())?
    } else {
        bytes
    };
    #[derive(serde::Deserialize)]
    struct Buffer {
        uri: Option<String>,
    }
    #[derive(serde::Deserialize)]
    struct Root {
        #[serde(default)]
        buffers: Vec<Buffer>,
    }
    let root: Root = serde_json::from_slice(json).map_err(|_| ())?;
    Ok(root.buffers.into_iter().filter_map(|b| b.uri).filter(|u| !u.starts_with("data:")).collect())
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
    /// Not valid UTF-8.
    #[error("{0}: the file is not UTF-8 text")]
    NotText(String),
    /// Not a valid definition (syntax, schema), with line and column.
    #[error(transparent)]
    Ron(#[from] RonError),
}

impl AssetLoader for StateMachineLoader {
    type Asset = StateMachineAsset;
    type Settings = ();
    type Error = StateMachineLoadError;

    async fn load(&self, reader: &mut dyn Reader, _settings: &(), load_context: &mut LoadContext<'_>) -> Result<StateMachineAsset, StateMachineLoadError> {
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes).await?;
        let path = load_context.path().to_string();
        let text = String::from_utf8(bytes).map_err(|_| StateMachineLoadError::NotText(path.clone()))?;
        let definition = StateMachineDefinition::from_ron(&text, &path)?;
        Ok(StateMachineAsset { definition: Arc::new(definition), path })
    }

    fn extensions(&self) -> &[&str] {
        &["sm.ron"]
    }
}
