//! [`WritebackMode::SkinMatrices`](crate::WritebackMode::SkinMatrices):
//! skinning matrices straight into Bevy's skin uniforms, with the skeleton
//! parked outside transform propagation (see `super::reshape`).
//!
//! - [`world_skinning`] (after propagation) makes the world-space skin rows
//!   `character × model × inverse bind` straight from the update's
//!   model-space matrices and the skeleton's inverse binds, in one pass, in
//!   parallel over characters, into its [`TroMotionSkin`]. The core runtime
//!   keeps no skinning-matrix buffer of its own for this
//!   (`SkinningOutput::None`): this is the only copy.
//! - [`update_skinned_bounds`] gives each skinned mesh an `Aabb` from those
//!   matrices and the mesh's per-joint bounds (Bevy's
//!   `Mesh::skinned_mesh_bounds`, the data Bevy's own dynamic skinned-mesh
//!   bounds use), so frustum culling and `pause_when_hidden` work.
//! - [`write_sockets`] gives sockets and whatever hangs below them their
//!   `GlobalTransform`s.
//! - With `render`, `copy_skin_matrices` runs in the render world's
//!   `ExtractSchedule` after Bevy's `extract_skins` and overwrites the
//!   character's rows of `SkinUniforms::current_staging_buffer` with
//!   [`write_skin_rows`].

use super::must_write;
use crate::animator::{JointOf, TroMotionAnimator};
use crate::runtime::{SkinMesh, TroMotionRuntime};
use bevy::asset::Assets;
use bevy::camera::primitives::Aabb;
use bevy::ecs::prelude::*;
use bevy::math::{Affine3A, Mat4, Vec3, Vec3A};
use bevy::mesh::{Mesh, Mesh3d};
use bevy::prelude::{Children, GlobalTransform, Transform};

/// World-space skinning matrices of a character in `SkinMatrices` mode
/// (inserted and removed by the plugin with the mode).
#[derive(Component, Default, Debug, Clone)]
pub struct TroMotionSkin {
    /// `character × local_to_model × inverse bind`, by skeleton joint: what
    /// goes into Bevy's skin uniforms.
    pub(crate) world: Vec<Mat4>,
    /// The character's world matrix they were made with.
    pub(crate) root: Mat4,
}

impl TroMotionSkin {
    /// World-space skinning matrices by skeleton joint (empty until the
    /// first write).
    pub fn world_skinning_matrices(&self) -> &[Mat4] {
        &self.world
    }
}

/// Marks a skinned mesh whose `Aabb` TroMotion computes: which character
/// and which of its meshes.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct TroMotionBounds {
    /// The character.
    pub character: Entity,
    /// Index of the mesh among the character's meshes.
    pub mesh: u16,
}

/// World-space skinning matrices, `character × (model × inverse bind)`, in
/// one pass over the model-space matrices and the skeleton's inverse binds
/// (no intermediate model-space skinning buffer).
pub fn world_skinning(mut characters: Query<(Ref<TroMotionAnimator>, Ref<TroMotionRuntime>, Ref<GlobalTransform>, &mut TroMotionSkin)>) {
    characters.par_iter_mut().for_each(|(animator, runtime, character, mut skin)| {
        let model = runtime.model_matrices();
        let inverse_binds = runtime.skeleton().inverse_bind_matrices();
        if !(must_write(&animator, &runtime, character.is_changed()) || skin.world.len() != model.len()) {
            return;
        }
        let root = character.to_matrix();
        let skin = &mut *skin;
        skin.root = root;
        // Sized once; then a plain loop (no per-element length checks).
        skin.world.resize(model.len(), Mat4::IDENTITY);
        for ((world, m), ibm) in skin.world.iter_mut().zip(model).zip(inverse_binds) {
            *world = root * (*m * *ibm);
        }
    });
}

/// The skin-uniform rows of one mesh: for each of its skin joints, the
/// world-space skinning matrix (the skeleton's inverse binds), or
/// `root × model × own inverse bind` for a mesh with its own inverse binds.
/// Rows beyond `rows.len()` or joints out of range are left as they are.
pub fn write_skin_rows(rows: &mut [Mat4], world_skinning: &[Mat4], root: Mat4, local_to_model: &[Mat4], joints: &[u16], inverse_binds: Option<&[Mat4]>) {
    match inverse_binds {
        // The usual case: the skeleton's own inverse binds.
        None => {
            for (row, &j) in rows.iter_mut().zip(joints) {
                if let Some(m) = world_skinning.get(j as usize) {
                    *row = *m;
                }
            }
        }
        Some(inverse) => {
            for ((row, &j), ibm) in rows.iter_mut().zip(joints).zip(inverse) {
                if let Some(m) = local_to_model.get(j as usize) {
                    *row = root * *m * *ibm;
                }
            }
        }
    }
}

fn mesh_rows(mesh: &SkinMesh, skin: &TroMotionSkin, runtime: &TroMotionRuntime, k: usize) -> Option<Mat4> {
    let j = *mesh.joints.as_ref()?.get(k)? as usize;
    match &mesh.inverse_binds {
        None => skin.world.get(j).copied(),
        Some(own) => Some(skin.root * *runtime.model_matrices().get(j)? * *own.get(k)?),
    }
}

