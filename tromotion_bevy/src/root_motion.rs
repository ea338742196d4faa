//! Root motion moves characters: the rule of the core's
//! [`RootMotion::apply_to`](tromotion_core::RootMotion::apply_to) (the delta
//! rotated and scaled into the parent's frame, the yaw appended; the IK
//! stage places the character for the frame with it) on the character's
//! `Transform`, or only reported.
//!
//! Positions are summed in f64: each character keeps the exact sum of its
//! deltas and its `Transform` gets that sum rounded once, so an hour of
//! walking does not drift by f32 rounding (adding 2 cm steps to a position
//! 50 m from the origin loses up to 2 µm each frame). Gameplay that moves the
//! character itself (a teleport, a physics controller) is picked up: when
//! the `Transform` is not what TroMotion wrote last, the sum restarts from it.

use crate::animator::{RootMotionDelta, RootMotionTarget, TroMotionAnimator};
use crate::runtime::TroMotionRuntime;
use bevy::ecs::prelude::*;
use bevy::prelude::Transform;
use tromotion_core::{RootMotion, JointTransform as JointPose};

/// Moves characters by this frame's root motion (or only reports it in
/// [`RootMotionDelta`]). Writes only what changed.
pub fn apply_root_motion(mut characters: Query<(&TroMotionAnimator, &mut TroMotionRuntime, &mut Transform, Option<&mut RootMotionDelta>)>) {
    for (animator, mut runtime, mut transform, report) in &mut characters {
        let delta = if runtime.updated { runtime.character.root_motion() } else { RootMotion::identity() };
        if let Some(mut r) = report {
            r.set_if_neq(RootMotionDelta(delta));
        }
        if delta == RootMotion::identity() || animator.root_motion != RootMotionTarget::Transform {
            continue;
        }
        let mut local = JointPose { translation: transform.translation, rotation: transform.rotation, scale: transform.scale };
        delta.apply_to(&mut local);
        // The same translation, summed in f64 (bookkeeping, not a pose change).
        let rt = runtime.bypass_change_detection();
        let start = match rt.root_position {
            Some((sum, written)) if written == transform.translation => sum,
            _ => transform.translation.as_dvec3(),
        };
        let sum = start + transform.rotation.as_dquat() * (transform.scale.as_dvec3() * delta.translation.as_dvec3());
        transform.translation = sum.as_vec3();
        transform.rotation = local.rotation;
        rt.root_position = Some((sum, transform.translation));
    }
}
