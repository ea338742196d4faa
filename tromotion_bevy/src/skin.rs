//! [`WritebackMode::SkinMatrices`]: skinning matrices straight into Bevy's
//! skin uniforms, with the skeleton parked outside transform propagation.
//!
//! - `park_skeletons` (Bind stage) moves the `Transform` of each top-level
//!   skeleton node into [`ParkedTransform`] when a character enters the mode,
//!   and puts it back when it leaves; Bevy's propagation skips an entity
//!   without `Transform` and its whole subtree.
//! - `world_skinning` (after propagation) multiplies the character's
//!   `GlobalTransform` into the model-space skinning matrices the update made,
//!   in parallel over characters, and `write_sockets` gives sockets and
//!   whatever hangs below them their `GlobalTransform`s.
//! - With the `render` feature, `copy_skin_matrices` runs in the render
//!   world's `ExtractSchedule` after Bevy's `extract_skins` and overwrites the
//!   character's rows of `SkinUniforms::current_staging_buffer`.

use crate::animator::{JointOf, ParkedTransform, TroMotionAnimator, WritebackMode};
use bevy::ecs::prelude::*;
use bevy::prelude::{Children, GlobalTransform, Transform};

/// Parks or restores the top-level skeleton nodes' `Transform`s when a
/// character's mode says so.
pub(crate) fn park_skeletons(mut commands: Commands, mut animators: Query<&mut TroMotionAnimator>, transforms: Query<&Transform>, parked: Query<&ParkedTransform>) {
    for mut animator in &mut animators {
        let want = animator.writeback == WritebackMode::SkinMatrices;
        // Read first: taking `&mut` would mark every animator changed.
        if animator.bound.as_ref().is_none_or(|b| b.parked == want) {
            continue;
        }
        let Some(b) = animator.bound.as_mut() else { continue };
        for (j, &entity) in b.joints.iter().enumerate() {
            if b.skeleton.parent(j).is_some() {
                continue;
            }
            if want {
                if let Ok(&t) = transforms.get(entity) {
                    commands.entity(entity).insert(ParkedTransform(t)).remove::<Transform>();
                }
            } else if let Ok(&ParkedTransform(t)) = parked.get(entity) {
                commands.entity(entity).insert(t).remove::<ParkedTransform>();
            }
        }
        #[cfg(feature = "render")]
        for mesh in &b.skin_meshes {
            if want {
                commands.entity(mesh.entity).insert(bevy::camera::visibility::NoFrustumCulling);
            } else {
                commands.entity(mesh.entity).remove::<bevy::camera::visibility::NoFrustumCulling>();
            }
        }
        b.parked = want;
        if want {
            // Fill the skinning matrices before the first update runs.
            let n = b.skeleton.joint_count();
            b.skinning.resize(n, bevy::math::Mat4::IDENTITY);
            b.skin_world.resize(n, bevy::math::Mat4::IDENTITY);
            let _ = tromotion_core::SkinningMatricesJob { skeleton: &b.skeleton, local_to_model: &b.model, output: &mut b.skinning }.run();
        }
        // Write this frame whatever the update does (paused, LOD).
        b.force_write = true;
    }
}

/// World-space skinning matrices: character × (model × inverse bind).
pub(crate) fn world_skinning(mut animators: Query<(&mut TroMotionAnimator, Ref<GlobalTransform>)>) {
    animators.par_iter_mut().for_each(|(mut animator, character)| {
        if animator.writeback != WritebackMode::SkinMatrices {
            return;
        }
        let Some(b) = animator.bound.as_mut() else { return };
        if !(b.updated || b.force_write || character.is_changed()) || b.skinning.len() != b.skin_world.len() {
            return;
        }
        let root = character.to_matrix();
        b.skin_root = root;
        for (world, skin) in b.skin_world.iter_mut().zip(&b.skinning) {
            *world = root * *skin;
        }
    });
}

