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
/// Joint `GlobalTransform`s = character × model, in parallel over joints
/// (each joint entity belongs to one character, found through [`JointOf`]).
pub(crate) fn write_joint_globals(characters: Query<(&TroMotionAnimator, Ref<GlobalTransform>)>, mut joints: Query<(Entity, &JointOf, &mut GlobalTransform), Without<TroMotionAnimator>>) {
    joints.par_iter_mut().for_each(|(entity, of, mut global)| {
        let Ok((animator, character)) = characters.get(of.character) else { return };
        let Some(b) = animator.bound.as_ref() else { return };
        let j = of.joint as usize;
        if animator.writeback != WritebackMode::GlobalTransforms || !(b.updated || character.is_changed()) || b.joints.get(j) != Some(&entity) {
            return;
        }
        *global = GlobalTransform::from(character.to_matrix() * b.model[j]);
    });
}
