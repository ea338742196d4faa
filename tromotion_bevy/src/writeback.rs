//! Writing TroMotion's results to the joint entities Bevy's skinning reads.

use crate::animator::{JointOf, TroMotionAnimator, WritebackMode};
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
        if !(b.updated || b.force_write) {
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
            // Sockets get their GlobalTransforms after propagation (skin.rs).
            WritebackMode::SkinMatrices => {}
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
/// Joint `GlobalTransform`s = character × model, in parallel over characters
/// (each task walks its own joints in order: sequential reads of the
/// character's matrices).
pub(crate) fn write_joint_globals(characters: Query<(Entity, &TroMotionAnimator, Ref<GlobalTransform>)>, owners: Query<&JointOf>, joints: Query<&mut GlobalTransform, (With<JointOf>, Without<TroMotionAnimator>)>) {
    characters.par_iter().for_each(|(entity, animator, character)| {
        let Some(b) = animator.bound.as_ref() else { return };
        if animator.writeback != WritebackMode::GlobalTransforms || !(b.updated || b.force_write || character.is_changed()) {
            return;
        }
        let root = character.to_matrix();
        for (j, &joint) in b.joints.iter().enumerate() {
            // An entity has one `JointOf` naming one character and joint: only
            // that character's task passes this (read-only) check.
            if owners.get(joint).ok().is_none_or(|of| of.character != entity || of.joint as usize != j) {
                continue;
            }
            // SAFETY: the check above admits exactly one (character, joint)
            // pair per entity, so no two tasks take this entity's
            // GlobalTransform mutably, and nothing else in this system reads it.
            let Ok(mut global) = (unsafe { joints.get_unchecked(joint) }) else { continue };
            *global = GlobalTransform::from(root * b.model[j]);
        }
    });
}
