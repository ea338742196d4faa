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
pub(crate) fn write_joint_globals(characters: Query<(Entity, &TroMotionAnimator, Ref<GlobalTransform>)>, joints: Query<(&JointOf, &mut GlobalTransform), Without<TroMotionAnimator>>) {
    characters.par_iter().for_each(|(entity, animator, character)| {
        let Some(b) = animator.bound.as_ref() else { return };
        if animator.writeback != WritebackMode::GlobalTransforms || !(b.updated || character.is_changed()) {
            return;
        }
        let root = character.to_matrix();
        for (j, &joint) in b.joints.iter().enumerate() {
            // SAFETY: an entity has one `JointOf`, naming one character and
            // joint; only the task of that character gets past the check
            // below, so no two tasks hold the same entity's GlobalTransform.
            let Ok((of, mut global)) = (unsafe { joints.get_unchecked(joint) }) else { continue };
            if of.character != entity || of.joint as usize != j {
                continue;
            }
            *global = GlobalTransform::from(root * b.model[j]);
        }
    });
}
