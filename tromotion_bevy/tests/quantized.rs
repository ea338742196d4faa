//! A quantised character (KHR_mesh_quantization: u16 positions, i16 normals,
//! the dequantisation in the inverse bind matrices, as gltfpack writes it)
//! plays in Bevy through `register_dequantizing_asset_source`, and its
//! skinned vertices — computed from Bevy's own mesh, bind poses and joint
//! `GlobalTransform`s, as the GPU skins — match the unquantised original's
//! within the quantisation step.

mod common;

use bevy::mesh::skinning::{SkinnedMesh, SkinnedMeshInverseBindposes};
use bevy::mesh::{Mesh, Mesh3d, VertexAttributeValues};
use bevy::prelude::*;
use common::*;
use tromotion_bevy::core::gltf::{quantize_glb, QuantizedType};
use tromotion_bevy::WritebackMode;

/// World positions of every skinned vertex below `character`, in mesh order.
fn skinned_vertices(app: &mut App, character: Entity) -> Vec<Vec3> {
    let mut out = Vec::new();
    let mut q = app.world_mut().query::<(Entity, &Mesh3d, &SkinnedMesh)>();
    let mut found: Vec<(Entity, Handle<Mesh>, SkinnedMesh)> = q.iter(app.world()).map(|(e, m, s)| (e, m.0.clone(), s.clone())).collect();
    found.retain(|(e, _, _)| {
        let mut at = Some(*e);
        while let Some(x) = at {
            if x == character {
                return true;
            }
            at = app.world().get::<ChildOf>(x).map(ChildOf::parent);
        }
        false
    });
    found.sort_by_key(|(e, _, _)| app.world().get::<Name>(*e).map(|n| n.to_string()));
    for (_, mesh, skin) in found {
        let meshes = app.world().resource::<Assets<Mesh>>();
        let mesh = meshes.get(&mesh).unwrap();
        let Some(VertexAttributeValues::Float32x3(positions)) = mesh.attribute(Mesh::ATTRIBUTE_POSITION) else { panic!("float positions") };
        let Some(VertexAttributeValues::Uint16x4(joints)) = mesh.attribute(Mesh::ATTRIBUTE_JOINT_INDEX) else { panic!("joints") };
        let Some(VertexAttributeValues::Float32x4(weights)) = mesh.attribute(Mesh::ATTRIBUTE_JOINT_WEIGHT) else { panic!("weights") };
        let binds = app.world().resource::<Assets<SkinnedMeshInverseBindposes>>().get(&skin.inverse_bindposes).unwrap();
        let matrices: Vec<Mat4> = skin.joints.iter().zip(binds.iter()).map(|(&j, b)| global(app, j).to_matrix() * *b).collect();
        for ((p, j), w) in positions.iter().zip(joints).zip(weights) {
            let p = Vec3::from(*p);
            out.push((0..4).map(|k| w[k] * matrices[j[k] as usize].transform_point3(p)).sum());
        }
    }
    out
}

#[test]
fn a_quantized_character_plays_and_skins_like_its_original() {
    let dir = temp_dir("quantized");
    std::fs::create_dir_all(dir.join("demo")).unwrap();
    let original = std::fs::read(assets_dir().join("demo/character.glb")).unwrap();
    let (quantized, step) =
        quantize_glb(&original, QuantizedType { component: 5123, normalized: false }, Some(QuantizedType { component: 5122, normalized: true })).unwrap();
    std::fs::write(dir.join("demo/character.glb"), &original).unwrap();
    std::fs::write(dir.join("quantized.glb"), &quantized).unwrap();
    std::fs::copy(assets_dir().join("demo/character.sm.ron"), dir.join("demo/character.sm.ron")).unwrap();
    let mut app = app_with_source(&dir, false, true);
    let at = Transform::from_xyz(0.0, 0.0, 0.0);
    // Paused until both are bound (they may bind in different frames), then
    // run in step.
    let setup = |a: &mut tromotion_bevy::TroMotionAnimator| {
        a.writeback = WritebackMode::GlobalTransforms;
        a.paused = true;
    };
    let plain = spawn_character(&mut app, "demo/character.glb", "demo/character.sm.ron", at, setup);
    let packed = spawn_character(&mut app, "quantized.glb", "demo/character.sm.ron", at, setup);
    bind(&mut app, &[plain, packed]);
    for c in [plain, packed] {
        animator_mut(&mut app, c).paused = false;
    }
    let mut worst = 0.0f32;
    for _ in 0..5 {
        run(&mut app, 7);
        assert_eq!(runtime(&app, plain).model_matrices(), runtime(&app, packed).model_matrices(), "same pose");
        let (a, b) = (skinned_vertices(&mut app, plain), skinned_vertices(&mut app, packed));
        assert_eq!(a.len(), b.len());
        assert!(!a.is_empty());
        for (x, y) in a.iter().zip(&b) {
            worst = worst.max(x.distance(*y));
        }
    }
    println!("quantized demo in Bevy: step {step:.2e}, worst skinned vertex {worst:.2e}");
    // Half a step per axis (√3/2 step in length), plus f32 rounding of the folded bind poses.
    assert!(worst <= 0.87 * step + 2e-5, "worst {worst}, step {step}");
    drop(app);
    let _ = std::fs::remove_dir_all(&dir);
}