/// Sockets' `GlobalTransform`s, and below them (non-joint entities: props,
/// mesh nodes) the usual `parent × local` propagation Bevy no longer does.
pub(crate) fn write_sockets(
    animators: Query<(&TroMotionAnimator, Ref<GlobalTransform>)>,
    mut globals: Query<&mut GlobalTransform, Without<TroMotionAnimator>>,
    locals: Query<&Transform>,
    children: Query<&Children>,
    joints: Query<(), Or<(With<JointOf>, With<TroMotionAnimator>)>>,
    skinned: Query<(), With<bevy::mesh::skinning::SkinnedMesh>>,
) {
    // Skinned meshes ignore their own transform (the skin matrices place
    // them) and are not frustum-culled in this mode: skip them, and mesh
    // nodes that only hold them.
    let mesh_only = |e: Entity| skinned.contains(e) || children.get(e).is_ok_and(|c| !c.is_empty() && c.iter().all(|k| skinned.contains(k)));
    for (animator, character) in &animators {
        let Some(b) = animator.bound.as_ref() else { continue };
        if animator.writeback != WritebackMode::SkinMatrices || !b.parked || !(b.updated || b.force_write || character.is_changed()) {
            continue;
        }
        let root = character.to_matrix();
        for &j in &b.sockets {
            let world = GlobalTransform::from(root * b.model[j as usize]);
            let entity = b.joints[j as usize];
            if let Ok(mut g) = globals.get_mut(entity) {
                *g = world;
            }
            let Ok(kids) = children.get(entity) else { continue };
            for &child in kids {
                if !joints.contains(child) && !mesh_only(child) {
                    propagate(child, world, &mut globals, &locals, &children, &joints);
                }
            }
        }
    }
}

/// Stops at joints and at other characters (a character riding on a socket
/// is not supported in this mode: its own root is not moved).
fn propagate(entity: Entity, parent: GlobalTransform, globals: &mut Query<&mut GlobalTransform, Without<TroMotionAnimator>>, locals: &Query<&Transform>, children: &Query<&Children>, stop: &Query<(), Or<(With<JointOf>, With<TroMotionAnimator>)>>) {
    let Ok(local) = locals.get(entity) else { return };
    let world = parent.mul_transform(*local);
    if let Ok(mut g) = globals.get_mut(entity) {
        g.set_if_neq(world);
    }
    if let Ok(kids) = children.get(entity) {
        for &child in kids {
            if !stop.contains(child) {
                propagate(child, world, globals, locals, children, stop);
            }
        }
    }
}

/// Render world: overwrites the character's rows of Bevy's skin uniforms
/// with TroMotion's world-space skinning matrices.
#[cfg(feature = "render")]
pub(crate) fn copy_skin_matrices(mut uniforms: ResMut<bevy::pbr::SkinUniforms>, animators: bevy::render::Extract<Query<&TroMotionAnimator>>) {
    use bevy::render::sync_world::MainEntity;
    for animator in &animators {
        let Some(b) = animator.bound.as_ref() else { continue };
        if animator.writeback != WritebackMode::SkinMatrices || !b.parked || b.skin_world.is_empty() {
            continue;
        }
        for mesh in &b.skin_meshes {
            let Some(offset) = uniforms.skin_index(MainEntity::from(mesh.entity)) else { continue };
            let offset = offset as usize;
            let Some(rows) = uniforms.current_staging_buffer.get_mut(offset..offset + mesh.joints.len()) else { continue };
            match &mesh.inverse_binds {
                // The usual case: the skeleton's own inverse binds.
                None => rows.iter_mut().zip(&mesh.joints).for_each(|(row, &j)| *row = b.skin_world[j as usize]),
                Some(inverse) => rows.iter_mut().zip(&mesh.joints).zip(inverse).for_each(|((row, &j), ibm)| *row = b.skin_root * b.model[j as usize] * *ibm),
            }
        }
    }
}

/// Clears [`Bound::force_write`](crate::animator::Bound) after this frame's
/// writes.
pub(crate) fn clear_force_write(mut animators: Query<&mut TroMotionAnimator>) {
    for mut animator in &mut animators {
        // Read first: `&mut` access would mark every animator changed.
        if animator.bound.as_ref().is_some_and(|b| b.force_write) {
            if let Some(b) = animator.bound.as_mut() {
                b.force_write = false;
            }
        }
    }
}

/// A character losing its animator (component removed or despawned) gets
/// its parked `Transform`s back, so its skeleton rejoins propagation.
pub(crate) fn unpark_on_removal(event: On<Remove, TroMotionAnimator>, animators: Query<&TroMotionAnimator>, parked: Query<&ParkedTransform>, mut commands: Commands) {
    let Ok(animator) = animators.get(event.entity) else { return };
    let Some(b) = animator.bound.as_ref() else { return };
    if !b.parked {
        return;
    }
    for &joint in &b.joints {
        if let Ok(&ParkedTransform(t)) = parked.get(joint) {
            // `try_*`: on a despawn the joints go too.
            commands.entity(joint).try_insert(t).try_remove::<ParkedTransform>();
        }
    }
    #[cfg(feature = "render")]
    for mesh in &b.skin_meshes {
        commands.entity(mesh.entity).try_remove::<bevy::camera::visibility::NoFrustumCulling>();
    }
}
