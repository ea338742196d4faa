//! Writing TroMotion's results to the joint entities Bevy's skinning reads.

use crate::animator::{TroMotionAnimator, WritebackMode};
use bevy::ecs::prelude::*;
use bevy::prelude::{GlobalTransform, Transform};

fn to_bevy(t: &tromotion_core::Transform) -> Transform {
    Transform { translation: t.translation, rotation: t.rotation, scale: t.scale }
}

/// Before propagation: every joint's `Transform` in compatibility mode; only
/// socket joints (and their ancestors) in fast mode.
pub(crate) fn write_joint_transforms(animators: Query<&TroMotionAnimator>, mut transforms: Query<&mut Transform>) {
    for animator in &animators {
        let Some(b) = animator.bound.as_ref() else { continue };
        if !b.updated {
            continue;
        }
        let mut write = |j: usize| {
            if let Ok(mut t) = transforms.get_mut(b.joints[j]) {
                *t = to_bevy(&b.pose[j]);
            }
        };
        match animator.writeback {
            WritebackMode::Transforms => (0..b.joints.len()).for_each(&mut write),
            WritebackMode::GlobalTransforms => b.sockets.iter().for_each(|&j| write(j as usize)),
        }
    }
}

/// After propagation (fast mode): joint `GlobalTransform`s from TroMotion's
/// model-space matrices, `character global × model[j]`. Bevy's skin extraction
/// and skinned-mesh bounds then read exactly these matrices.
///
/// Also on frames without a new pose (LOD skip, paused) when the character's
/// `GlobalTransform` changed: propagation has then just recomputed the joints
/// from their stale local `Transform`s (the rest pose), so they are rewritten.
pub(crate) fn write_joint_globals(animators: Query<(&TroMotionAnimator, Ref<GlobalTransform>)>, mut globals: Query<&mut GlobalTransform, Without<TroMotionAnimator>>) {
    for (animator, character) in &animators {
        let Some(b) = animator.bound.as_ref() else { continue };
        if animator.writeback != WritebackMode::GlobalTransforms || !(b.updated || character.is_changed()) {
            continue;
        }
        let root = character.to_matrix();
        for (j, &entity) in b.joints.iter().enumerate() {
            if let Ok(mut g) = globals.get_mut(entity) {
                *g = GlobalTransform::from(root * b.model[j]);
            }
        }
    }
}
