//! Writeback: how TroMotion's matrices reach Bevy's skinning, one file per
//! [`WritebackMode`], each writing only what changed (`set_if_neq`), in
//! parallel over joints where joints are written, in safe Rust.
//!
//! - [`reshape`] (from the parallel update, only when a character's mode or
//!   its set of sockets changed) puts the character's joints in the shape
//!   its mode needs:
//!   marker components on the joints each mode writes ([`WriteJointTransform`],
//!   [`WriteJointGlobal`]), the skeleton parked outside propagation and a
//!   [`TroMotionSkin`] for [`WritebackMode::SkinMatrices`].
//! - `transforms.rs`: joint `Transform`s before propagation (every joint in
//!   `Transforms` mode, sockets in `GlobalTransforms` mode).
//! - `global_transforms.rs`: joint `GlobalTransform`s after propagation.
//! - `skin_matrices.rs`: world-space skinning matrices, skinned-mesh bounds,
//!   sockets' `GlobalTransform`s, and (with `render`) the copy into Bevy's
//!   skin uniforms.
//!
//! A character's joints are written on frames where its pose changed, it was
//! (re)bound, its settings changed, or its own `GlobalTransform` moved.

mod global_transforms;
mod skin_matrices;
mod transforms;

pub use global_transforms::write_joint_globals;
pub use skin_matrices::{skinned_aabb, update_skinned_bounds, world_skinning, write_skin_rows, write_sockets, TroMotionBounds, TroMotionSkin};
#[cfg(feature = "render")]
pub use skin_matrices::copy_skin_matrices;
pub use transforms::write_joint_transforms;

use crate::animator::{ParkedTransform, TroMotionAnimator, WritebackMode};
use crate::runtime::TroMotionRuntime;
use bevy::camera::primitives::Aabb;
use bevy::camera::visibility::DynamicSkinnedMeshBounds;
use bevy::ecs::prelude::*;
use bevy::ecs::system::SystemParam;
use bevy::prelude::Transform;

/// Marks a joint whose `Transform` TroMotion writes before propagation.
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct WriteJointTransform;

/// Marks a joint whose `GlobalTransform` TroMotion writes after propagation.
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct WriteJointGlobal;

/// What the joints of a character are set up for (kept in the runtime).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct WritebackShape {
    pub mode: WritebackMode,
    pub sockets: u32,
}

/// True when a character's joints must be written this frame.
pub(crate) fn must_write(animator: &Ref<TroMotionAnimator>, runtime: &Ref<TroMotionRuntime>, character_moved: bool) -> bool {
    runtime.updated || runtime.is_added() || animator.is_changed() || character_moved
}

/// What [`reshape`] reads to set a character's joints up for its mode.
#[derive(SystemParam)]
pub struct WritebackQueries<'w, 's> {
    transforms: Query<'w, 's, &'static Transform>,
    parked: Query<'w, 's, &'static ParkedTransform>,
    dynamic_bounds: Query<'w, 's, (), With<DynamicSkinnedMeshBounds>>,
    has_aabb: Query<'w, 's, (), With<Aabb>>,
}

/// True when the character's joints are not set up for `mode` (or its
/// sockets changed since): [`reshape`] is due.
pub(crate) fn needs_reshape(runtime: &TroMotionRuntime, mode: WritebackMode) -> bool {
    runtime.shape != Some(WritebackShape { mode, sockets: runtime.socket_generation })
}

/// Sets up a character's joints for its writeback mode (called from the
/// parallel update when [`needs_reshape`]): marker components on the joints
/// each mode writes, the skeleton parked outside propagation, Bevy's or
/// TroMotion's skinned-mesh bounds, a [`TroMotionSkin`]. Structural changes go through `commands`
/// and take effect after the update stage, in the same frame.
pub(crate) fn reshape(commands: &mut Commands, entity: Entity, mode: WritebackMode, rt: &mut TroMotionRuntime, q: &WritebackQueries) {
    let want = WritebackShape { mode, sockets: rt.socket_generation };
    let park = want.mode == WritebackMode::SkinMatrices;
    for (j, &joint) in rt.joints.iter().enumerate() {
        let mut e = commands.entity(joint);
        let transform = match want.mode {
            WritebackMode::Transforms => true,
            WritebackMode::GlobalTransforms => rt.socket[j],
            WritebackMode::SkinMatrices => false,
        };
        if transform {
            e.insert(WriteJointTransform);
        } else {
            e.remove::<WriteJointTransform>();
        }
        if want.mode == WritebackMode::GlobalTransforms {
            e.insert(WriteJointGlobal);
        } else {
            e.remove::<WriteJointGlobal>();
        }
        // Top-level skeleton nodes: parked in SkinMatrices mode (Bevy's
        // propagation skips an entity without `Transform` and its subtree).
        if rt.character.skeleton().parent(j).is_some() {
            continue;
        }
        if park {
            if let Ok(&t) = q.transforms.get(joint) {
                e.insert(ParkedTransform(t)).remove::<Transform>();
            }
        } else if let Ok(&ParkedTransform(t)) = q.parked.get(joint) {
            e.insert(t).remove::<ParkedTransform>();
        }
    }
    // Skinned-mesh bounds: TroMotion's (from the skinning matrices) in
    // SkinMatrices mode, Bevy's (from joint GlobalTransforms) otherwise.
    for (i, mesh) in rt.meshes.iter_mut().enumerate() {
        let mut e = commands.entity(mesh.entity);
        if park && mesh.joints.is_some() {
            if q.dynamic_bounds.contains(mesh.entity) {
                mesh.dynamic_bounds = true;
                e.remove::<DynamicSkinnedMeshBounds>();
            }
            if !q.has_aabb.contains(mesh.entity) {
                e.insert(Aabb::default());
            }
            e.insert(TroMotionBounds { character: entity, mesh: i as u16 });
        } else {
            if mesh.dynamic_bounds {
                mesh.dynamic_bounds = false;
                e.insert(DynamicSkinnedMeshBounds);
            }
            e.remove::<TroMotionBounds>();
        }
    }
    if park {
        commands.entity(entity).insert(TroMotionSkin::default());
    } else {
        commands.entity(entity).remove::<TroMotionSkin>();
    }
    rt.shape = Some(want);
}

/// A character losing its runtime (animator removed, despawned, or
/// rebinding) gets its parked `Transform`s and Bevy's skinned-mesh bounds
/// back, so its skeleton rejoins propagation.
pub fn restore_on_removal(event: On<Remove, TroMotionRuntime>, runtimes: Query<&TroMotionRuntime>, parked: Query<&ParkedTransform>, mut commands: Commands) {
    let Ok(runtime) = runtimes.get(event.entity) else { return };
    for &joint in &runtime.joints {
        // `try_*`: on a despawn the joints go too.
        if let Ok(&ParkedTransform(t)) = parked.get(joint) {
            commands.entity(joint).try_insert(t).try_remove::<ParkedTransform>();
        }
        commands.entity(joint).try_remove::<(WriteJointTransform, WriteJointGlobal)>();
    }
    for mesh in &runtime.meshes {
        if mesh.dynamic_bounds {
            commands.entity(mesh.entity).try_insert(DynamicSkinnedMeshBounds);
        }
        commands.entity(mesh.entity).try_remove::<TroMotionBounds>();
    }
    commands.entity(event.entity).try_remove::<TroMotionSkin>();
}
