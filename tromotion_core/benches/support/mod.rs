//! Rigs shared by the benchmarks: the generated demo character, the
//! `../shared/assets` characters when present, and generated skeletons.

#![allow(dead_code)]

use tromotion_core::glam::{Quat, Vec3};
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::*;

/// A skeleton with its clips (and its first skinned mesh, if any).
pub struct Rig {
    /// Short name used as the benchmark id.
    pub name: String,
    /// Runtime skeleton.
    pub skeleton: Skeleton,
    /// Clips bound to `skeleton`.
    pub clips: Vec<Clip>,
    /// The largest skinned mesh of the rig.
    pub mesh: Option<SkinnedVertices>,
}

impl Rig {
    /// The two clips a character frame blends: "Walking"/"Running" (or
    /// "Walk"/"Run") when the rig has them, else the first two clips.
    pub fn frame_clips(&self) -> (&Clip, &Clip) {
        let [a, b] = self.frame_clip_indices();
        (&self.clips[a], &self.clips[b])
    }

    /// Indices of [`Rig::frame_clips`] (resolve once, not per frame).
    pub fn frame_clip_indices(&self) -> [usize; 2] {
        let find = |names: &[&str]| self.clips.iter().position(|c| names.iter().any(|n| c.name().eq_ignore_ascii_case(n)));
        [find(&["Walking", "Walk"]).unwrap_or(0), find(&["Running", "Run"]).unwrap_or(1 % self.clips.len())]
    }
}

/// A branching skeleton of `n` joints (each joint's parent is `(i - 1) / 3`)
/// and four 1 s clips with 31 LINEAR keys on every joint's T, R and S.
pub fn generated(n: usize) -> Rig {
    let mut raw = RawSkeleton::new();
    for i in 0..n {
        raw.add_joint(format!("j{i}"), (i > 0).then(|| (i - 1) / 3), JointTransform::from_arrays([0.0, 0.1, 0.0], [0.0, 0.0, 0.0, 1.0], [1.0; 3]));
    }
    let skeleton = raw.build().unwrap();
    let clips = (0..4)
        .map(|c| {
            let mut clip = RawClip::new(format!("c{c}"), 1.0);
            let times: Vec<f32> = (0..31).map(|k| k as f32 / 30.0).collect();
            for j in 0..n {
                let phase = j as f32 * 0.1 + c as f32;
                clip.translations.push(RawTrack { joint: j, interpolation: Interpolation::Linear, times: times.clone(), values: times.iter().map(|t| Vec3::new(0.0, 0.1, (t * 6.0 + phase).sin() * 0.01)).collect() });
                clip.rotations.push(RawTrack { joint: j, interpolation: Interpolation::Linear, times: times.clone(), values: times.iter().map(|t| Quat::from_rotation_z((t * 6.0 + phase).sin() * 0.3)).collect() });
                clip.scales.push(RawTrack { joint: j, interpolation: Interpolation::Linear, times: times.clone(), values: times.iter().map(|t| Vec3::splat(1.0 + 0.01 * (t + phase).sin())).collect() });
            }
            clip.build(n).unwrap()
        })
        .collect();
    Rig { name: format!("gen{n}"), skeleton, clips, mesh: None }
}

fn import(name: &str, path: &str) -> Rig {
    let import = import_file::<GlamBackend>(path, &ImportOptions::default()).unwrap_or_else(|e| panic!("{path}: {e}"));
    // The skeleton with the most clips (the animated one).
    let skel = (0..import.skeletons.len()).max_by_key(|&s| import.clips.iter().filter(|c| c.skeleton == s).count()).unwrap();
    let clips = import.clips.iter().filter(|c| c.skeleton == skel).map(|c| c.clip.clone()).collect();
    let mesh = import.meshes.iter().filter(|m| m.skeleton == skel).max_by_key(|m| m.mesh.vertex_count()).map(|m| m.mesh.clone());
    Rig { name: name.to_owned(), skeleton: import.skeletons[skel].skeleton.clone(), clips, mesh }
}

/// The generated demo character (always in the repository).
pub fn demo() -> Rig {
    import("demo", concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/demo/character.glb"))
}

/// `../shared/assets` characters, each only if present.
pub fn shared() -> Vec<Rig> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/assets");
    let mut out = Vec::new();
    for (name, file) in [("RobotExpressive", "RobotExpressive.glb"), ("Fox", "Fox.glb"), ("Alien", "Alien_Scolitex.glb"), ("RiggedFigure", "RiggedFigure.glb")] {
        let path = format!("{dir}/{file}");
        if std::path::Path::new(&path).exists() {
            out.push(import(name, &path));
        } else {
            eprintln!("SKIPPED rig {name}: {path} not found (../shared/assets is optional)");
        }
    }
    out
}

/// RobotExpressive when present, else the demo character.
pub fn robot_or_demo() -> Rig {
    shared().into_iter().find(|r| r.name == "RobotExpressive").unwrap_or_else(demo)
}

/// Demo, shared characters, then generated 64 / 256 / 1024-joint skeletons.
pub fn rigs() -> Vec<Rig> {
    let mut out = vec![demo()];
    out.extend(shared());
    for n in [64, 256, 1024] {
        out.push(generated(n));
    }
    out
}

/// A whole character frame as ozz's benchmarks count it — sample two clips
/// at the same normalised time, blend them (weight 0.4 on the second),
/// local-to-model, skinning matrices — run through the library's own
/// per-frame path: a [`CharacterRuntime`] whose machine has one 1D blend
/// space over the rig's two frame clips.
pub struct Character {
    runtime: CharacterRuntime,
}

impl Character {
    /// The runtime for `rig`, skinning matrices on.
    pub fn new(rig: &Rig) -> Self {
        let (a, b) = rig.frame_clips();
        let text = format!(
            r#"(variables: [(name: "weight", value: Float(0.4))], layers: [(name: "base", initial: "Blend", states: [(name: "Blend", motion: BlendSpace1D(variable: "weight", samples: [("{}", 0.0), ("{}", 1.0)], root_motion: KeepInPose))])])"#,
            a.name(),
            b.name()
        );
        let machine = tromotion_core::state_machine::StateMachine::from_ron(&text, "frame.sm.ron", &rig.skeleton, &rig.clips).unwrap();
        let runtime = CharacterRuntime::with_state_machine(std::sync::Arc::new(rig.skeleton.clone()), std::sync::Arc::new(machine)).with_skinning(tromotion_core::character::SkinningOutput::ModelSpace);
        Self { runtime }
    }

    /// Advances by `dt_seconds` and runs the frame.
    pub fn frame(&mut self, dt_seconds: f32) {
        self.runtime.run_frame(&FrameInput::new(dt_seconds)).unwrap();
    }

    /// The skinning matrices of the last frame.
    pub fn skinning(&self) -> &[tromotion_core::glam::Mat4] {
        self.runtime.skinning_matrices().unwrap_or_default()
    }
}
