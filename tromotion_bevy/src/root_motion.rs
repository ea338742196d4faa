//! Root motion moves characters: the core's
//! [`RootMotion::apply_to`](tromotion_core::RootMotion::apply_to) on the
//! character's `Transform` (the same function the IK stage uses to place
//! the character for this frame), or only reported.

use crate::animator::{RootMotionDelta, RootMotionTarget, TroMotionAnimator};
use crate::runtime::TroMotionRuntime;
use bevy::ecs::prelude::*;
use bevy::prelude::Transform;
use tromotion_core::{RootMotion, JointTransform as JointPose};

/// Moves characters by this frame's root motion (or only reports it in
/// [`RootMotionDelta`]). Writes only what changed.
pub fn apply_root_motion(mut characters: Query<(&TroMotionAnimator, &TroMotionRuntime, &mut Transform, Option<&mut RootMotionDelta>)>) {
    for (animator, runtime, mut transform, report) in &mut characters {
        let delta = if runtime.updated { runtime.character.root_motion() } else { RootMotion::identity() };
        if let Some(mut r) = report {
            r.set_if_neq(RootMotionDelta(delta));
        }
        if delta == RootMotion::identity() || animator.root_motion != RootMotionTarget::Transform {
            continue;
        }
        let mut local = JointPose { translation: transform.translation, rotation: transform.rotation, scale: transform.scale };
        delta.apply_to(&mut local);
        transform.translation = local.translation;
        transform.rotation = local.rotation;
    }
}
