//! [`WritebackMode::GlobalTransforms`](crate::WritebackMode::GlobalTransforms):
//! after propagation, joint `GlobalTransform`s from TroMotion's own
//! model-space matrices, `character global × local_to_model[j]`. Bevy's skin
//! extraction and skinned-mesh bounds then read exactly these matrices.
//!
//! Also on frames without a new pose (LOD skip, paused) when the character's
//! `GlobalTransform` changed: propagation may have recomputed joints from
//! their stale local `Transform`s, so they are rewritten.

use super::{must_write, WriteJointGlobal};
use crate::animator::{JointOf, TroMotionAnimator};
use crate::runtime::TroMotionRuntime;
use bevy::ecs::prelude::*;
use bevy::prelude::GlobalTransform;

/// Joint `GlobalTransform`s, in parallel over the marked joints (the way
/// bevy_animation writes its targets); only changed values are written.
#[allow(clippy::type_complexity)]
pub fn write_joint_globals(
    characters: Query<(Ref<TroMotionAnimator>, Ref<TroMotionRuntime>, Ref<GlobalTransform>), Without<WriteJointGlobal>>,
    mut joints: Query<(&JointOf, &mut GlobalTransform), With<WriteJointGlobal>>,
) {
    joints.par_iter_mut().for_each(|(of, mut global)| {
        let Ok((animator, runtime, character)) = characters.get(of.character) else { return };
        if !must_write(&animator, &runtime, character.is_changed()) {
            return;
        }
        let Some(model) = runtime.model_matrices().get(of.joint as usize) else { return };
        global.set_if_neq(GlobalTransform::from(character.to_matrix() * *model));
    });
}