/// The bounds of a skinned mesh in the space `entity_from_world` maps world
/// space into: the union of each joint's box (`(mesh joint index, center,
/// half size)` in the mesh's bind space) moved by that joint's world-space
/// skinning matrix. `None` without any joint box.
pub fn skinned_aabb(boxes: impl Iterator<Item = (usize, Vec3, Vec3)>, skinning: impl Fn(usize) -> Option<Mat4>, entity_from_world: Affine3A) -> Option<(Vec3, Vec3)> {
    let transform = |center: Vec3A, half: Vec3A, m: Affine3A| {
        let (x, y, z) = (m.matrix3.x_axis, m.matrix3.y_axis, m.matrix3.z_axis);
        let c = x * center.x + y * center.y + z * center.z + m.translation;
        let h = x.abs() * half.x + y.abs() * half.y + z.abs() * half.z;
        (c - h, c + h)
    };
    let mut bounds: Option<(Vec3A, Vec3A)> = None;
    for (k, center, half) in boxes {
        let Some(m) = skinning(k) else { continue };
        let (lo, hi) = transform(center.into(), half.into(), Affine3A::from_mat4(m));
        bounds = Some(bounds.map_or((lo, hi), |(a, b)| (a.min(lo), b.max(hi))));
    }
    let (lo, hi) = bounds?;
    let (c, h) = ((lo + hi) * 0.5, (hi - lo) * 0.5);
    let (lo, hi) = transform(c, h, entity_from_world);
    Some((lo.into(), hi.into()))
}

/// Skinned-mesh `Aabb`s from the world-space skinning matrices (in
/// parallel over the marked meshes; only changed values are written).
pub fn update_skinned_bounds(
    characters: Query<(Ref<TroMotionRuntime>, Ref<TroMotionSkin>)>,
    assets: Res<Assets<Mesh>>,
    mut meshes: Query<(&TroMotionBounds, &Mesh3d, Ref<GlobalTransform>, &mut Aabb)>,
) {
    meshes.par_iter_mut().for_each(|(of, mesh3d, global, mut aabb)| {
        let Ok((runtime, skin)) = characters.get(of.character) else { return };
        if !(skin.is_changed() || global.is_changed()) {
            return;
        }
        let (Some(mesh), Some(bound)) = (assets.get(&mesh3d.0), runtime.meshes.get(of.mesh as usize)) else { return };
        let Some(bounds) = mesh.skinned_mesh_bounds() else { return };
        let boxes = bounds.iter().map(|(k, b)| (k.0 as usize, b.center, b.half_size));
        if let Some((lo, hi)) = skinned_aabb(boxes, |k| mesh_rows(bound, &skin, &runtime, k), global.affine().inverse()) {
            aabb.set_if_neq(Aabb::from_min_max(lo, hi));
        }
    });
}

/// Sockets' `GlobalTransform`s, and below them (non-joint entities: props,
/// mesh nodes) the usual `parent × local` propagation Bevy no longer does.
#[allow(clippy::type_complexity)]
pub fn write_sockets(
    characters: Query<(Ref<TroMotionAnimator>, Ref<TroMotionRuntime>, Ref<GlobalTransform>), With<TroMotionSkin>>,
    mut globals: Query<&mut GlobalTransform, Without<TroMotionAnimator>>,
    locals: Query<&Transform>,
    children: Query<&Children>,
    joints: Query<(), Or<(With<JointOf>, With<TroMotionAnimator>)>>,
    skinned: Query<(), With<bevy::mesh::skinning::SkinnedMesh>>,
) {
    // Skinned meshes ignore their own transform (the skin matrices place
    // them): skip them, and mesh nodes that only hold them.
    let mesh_only = |e: Entity| crate::binding::mesh_only(e, &children, &skinned);
    for (animator, runtime, character) in &characters {
        if runtime.sockets.is_empty() || !must_write(&animator, &runtime, character.is_changed()) {
            continue;
        }
        let root = character.to_matrix();
        for &j in &runtime.sockets {
            let world = GlobalTransform::from(root * runtime.model_matrices()[j as usize]);
            let entity = runtime.joints[j as usize];
            if let Ok(mut g) = globals.get_mut(entity) {
                g.set_if_neq(world);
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
pub fn copy_skin_matrices(mut uniforms: ResMut<bevy::pbr::SkinUniforms>, characters: bevy::render::Extract<Query<(&TroMotionRuntime, &TroMotionSkin)>>) {
    use bevy::render::sync_world::MainEntity;
    for (runtime, skin) in &characters {
        if skin.world.is_empty() {
            continue;
        }
        for mesh in &runtime.meshes {
            let Some(joints) = &mesh.joints else { continue };
            let Some(offset) = uniforms.skin_index(MainEntity::from(mesh.entity)) else { continue };
            let offset = offset as usize;
            let Some(rows) = uniforms.current_staging_buffer.get_mut(offset..offset + joints.len()) else { continue };
            write_skin_rows(rows, &skin.world, skin.root, runtime.model_matrices(), joints, mesh.inverse_binds.as_deref());
        }
    }
}
