//! The default writeback, [`WritebackMode::SkinMatrices`], checked without a
//! GPU: the rows it puts into Bevy's skin uniforms (the same function the
//! render world's `copy_skin_matrices` calls, on a test buffer) equal what
//! Bevy's own `extract_skins` computes from joint `GlobalTransform`s, and the
//! skinned meshes' `Aabb`s it computes from the skinning matrices enclose
//! every skinned vertex and follow the animation.

mod common;

use bevy::camera::primitives::Aabb;
use bevy::mesh::skinning::{SkinnedMesh, SkinnedMeshInverseBindposes};
use bevy::prelude::*;
use common::*;
use tromotion_bevy::writeback::{skinned_aabb, write_skin_rows, TroMotionBounds};
use tromotion_bevy::{TroMotionSkin, WritebackMode};
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::{CpuSkinningJob, GlamBackend};

fn walking(a: &mut tromotion_bevy::TroMotionAnimator) {
    a.set_float("speed", 1.4).unwrap();
}

/// `(mesh entity, SkinnedMesh)` of every skinned mesh below `character`.
fn skinned_meshes(app: &mut App, character: Entity) -> Vec<(Entity, SkinnedMesh)> {
    let world = app.world_mut();
    let mut q = world.query::<(Entity, &SkinnedMesh)>();
    let joints = runtime_joints(world, character);
    q.iter(world).filter(|(_, m)| m.joints.iter().all(|j| joints.contains(j))).map(|(e, m)| (e, m.clone())).collect()
}

fn runtime_joints(world: &World, character: Entity) -> Vec<Entity> {
    world.get::<tromotion_bevy::TroMotionRuntime>(character).expect("bound").joint_entities().to_vec()
}

#[test]
fn skin_uniform_rows_equal_bevys_extraction_from_joint_globals() {
    let mut app = app();
    let start = Transform::from_xyz(1.0, 0.0, -2.0).with_rotation(Quat::from_rotation_y(0.7));
    let direct = spawn_demo(&mut app, start, walking);
    let globals = spawn_demo(&mut app, start, |a| {
        walking(a);
        a.writeback = WritebackMode::GlobalTransforms;
    });
    assert_eq!(animator(&app, direct).writeback, WritebackMode::SkinMatrices, "the default mode");
    bind(&mut app, &[direct, globals]);
    run(&mut app, 40);
    let direct_meshes = skinned_meshes(&mut app, direct);
    let globals_meshes = skinned_meshes(&mut app, globals);
    assert!(!direct_meshes.is_empty() && direct_meshes.len() == globals_meshes.len());
    let skin = app.world().get::<TroMotionSkin>(direct).expect("SkinMatrices mode has a TroMotionSkin");
    let r = runtime(&app, direct);
    let world_skinning = skin.world_skinning_matrices().to_vec();
    let root = global(&app, direct).to_matrix();
    let bindposes = app.world().resource::<Assets<SkinnedMeshInverseBindposes>>();
    let mut rows_checked = 0;
    for ((_, ours), (_, theirs)) in direct_meshes.iter().zip(&globals_meshes) {
        // Our rows, through the function the render world uses.
        let joints: Vec<u16> = ours.joints.iter().map(|e| r.joint_entities().iter().position(|x| x == e).unwrap() as u16).collect();
        let mut rows = vec![Mat4::ZERO; joints.len()];
        write_skin_rows(&mut rows, &world_skinning, root, r.model_matrices(), &joints, None);
        // Bevy's extract_skins: joint GlobalTransform.affine() × inverse bindpose.
        let inverse = bindposes.get(&theirs.inverse_bindposes).expect("bindposes loaded");
        for (k, (&joint, row)) in theirs.joints.iter().zip(&rows).enumerate() {
            let bevy_row = Mat4::from(global(&app, joint).affine()) * inverse[k];
            assert_mat_eq(*row, bevy_row, &format!("skin row {k}"));
            rows_checked += 1;
        }
    }
    assert!(rows_checked >= 20, "{rows_checked} rows");
    // Meshes with their own inverse binds take them instead of the skeleton's.
    let own: Vec<Mat4> = (0..2).map(|k| Mat4::from_translation(Vec3::splat(k as f32 + 1.0))).collect();
    let mut rows = vec![Mat4::ZERO; 2];
    write_skin_rows(&mut rows, &world_skinning, root, r.model_matrices(), &[3, 5], Some(&own));
    assert_mat_eq(rows[0], root * r.model_matrices()[3] * own[0], "own inverse bind 0");
    assert_mat_eq(rows[1], root * r.model_matrices()[5] * own[1], "own inverse bind 1");
    // Out-of-range joints leave their rows alone.
    let mut rows = vec![Mat4::ZERO; 1];
    write_skin_rows(&mut rows, &world_skinning, root, r.model_matrices(), &[u16::MAX], None);
    assert_eq!(rows[0], Mat4::ZERO);
}

