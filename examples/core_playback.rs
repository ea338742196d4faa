//! Plays the bundled demo character's clips with the engine-independent core
//! alone (no Bevy): sample → local-to-model → skinning matrices → CPU skinning,
//! printing where the root and the right hand are and the skinned mesh's height
//! over one walk cycle.
//!
//! `cargo run --example core_playback [-- MODEL.glb [CLIP]]`

use tromotion::glam::{Mat4, Vec3};
use tromotion::gltf::{import_file, ImportOptions};
use tromotion::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().unwrap_or_else(|| concat!(env!("CARGO_MANIFEST_DIR"), "/assets/demo/character.glb").to_owned());
    let clip_name = args.next().unwrap_or_else(|| "Walk".to_owned());
    let import = import_file::<GlamBackend>(&path, &ImportOptions::default())?;
    for warning in &import.warnings {
        eprintln!("warning: {warning}");
    }
    let clip = import.clips.iter().find(|c| c.name == clip_name).ok_or_else(|| {
        let names: Vec<&str> = import.clips.iter().map(|c| c.name.as_str()).collect();
        format!("no clip '{clip_name}' in {path}; clips: {}", names.join(", "))
    })?;
    let skeleton = &import.skeletons[clip.skeleton].skeleton;
    // Resolve names once, never per frame.
    let hand = skeleton.joint_index("hand.R").unwrap_or(skeleton.joint_count() - 1);
    let root = skeleton.joint_index("root").unwrap_or(0);

    // Buffers are allocated once; the per-frame jobs below allocate nothing.
    let n = skeleton.joint_count();
    let mut context = SamplingContext::for_clip(&clip.clip);
    let mut pose = skeleton.rest_pose().to_vec();
    let mut model = vec![Mat4::IDENTITY; n];
    let mut skinning = vec![Mat4::IDENTITY; n];
    let meshes: Vec<_> = import.meshes.iter().filter(|m| m.skeleton == clip.skeleton).collect();
    let mut positions: Vec<Vec<Vec3>> = meshes.iter().map(|m| vec![Vec3::ZERO; m.mesh.vertex_count()]).collect();

    println!("{} '{}': {:.2} s, {} joints, {} tracks", path, clip.name, clip.clip.duration_seconds(), n, clip.clip.track_count());
    println!("{:>6} {:>26} {:>26} {:>12}", "time", "root (m)", skeleton.joint_names()[hand].as_str(), "mesh top y");
    let frames = 12;
    for frame in 0..=frames {
        let time_seconds = clip.clip.duration_seconds() * frame as f32 / frames as f32;
        SamplingJob { skeleton, clip: &clip.clip, time_seconds, loop_mode: LoopMode::Repeat, context: &mut context, output: &mut pose }.run()?;
        LocalToModelJob { skeleton, input: &pose, output: &mut model }.run()?;
        SkinningMatricesJob { skeleton, local_to_model: &model, output: &mut skinning }.run()?;
        let mut top = f32::MIN;
        for (mesh, out) in meshes.iter().zip(&mut positions) {
            CpuSkinningJob { skinning_matrices: &skinning, mesh: &mesh.mesh, out_positions: out, out_normals: None }.run()?;
            top = out.iter().fold(top, |t, p| t.max(p.y));
        }
        let r = model[root].w_axis.truncate();
        let h = model[hand].w_axis.truncate();
        println!("{time_seconds:>6.3} {:>26} {:>26} {top:>12.3}", format!("({:.3}, {:.3}, {:.3})", r.x, r.y, r.z), format!("({:.3}, {:.3}, {:.3})", h.x, h.y, h.z));
    }
    Ok(())
}
