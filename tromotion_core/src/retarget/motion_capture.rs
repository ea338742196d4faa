//! Motion capture onto a character: a BVH or FBX file's clips retargeted
//! onto a target skeleton by humanoid joint matching with bone alignment,
//! ready to play or to build a motion database from.

use super::{humanoid, retarget_clip, RetargetError};
use crate::clip::{Clip, ClipError};
use crate::math::MathBackend;
use crate::skeleton::Skeleton;
use std::path::Path;

/// Why a motion-capture file could not be brought onto a skeleton.
#[derive(Debug, thiserror::Error)]
pub enum MotionCaptureError {
    /// The file is neither `.bvh` nor `.fbx`.
    #[error("'{file}' is not motion capture: use a .bvh or .fbx file")]
    UnknownKind {
        /// The file.
        file: String,
    },
    /// The BVH file could not be read (its error says where and why).
    #[error(transparent)]
    Bvh(#[from] crate::bvh::BvhError),
    /// The FBX file could not be read (its error says where and why).
    #[cfg(feature = "fbx")]
    #[error(transparent)]
    Fbx(#[from] crate::fbx::FbxError),
    /// Its skeleton could not be matched or baked onto the target (a
    /// humanoid joint the map needs is missing: see the error).
    #[error("{file}: {source}")]
    Retarget {
        /// The file.
        file: String,
        /// Why.
        source: RetargetError,
    },
    /// A baked clip did not build (non-finite keys in the file).
    #[error("{file}: {source}")]
    Clip {
        /// The file.
        file: String,
        /// Why.
        source: ClipError,
    },
}

/// Every clip of the motion capture at `path` (`.bvh`: one clip; `.fbx`: one
/// per animation stack), retargeted onto `target` (humanoid matching, bones
/// aligned). Default import options (size limits included).
pub fn retarget_motion_capture_file<M: MathBackend>(path: impl AsRef<Path>, target: &Skeleton<M>) -> Result<Vec<Clip<M>>, MotionCaptureError> {
    let path = path.as_ref();
    let file = path.display().to_string();
    let lower = file.to_ascii_lowercase();
    let imported = if lower.ends_with(".bvh") {
        let bvh = crate::bvh::import_bvh_file(path, &Default::default())?;
        Some((bvh.skeleton, vec![bvh.clip]))
    } else {
        import_fbx(path, &lower)?
    };
    let Some((source, clips)) = imported else { return Err(MotionCaptureError::UnknownKind { file }) };
    let map = humanoid(&source, target)
        .0
        .with_bone_alignment()
        .build(&source, target)
        .map_err(|source| MotionCaptureError::Retarget { file: file.clone(), source })?;
    clips
        .iter()
        .map(|clip| {
            let raw = retarget_clip(&map, &source, target, clip).map_err(|source| MotionCaptureError::Retarget { file: file.clone(), source })?;
            raw.build(target.joint_count()).map_err(|source| MotionCaptureError::Clip { file: file.clone(), source })
        })
        .collect()
}

/// An `.fbx` file's skeleton and clips (`None`: not an `.fbx` file, or the
/// `fbx` feature is off).
#[cfg(feature = "fbx")]
fn import_fbx<M: MathBackend>(path: &Path, lower: &str) -> Result<Option<(Skeleton<M>, Vec<Clip<M>>)>, MotionCaptureError> {
    if !lower.ends_with(".fbx") {
        return Ok(None);
    }
    let fbx = crate::fbx::import_fbx_file(path, &Default::default())?;
    Ok(Some((fbx.skeleton, fbx.clips)))
}

#[cfg(not(feature = "fbx"))]
fn import_fbx<M: MathBackend>(_: &Path, _: &str) -> Result<Option<(Skeleton<M>, Vec<Clip<M>>)>, MotionCaptureError> {
    Ok(None)
}
