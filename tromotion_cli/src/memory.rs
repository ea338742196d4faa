//! `tromotion memory`: per clip, the glTF key data size against the TroMotion
//! runtime clip, then the skeleton and what one character instance needs
//! (with a machine: with skinning matrices, and as the Bevy plugin keeps it).
//! Markdown tables; sizes in bytes, counting `Vec` capacities.

use crate::machine::{load_machine, Model};
use std::fmt::Write;
use std::mem::size_of;
use std::sync::Arc;
use tromotion_core::character::{CharacterDriver, CharacterRuntime, SkinningOutput};
use tromotion_core::{FiredEvent, JointTransform, SamplingContext};

/// The report for the model at `model_path`, with a state machine's instance
/// and context when `machine_path` is given; with `compressed`, the machine
/// samples compressed clips (`StateMachine::compress_clips_with_shells`,
/// default precision, shells at each joint's farthest skinned vertex), and
/// a table compares the clips it samples.
pub fn memory_text(model_path: &str, machine_path: Option<&str>, compressed: bool) -> Result<String, String> {
    let model = Model::load(model_path)?;
    let skeleton = model.skeleton();
    let joints = skeleton.joint_count();
    let cell = |s: &str| s.replace('|', "\\|");
    let mut s = String::new();
    let sk = &model.import.skeletons[model.skeleton];
    let _ = writeln!(s, "# Memory: {model_path}\n");
    let _ = writeln!(
        s,
        "Skeleton {} of {} ('{}'): {joints} joints, {} bytes (`Skeleton::memory_bytes`; its name table is approximate).\n",
        model.skeleton,
        model.import.skeletons.len(),
        sk.name,
        skeleton.memory_bytes()
    );

    let _ = writeln!(s, "| Clip | Keys | glTF accessor bytes | TroMotion bytes | Ratio |");
    let _ = writeln!(s, "|---|---:|---:|---:|---:|");
    let ratio = |runtime: usize, source: usize| if source == 0 { "-".to_owned() } else { format!("{:.2}", runtime as f64 / source as f64) };
    let (mut keys_total, mut source_total, mut runtime_total) = (0, 0, 0);
    let clips = model.import.clips.iter().filter(|c| c.skeleton == model.skeleton);
    for c in clips.clone() {
        let clip = &c.clip;
        let keys: usize =
            [clip.translation_tracks(), clip.rotation_tracks(), clip.scale_tracks()].iter().flat_map(|t| t.iter()).map(|h| h.key_count as usize).sum();
        let runtime = clip.memory_bytes();
        let _ = writeln!(s, "| {} | {keys} | {} | {runtime} | {} |", cell(&c.name), c.source_accessor_bytes, ratio(runtime, c.source_accessor_bytes));
        keys_total += keys;
        source_total += c.source_accessor_bytes;
        runtime_total += runtime;
    }
    let _ = writeln!(s, "| **Total** ({} clips) | {keys_total} | {source_total} | {runtime_total} | {} |", clips.count(), ratio(runtime_total, source_total));
    let others = model.import.clips.iter().filter(|c| c.skeleton != model.skeleton).count();
    if others > 0 {
        let _ = writeln!(s, "\n({others} clips of other skeletons not counted.)");
    }

    let matrices =
        |what: &str| (format!("{what} ({joints} × {} B)", size_of::<tromotion_core::glam::Mat4>()), joints * size_of::<tromotion_core::glam::Mat4>());
    let pose = (format!("Pose buffer ({joints} joints × {} B `JointTransform`)", size_of::<JointTransform>()), joints * size_of::<JointTransform>());
    let table = |s: &mut String, parts: &[(String, usize)], total: &str| {
        let _ = writeln!(s, "| Part | Bytes |");
        let _ = writeln!(s, "|---|---:|");
        for (name, bytes) in parts {
            let _ = writeln!(s, "| {name} | {bytes} |");
        }
        let _ = writeln!(s, "| **{total}** | {} |", parts.iter().map(|p| p.1).sum::<usize>());
    };
    let Some(path) = machine_path else {
        // Jobs only: two sampled poses' contexts, a pose, model and skinning matrices.
        let largest = model.clips.iter().max_by_key(|c| c.track_count());
        let max_tracks = largest.map_or(0, |c| c.track_count());
        let parts = vec![
            (
                format!("2 × `SamplingContext` (sized for '{}', {max_tracks} tracks)", cell(largest.map_or("-", |c| c.name()))),
                2 * SamplingContext::new(max_tracks).memory_bytes(),
            ),
            pose,
            matrices("Model-space matrices"),
            matrices("Skinning matrices"),
        ];
        let _ = writeln!(s, "\nPer character instance (jobs only):\n");
        table(&mut s, &parts, "Total per instance");
        return Ok(s);
    };
    // A `CharacterRuntime` driven by the machine, in both skinning
    // configurations: exactly what it owns (checked against `memory_bytes`).
    let mut machine = load_machine(path, &model)?;
    let file = cell(std::path::Path::new(path).file_name().map_or(path.into(), |f| f.to_string_lossy()).as_ref());
    if compressed {
        let exact: Vec<usize> = machine.clips().iter().map(|c| c.memory_bytes()).collect();
        crate::machine::compress_machine(&mut machine, &model)?;
        let _ = writeln!(s, "\nClips {file} samples, exact and compressed, as the Bevy plugin keeps them by default (0.01 cm at each joint's farthest skinned vertex; a clip that misses the bound stays exact; a compressed clip's exact form keeps only its timing, events, curves and root-motion tracks):\n");
        let _ = writeln!(s, "| Machine clip | Exact bytes | Compressed bytes | Exact form kept | Sampled from |");
        let _ = writeln!(s, "|---|---:|---:|---:|---|");
        let (mut exact_total, mut kept_total) = (0, 0);
        for (i, clip) in machine.clips().iter().enumerate() {
            let packed = machine.compressed_clip(i);
            let from = if packed.is_some() { "compressed" } else { "exact" };
            let shown = packed.map_or("-".to_owned(), |c| c.memory_bytes().to_string());
            let before = exact.get(i).copied().unwrap_or(0);
            let kept = clip.memory_bytes() + packed.map_or(0, |c| c.memory_bytes());
            let _ = writeln!(s, "| {} | {before} | {shown} | {} | {from} |", cell(clip.name()), clip.memory_bytes());
            exact_total += before;
            kept_total += kept;
        }
        let _ = writeln!(s, "| **Total** | {exact_total} | | | {kept_total} bytes in all (compressed + what is kept exact) |");
    }
    let machine = Arc::new(machine);
    let character_parts = |output: SkinningOutput| -> Result<Vec<(String, usize)>, String> {
        let character = CharacterRuntime::with_state_machine(Arc::new(skeleton.clone()), machine.clone()).with_skinning(output);
        let CharacterDriver::StateMachine { instance, context, .. } = character.driver() else { return Err("not a state machine driver".into()) };
        let events = character.events().capacity();
        let skinning = match output {
            SkinningOutput::ModelSpace => matrices("Skinning matrices"),
            SkinningOutput::None => ("Skinning matrices (none: `SkinningOutput::None`)".to_owned(), 0),
        };
        let parts = vec![
            pose.clone(),
            matrices("Model-space matrices"),
            skinning,
            (format!("Event buffer ({events} × {} B)", size_of::<FiredEvent>()), events * size_of::<FiredEvent>()),
            (format!("`StateMachineInstance` ({file})"), instance.memory_bytes()),
            (format!("`StateMachineContext` ({file}, {} layers)", machine.layer_count()), context.memory_bytes()),
            (
                "`CharacterRuntime` itself (buffer headers, driver enum, clock)".to_owned(),
                size_of::<CharacterRuntime>()
                    - size_of::<tromotion_core::state_machine::StateMachineInstance>()
                    - size_of::<tromotion_core::state_machine::StateMachineContext>(),
            ),
        ];
        let total: usize = parts.iter().map(|p| p.1).sum();
        if total != character.memory_bytes() {
            return Err(format!("internal: parts sum to {total} B but CharacterRuntime::memory_bytes is {}", character.memory_bytes()));
        }
        Ok(parts)
    };
    let with = character_parts(SkinningOutput::ModelSpace)?;
    let plugin = character_parts(SkinningOutput::None)?;
    let _ = writeln!(s, "\nPer character instance: a `CharacterRuntime` driven by {file}, in the two configurations of its skinning stage.\n");
    let _ = writeln!(
        s,
        "With skinning matrices (`SkinningOutput::ModelSpace`: the core keeps `model × inverse bind` for CPU skinning or an engine that uploads a model-space palette; `tromotion simulate` and the core benchmarks run this way):\n"
    );
    table(&mut s, &with, "Total with skinning matrices");
    let _ = writeln!(
        s,
        "\nAs the Bevy plugin keeps it (`SkinningOutput::None`: the plugin makes its world-space skin rows from the model-space matrices and the inverse binds in one pass, so the core keeps no skinning-matrix buffer). **Total per instance** is this configuration:\n"
    );
    table(&mut s, &plugin, "Total per instance");
    let row_bytes = joints * size_of::<tromotion_core::glam::Mat4>();
    let _ = writeln!(
        s,
        "\nNot counted (engine side, outside `CharacterRuntime`): in `WritebackMode::SkinMatrices` the plugin's `TroMotionSkin` holds the world-space skin rows it copies into Bevy's skin uniforms ({joints} × {} B = {row_bytes} B); `GlobalTransforms` and `Transforms` modes hold none. Bevy's own skin uniforms hold one row per skin joint in every mode.",
        size_of::<tromotion_core::glam::Mat4>()
    );
    Ok(s)
}
