//! Quantised glTF (`KHR_mesh_quantization`, what gltfpack writes) in Bevy.
//! Bevy 0.19's glTF loader refuses the extension (its `gltf` crate
//! validation) and has no vertex formats for 3-component 16-bit positions,
//! so this asset reader rewrites such GLB files with float attributes
//! ([`tromotion_core::gltf::dequantize_glb`]) as they are read: Bevy's
//! loader, TroMotion's and any other see the same, plain file. Other files
//! pass through unchanged.
//!
//! Register it for the default asset source **before** `DefaultPlugins`
//! (asset sources are fixed when `AssetPlugin` builds):
//!
//! ```no_run
//! # use bevy::prelude::*;
//! let mut app = App::new();
//! tromotion_bevy::register_dequantizing_asset_source(&mut app, "assets");
//! app.add_plugins(DefaultPlugins).add_plugins(tromotion_bevy::TroMotionPlugin::default());
//! ```

use bevy::app::App;
use bevy::asset::io::{AssetReader, AssetReaderError, AssetSource, AssetSourceBuilder, AssetSourceId, ErasedAssetReader, PathStream, Reader, VecReader};
use bevy::asset::AssetApp;
use std::path::Path;
use std::sync::Arc;
use tromotion_core::gltf::{dequantize_glb, ImportOptions};

/// An asset reader that hands out quantised GLB files with float attributes
/// (see the [module docs](self)).
pub struct DequantizingAssetReader {
    inner: Box<dyn ErasedAssetReader>,
}

impl DequantizingAssetReader {
    /// Wraps another reader (e.g. the platform's default file reader).
    pub fn new(inner: Box<dyn ErasedAssetReader>) -> Self {
        Self { inner }
    }
}

impl AssetReader for DequantizingAssetReader {
    async fn read<'a>(&'a self, path: &'a Path) -> Result<Box<dyn Reader + 'a>, AssetReaderError> {
        let mut reader = self.inner.read(path).await?;
        if !path.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb")) {
            return Ok(reader);
        }
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes).await.map_err(|e| AssetReaderError::Io(Arc::new(e)))?;
        match dequantize_glb(&bytes, &ImportOptions::default()) {
            Ok(Some(floats)) => Ok(Box::new(VecReader::new(floats))),
            Ok(None) => Ok(Box::new(VecReader::new(bytes))),
            // Not a readable GLB: hand it on as it is, for the loader to report.
            Err(_) => Ok(Box::new(VecReader::new(bytes))),
        }
    }
    async fn read_meta<'a>(&'a self, path: &'a Path) -> Result<Box<dyn Reader + 'a>, AssetReaderError> {
        self.inner.read_meta(path).await
    }
    async fn read_directory<'a>(&'a self, path: &'a Path) -> Result<Box<PathStream>, AssetReaderError> {
        self.inner.read_directory(path).await
    }
    async fn is_directory<'a>(&'a self, path: &'a Path) -> Result<bool, AssetReaderError> {
        self.inner.is_directory(path).await
    }
}

/// Makes the default asset source (files under `path`, as `AssetPlugin`'s
/// `file_path`) read quantised GLB files with float attributes. Call before
/// adding `AssetPlugin` / `DefaultPlugins`.
pub fn register_dequantizing_asset_source(app: &mut App, path: &str) {
    let root = path.to_owned();
    let source = AssetSourceBuilder::platform_default(path, None)
        .with_reader(move || Box::new(DequantizingAssetReader::new(AssetSource::get_default_reader(root.clone())())));
    app.register_asset_source(AssetSourceId::Default, source);
}