#[test]
fn skinned_bounds_enclose_every_skinned_vertex_and_follow_the_animation() {
    let mut app = app();
    let start = Transform::from_xyz(-0.5, 0.0, 3.0).with_rotation(Quat::from_rotation_y(-1.1));
    let c = spawn_demo(&mut app, start, walking);
    bind(&mut app, &[c]);
    run(&mut app, 2);
    let import = import_file::<GlamBackend>(assets_dir().join("demo/character.glb"), &ImportOptions::default()).unwrap();
    let meshes = skinned_meshes(&mut app, c);
    assert!(!meshes.is_empty());
    for (e, _) in &meshes {
        assert!(app.world().get::<TroMotionBounds>(*e).is_some(), "TroMotion computes this mesh's bounds");
        assert!(app.world().get::<bevy::camera::visibility::DynamicSkinnedMeshBounds>(*e).is_none(), "Bevy's (stale-joint) bounds are off");
    }
    let mut centres = Vec::new();
    for frame in 0..60 {
        app.update();
        if frame % 10 != 0 {
            continue;
        }
        let skin = app.world().get::<TroMotionSkin>(c).unwrap().world_skinning_matrices().to_vec();
        // Every vertex of the core's CPU skinning (world space) is inside the
        // mesh's Aabb (in the mesh entity's space).
        let mut checked = 0;
        for (entity, _) in &meshes {
            let aabb = *app.world().get::<Aabb>(*entity).expect("an Aabb");
            let from_world = global(&app, *entity).affine().inverse();
            let (lo, hi) = (Vec3::from(aabb.min()), Vec3::from(aabb.max()));
            for m in import.meshes.iter().filter(|m| m.skeleton == 0) {
                let mut positions = vec![Vec3::ZERO; m.mesh.vertex_count()];
                CpuSkinningJob { skinning_matrices: &skin, mesh: &m.mesh, out_positions: &mut positions, out_normals: None }.run().unwrap();
                // Only this entity's primitive: its vertex count matches.
                let Some(mesh3d) = app.world().get::<Mesh3d>(*entity) else { continue };
                let count = app.world().resource::<Assets<Mesh>>().get(&mesh3d.0).map(|x| x.count_vertices());
                if count != Some(m.mesh.vertex_count()) {
                    continue;
                }
                for p in positions {
                    let q = from_world.transform_point3(p);
                    assert!(q.cmpge(lo - 1e-3).all() && q.cmple(hi + 1e-3).all(), "frame {frame}: vertex {q} outside {lo}..{hi}");
                    checked += 1;
                }
            }
            centres.push(global(&app, *entity).transform_point(Vec3::from(aabb.center)));
        }
        assert!(checked > 100, "{checked} vertices checked");
    }
    let travelled = centres.first().unwrap().distance(*centres.last().unwrap());
    assert!(travelled > 0.5, "the bounds follow the walking character ({travelled} m)");
}

#[test]
fn skinned_aabb_is_the_union_of_the_moved_joint_boxes() {
    // Two unit boxes, one moved by +2 x, one scaled ×3 and turned 90° about z.
    let boxes = [(0usize, Vec3::ZERO, Vec3::splat(0.5)), (1, Vec3::new(0.0, 1.0, 0.0), Vec3::new(1.0, 0.5, 0.5))];
    let m = [Mat4::from_translation(Vec3::X * 2.0), Mat4::from_scale_rotation_translation(Vec3::splat(3.0), Quat::from_rotation_z(std::f32::consts::FRAC_PI_2), Vec3::ZERO)];
    let (lo, hi) = skinned_aabb(boxes.into_iter(), |k| m.get(k).copied(), bevy::math::Affine3A::IDENTITY).unwrap();
    // Box 1 turned: x ∈ -3·1.5..-3·0.5 = -4.5..-1.5, y ∈ -3..3, z ∈ -1.5..1.5; box 0: x 1.5..2.5.
    assert!(lo.abs_diff_eq(Vec3::new(-4.5, -3.0, -1.5), 1e-5), "{lo}");
    assert!(hi.abs_diff_eq(Vec3::new(2.5, 3.0, 1.5), 1e-5), "{hi}");
    // Into an entity space moved by -1 y.
    let (lo2, _) = skinned_aabb(boxes.into_iter(), |k| m.get(k).copied(), bevy::math::Affine3A::from_translation(Vec3::NEG_Y)).unwrap();
    assert!(lo2.abs_diff_eq(Vec3::new(-4.5, -4.0, -1.5), 1e-5), "{lo2}");
    // No joint box, no bounds; joints without a matrix are skipped.
    assert!(skinned_aabb(std::iter::empty(), |k| m.get(k).copied(), bevy::math::Affine3A::IDENTITY).is_none());
    assert!(skinned_aabb([(7usize, Vec3::ZERO, Vec3::ONE)].into_iter(), |k| m.get(k).copied(), bevy::math::Affine3A::IDENTITY).is_none());
}
