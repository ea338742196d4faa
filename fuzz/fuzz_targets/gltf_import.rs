//! Fuzzes the glTF/GLB importer of `tromotion_core`, then drives every
//! imported clip and mesh through the runtime jobs the way an application
//! would. Importer and job errors are expected; a panic, a hang or an absurd
//! allocation is a bug.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tromotion_core::glam::{Mat4, Vec3};
use tromotion_core::gltf::{import_slice, GltfImport, ImportOptions, ImportedSkeleton};
use tromotion_core::gltf::SceneEvaluator;
use tromotion_core::{
    CpuSkinningJob, GlamBackend, LocalToModelJob, LoopMode, MorphedSkinningJob, SamplingContext, SamplingJob, SkinningMatricesJob, JointTransform,
};

/// 16 MiB: larger inputs are rejected by the importer before parsing.
const MAX_FILE_BYTES: u64 = 16 << 20;

fuzz_target!(|data: &[u8]| {
    let options = ImportOptions { max_file_bytes: MAX_FILE_BYTES, ..Default::default() };
    let Ok(import) = import_slice::<GlamBackend>(data, None, &options) else { return };
    exercise(&import, data);
});

/// A playback time taken from the input (its last four bytes as an `f32`; may
/// be NaN, infinite or negative, which the jobs must reject or clamp).
fn input_time(data: &[u8]) -> f32 {
    let mut bits = [0u8; 4];
    let tail = &data[data.len().saturating_sub(4)..];
    bits[..tail.len()].copy_from_slice(tail);
    f32::from_le_bytes(bits)
}

/// Skinning matrices of `skeleton` for `pose`, or `None` when a job refused.
fn skinning_matrices(imported: &ImportedSkeleton, pose: &[JointTransform]) -> Option<Vec<Mat4>> {
    let skeleton = &imported.skeleton;
    let mut model = vec![Mat4::IDENTITY; skeleton.joint_count()];
    LocalToModelJob { skeleton, input: pose, output: &mut model }.run().ok()?;
    let mut skinning = vec![Mat4::IDENTITY; skeleton.joint_count()];
    SkinningMatricesJob { skeleton, local_to_model: &model, output: &mut skinning }.run().ok()?;
    Some(skinning)
}

/// CPU-skins every mesh bound to skeleton `s` with `skinning`.
fn skin_meshes(import: &GltfImport, s: usize, skinning: &[Mat4]) {
    for mesh in import.meshes.iter().filter(|m| m.skeleton == s) {
        let n = mesh.mesh.vertex_count();
        let mut positions = vec![Vec3::ZERO; n];
        let mut normals = vec![Vec3::ZERO; if mesh.mesh.normals().is_some() { n } else { 0 }];
        let _ = CpuSkinningJob { skinning_matrices: skinning, mesh: &mesh.mesh, out_positions: &mut positions, out_normals: Some(&mut normals) }
            .run();
        let _ = CpuSkinningJob { skinning_matrices: skinning, mesh: &mesh.mesh, out_positions: &mut positions, out_normals: None }.run();
        // Morph targets (quantised offsets included) at their default weights and at 1.
        if let Some(targets) = &mesh.morph_targets {
            for weights in [targets.default_weights().to_vec(), vec![1.0; targets.len()]] {
                let _ = MorphedSkinningJob { skinning_matrices: skinning, mesh: &mesh.mesh, targets, weights: &weights, out_positions: &mut positions, out_normals: Some(&mut normals) }.run();
            }
        }
    }
}

fn exercise(import: &GltfImport, data: &[u8]) {
    // Rest pose of every skeleton (meshes whose skeleton has no clip too).
    for (s, imported) in import.skeletons.iter().enumerate() {
        if let Some(skinning) = skinning_matrices(imported, imported.skeleton.rest_pose()) {
            skin_meshes(import, s, &skinning);
        }
    }
    let t_input = input_time(data);
    // The whole scene with morph targets applied: morph curves, node matrices.
    let mut scene = SceneEvaluator::new(import).applying_morph_targets();
    for clip in &import.clips {
        let _ = scene.evaluate(Some(&clip.name), t_input);
        for curve in clip.clip.curves() {
            let _ = curve.sample(t_input);
        }
    }
    for clip in &import.clips {
        let Some(imported) = import.skeletons.get(clip.skeleton) else { continue };
        let skeleton = &imported.skeleton;
        let duration = clip.clip.duration_seconds();
        let mut context = SamplingContext::for_clip(&clip.clip);
        let mut pose = skeleton.rest_pose().to_vec();
        let times = [
            (0.0, LoopMode::Once),
            (duration * 0.5, LoopMode::Once),
            (duration, LoopMode::Once),
            (t_input, LoopMode::Once),
            (t_input, LoopMode::Repeat),
            (duration * 0.25, LoopMode::Repeat),
        ];
        for (time_seconds, loop_mode) in times {
            let sampled = SamplingJob { skeleton, clip: &clip.clip, time_seconds, loop_mode, context: &mut context, output: &mut pose }.run();
            if sampled.is_err() {
                continue;
            }
            if let Some(skinning) = skinning_matrices(imported, &pose) {
                skin_meshes(import, clip.skeleton, &skinning);
            }
        }
    }
}
