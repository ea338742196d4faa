//! The math abstraction: the glam and nalgebra backends give the same sampling,
//! local-to-model, skinning matrices and CPU-skinned vertices on the generated
//! demo character and on every ../shared asset, within 1e-5: unitless values
//! (rotations, scales, normals, matrix linear parts) relative to their magnitude
//! (at least 1), lengths (translations, positions) relative to
//! L = max(1, largest joint translation), as f32 allows.

mod support;

use std::path::Path;
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::*;

/// What a value's difference is measured against.
#[derive(Clone, Copy)]
enum Scale {
    /// A length: relative to the asset's size L.
    Length,
    /// Unitless, relative to the given magnitude.
    Unit(f32),
}

/// Everything computed for one clip at one time, flattened to `f32`s.
fn evaluate<M: MathBackend>(path: &Path) -> Vec<(String, Vec<(f32, Scale)>)> {
    let import = import_file::<M>(path, &ImportOptions::default()).unwrap();
    let mut out = Vec::new();
    let length = |v: [f32; 3]| v.map(|c| (c, Scale::Length));
    for clip in &import.clips {
        let skeleton = &import.skeletons[clip.skeleton].skeleton;
        let n = skeleton.joint_count();
        let mut ctx = SamplingContext::for_clip(&clip.clip);
        let mut pose = skeleton.rest_pose().to_vec();
        let mut model = vec![M::mat4_identity(); n];
        let mut skinning = vec![M::mat4_identity(); n];
        let d = clip.clip.duration_seconds();
        for time in [0.0, 0.1, d * 0.37, d * 0.5, d, d * 1.6] {
            SamplingJob { skeleton, clip: &clip.clip, time_seconds: time, loop_mode: LoopMode::Repeat, context: &mut ctx, output: &mut pose }.run().unwrap();
            LocalToModelJob { skeleton, input: &pose, output: &mut model }.run().unwrap();
            SkinningMatricesJob { skeleton, local_to_model: &model, output: &mut skinning }.run().unwrap();
            let mut values = Vec::new();
            for p in &pose {
                values.extend(length(M::vec3_to_array(p.translation)));
                // q and -q are the same rotation: compare with w >= 0.
                let q = M::quat_to_array(p.rotation);
                let s = if q[3] < 0.0 { -1.0 } else { 1.0 };
                values.extend(q.map(|c| (c * s, Scale::Unit(1.0))));
                values.extend(M::vec3_to_array(p.scale).map(|c| (c, Scale::Unit(1.0))));
            }
            for m in model.iter().chain(&skinning) {
                let a = M::mat4_to_cols_array(m);
                // Linear-part entries are compared relative to the matrix's largest
                // linear entry (RobotExpressive's armature is scaled by 100).
                let linear = [0, 1, 2, 4, 5, 6, 8, 9, 10].iter().map(|&i| a[i].abs()).fold(1.0, f32::max);
                values.extend(a.iter().enumerate().map(|(i, &c)| (c, if (12..15).contains(&i) { Scale::Length } else { Scale::Unit(linear) })));
            }
            for mesh in import.meshes.iter().filter(|m| m.skeleton == clip.skeleton) {
                let mut positions = vec![M::vec3(0.0, 0.0, 0.0); mesh.mesh.vertex_count()];
                let mut normals = vec![M::vec3(0.0, 0.0, 0.0); if mesh.mesh.normals().is_some() { mesh.mesh.vertex_count() } else { 0 }];
                CpuSkinningJob { skinning_matrices: &skinning, mesh: &mesh.mesh, out_positions: &mut positions, out_normals: Some(&mut normals) }.run().unwrap();
                for v in &positions {
                    values.extend(length(M::vec3_to_array(*v)));
                }
                for v in &normals {
                    values.extend(M::vec3_to_array(*v).map(|c| (c, Scale::Unit(1.0))));
                }
            }
            out.push((format!("{} @ {time}", clip.name), values));
        }
    }
    out
}

fn compare(path: &Path) -> (usize, f32) {
    let import = import_file::<GlamBackend>(path, &ImportOptions::default()).unwrap();
    let l = import.nodes.iter().map(|n| n.translation.iter().map(|c| c * c).sum::<f32>().sqrt()).fold(1.0, f32::max);
    let a = evaluate::<GlamBackend>(path);
    let b = evaluate::<NalgebraBackend>(path);
    assert_eq!(a.len(), b.len());
    let mut worst = 0.0f32;
    let mut count = 0;
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert_eq!(x.len(), y.len(), "{name}");
        for (i, (&(u, scale), &(v, _))) in x.iter().zip(y).enumerate() {
            let err = (u - v).abs() / u.abs().max(match scale { Scale::Length => l, Scale::Unit(s) => s });
            worst = worst.max(err);
            assert!(err <= 1e-5, "{}: {name} value {i}: glam {u} vs nalgebra {v}", path.display());
        }
        count += x.len();
    }
    (count, worst)
}

#[test]
fn glam_and_nalgebra_agree_on_the_demo_character() {
    let (n, worst) = compare(&support::demo_character());
    println!("demo character: {n} values, worst relative difference {worst:.2e}");
    assert!(n > 10_000);
}

#[test]
fn glam_and_nalgebra_agree_on_shared_assets() {
    let Some(dir) = support::shared_assets() else { return };
    for file in ["SimpleSkin.glb", "RiggedFigure.glb", "Fox.glb", "RobotExpressive.glb", "Alien_Scolitex.glb", "girl.glb"] {
        let (n, worst) = compare(&dir.join(file));
        println!("{file}: {n} values, worst relative difference {worst:.2e}");
    }
}
