//! Retargeting a whole state machine: every clip of the source character
//! baked onto the target skeleton and the machine's mask joint names
//! translated, so the same definition compiles against the target
//! (what an engine does for a character playing another's animation).

use super::bake::{retarget_clip, translate_masks};
use super::error::RetargetError;
use super::humanoid::HumanoidReport;
use super::raw::RawRetargetMap;
use crate::clip::{Clip, ClipError};
use crate::math::MathBackend;
use crate::skeleton::Skeleton;
use crate::state_machine::StateMachineDefinition;

/// Why a machine could not be retargeted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RetargetMachineError {
    /// The map could not be built or a mask joint has no counterpart.
    #[error("retargeting: {0}")]
    Map(#[from] RetargetError),
    /// A baked clip did not build on the target skeleton (a key the target
    /// cannot hold); fix the source clip or map the joint elsewhere.
    #[error("retargeting clip '{clip}': {error}")]
    Clip {
        /// The clip's name.
        clip: String,
        /// Why it failed.
        error: ClipError,
    },
}

/// A state machine definition and clips ready to compile on the target.
#[derive(Debug, Clone)]
pub struct RetargetedMachine<M: MathBackend> {
    /// The definition with its masks renamed to target joints.
    pub definition: StateMachineDefinition,
    /// Every source clip baked onto the target skeleton, in source order.
    pub clips: Vec<Clip<M>>,
    /// Which joints were matched (target joints not in it keep their rest pose).
    pub report: HumanoidReport,
}

/// Retargets `definition` and its `clips` from `source` onto `target`:
/// humanoid bones matched by canonical name, every other joint by identical
/// name; with `align_bone_directions` the target's bones follow the source's
/// bone directions (rigs whose rest poses differ).
pub fn retarget_machine<M: MathBackend>(
    definition: &StateMachineDefinition,
    source: &Skeleton<M>,
    clips: &[Clip<M>],
    target: &Skeleton<M>,
    align_bone_directions: bool,
) -> Result<RetargetedMachine<M>, RetargetMachineError> {
    let (mut raw, report) = RawRetargetMap::humanoid(source, target);
    raw.match_names = true;
    raw.align_bone_directions = align_bone_directions;
    let map = raw.build(source, target)?;
    let clips = clips
        .iter()
        .map(|clip| {
            let fail = |error: ClipError| RetargetMachineError::Clip { clip: clip.name().to_owned(), error };
            let baked = retarget_clip(&map, source, target, clip)?;
            baked.build(target.joint_count()).map_err(fail)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let definition = translate_masks(definition, &map)?;
    Ok(RetargetedMachine { definition, clips, report })
}
