//! Checks TroMotion against the independent reference (three.js, re-checked
//! with a float64 sampler) in `../shared/reference/`: joint world matrices,
//! skinning matrices, skinned vertex positions and node world matrices, for
//! every asset, clip and sample time listed in its `index.json`, within the
//! tolerances its README gives. Skips (with a notice) when `../shared` is absent.

use serde_json::Value;
use std::collections::HashMap;
use std::path::PathBuf;
use tromotion_core::glam::Mat4;
use tromotion_core::gltf::{import_file, GltfImport, ImportOptions, SceneEvaluator};

fn shared_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("TROMOTION_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    dir.join("reference/index.json").exists().then_some(dir)
}

fn f(v: &Value) -> f32 {
    v.as_f64().expect("number") as f32
}

/// Largest |translation| over all nodes: the README's length scale `L`.
fn length_scale(import: &GltfImport) -> f32 {
    import
        .nodes
        .iter()
        .map(|n| (n.translation[0].powi(2) + n.translation[1].powi(2) + n.translation[2].powi(2)).sqrt())
        .fold(1.0, f32::max)
}

#[derive(Default, Clone, Copy)]
struct MaxErr {
    rotation: f32,
    translation: f32,
    position: f32,
    node: f32,
}

struct Failure(String);

/// Element-wise comparison of a 4x4 (column-major) against the reference:
/// returns (max rotation/scale error, max translation error / L).
fn mat_err(ours: &Mat4, reference: &Value, l: f32) -> (f32, f32) {
    let ours = ours.to_cols_array();
    let r: Vec<f32> = reference.as_array().expect("matrix").iter().map(f).collect();
    let mut rot = 0.0f32;
    let mut tr = 0.0f32;
    for i in 0..16 {
        let e = (ours[i] - r[i]).abs();
        if (12..15).contains(&i) {
            tr = tr.max(e / l);
        } else {
            rot = rot.max(e);
        }
    }
    (rot, tr)
}

/// Without `../shared`: a printed notice, or under `CI=true` (CI always has
/// `../shared` beside the checkout) a failure, so a broken reference check
/// cannot pass silently.
fn missing_shared(what: &str) {
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("CI=true but {what} is missing: CI must run with ../shared beside the checkout");
    }
    println!("SKIPPED: {what} not found (../shared is optional outside CI)");
}

#[test]
fn matches_independent_reference() {
    let Some(shared) = shared_dir() else {
        missing_shared("../shared/reference (set TROMOTION_SHARED to its parent directory)");
        return;
    };
    let index: Value = serde_json::from_str(&std::fs::read_to_string(shared.join("reference/index.json")).unwrap()).unwrap();
    let mut imports: HashMap<String, GltfImport> = HashMap::new();
    let mut failures: Vec<Failure> = Vec::new();
    let mut rows = Vec::new();
    let mut files = 0;
    for entry in index["files"].as_array().unwrap() {
        let file = entry["file"].as_str().unwrap();
        let model = entry["model"].as_str().unwrap();
        let reference: Value = serde_json::from_str(&std::fs::read_to_string(shared.join("reference").join(file)).unwrap()).unwrap();
        let import = imports.entry(model.to_owned()).or_insert_with(|| {
            import_file(shared.join("assets").join(model), &ImportOptions::default()).unwrap_or_else(|e| panic!("{model}: {e}"))
        });
        files += 1;
        let l = length_scale(import);
        let tol = 1e-4f32;
        let clip = reference["clip"]["name"].as_str();
        let mut evaluator = SceneEvaluator::new(import);
        let mut max = MaxErr::default();
        // Static data first: skins, joint order, inverse bind matrices.
        for (s, rs) in reference["skins"].as_array().unwrap().iter().enumerate() {
            let ours = &import.skeletons[s];
            let joints: Vec<usize> = rs["joints"].as_array().unwrap().iter().map(|j| j.as_u64().unwrap() as usize).collect();
            let our_joints: Vec<usize> = ours.skin_joints.iter().map(|&j| ours.joint_nodes[j as usize]).collect();
            if joints != our_joints {
                failures.push(Failure(format!("{file}: skin {s} joint nodes differ")));
            }
        }
        let samples = reference["samples"].as_array().unwrap();
        for sample in samples {
            let clip_time = sample["clipTime"].as_f64().map_or(0.0, |t| t as f32);
            let token = sample["token"].as_str().unwrap_or("rest");
            let eval = evaluator.evaluate(clip, clip_time).unwrap();
            for rs in sample["skins"].as_array().unwrap() {
                let s = rs["index"].as_u64().unwrap() as usize;
                let skin = import.skeletons.iter().position(|k| k.skin_index == s).unwrap();
                for (what, ours, theirs) in [("jointWorld", &eval.skins[skin].joint_world, &rs["jointWorld"]), ("skinning", &eval.skins[skin].skinning, &rs["skinning"])] {
                    for (j, m) in theirs.as_array().unwrap().iter().enumerate() {
                        let (rot, tr) = mat_err(&ours[j], m, l);
                        max.rotation = max.rotation.max(rot);
                        max.translation = max.translation.max(tr);
                        if rot > tol || tr > tol {
                            failures.push(Failure(format!("{file} t={token}: skin {s} {what}[{j}] off by rotation {rot:.2e}, translation {tr:.2e}·L")));
                        }
                    }
                }
            }
            for (k, rm) in sample["skinnedMeshes"].as_array().unwrap().iter().enumerate() {
                let node = rm["node"].as_u64().unwrap() as usize;
                let prim = rm["primitive"].as_u64().unwrap() as usize;
                let Some(m) = import.meshes.iter().position(|m| m.node == node && m.primitive_index == prim) else {
                    failures.push(Failure(format!("{file}: skinned mesh #{k} (node {node} primitive {prim}) not imported")));
                    continue;
                };
                for (v, p) in rm["positions"].as_array().unwrap().iter().enumerate() {
                    let p: Vec<f32> = p.as_array().unwrap().iter().map(f).collect();
                    let ours = eval.positions[m][v].to_array();
                    let e = (0..3).map(|i| (ours[i] - p[i]).abs()).fold(0.0, f32::max) / l;
                    max.position = max.position.max(e);
                    if e > tol {
                        failures.push(Failure(format!("{file} t={token}: node {node} prim {prim} vertex {v}: {ours:?} vs {p:?} ({e:.2e}·L)")));
                    }
                }
            }
            for rn in sample["nodes"].as_array().unwrap() {
                let node = rn["node"].as_u64().unwrap() as usize;
                let (rot, tr) = mat_err(&eval.node_world[node], &rn["world"], l);
                max.node = max.node.max(rot.max(tr));
                if rot > tol || tr > tol {
                    failures.push(Failure(format!("{file} t={token}: node {node} world off by rotation {rot:.2e}, translation {tr:.2e}·L")));
                }
            }
        }
        rows.push((model.to_owned(), clip.unwrap_or("(rest)").to_owned(), reference["clip"]["loop"].as_str().unwrap_or("-").to_owned(), samples.len(), max));
    }
    println!("\n{:<22} {:<14} {:<10} {:>3} {:>11} {:>11} {:>11} {:>11}", "asset", "clip", "loop", "n", "rot/scale", "transl/L", "vertex/L", "nodes");
    for (asset, clip, lp, n, m) in &rows {
        println!("{asset:<22} {clip:<14} {lp:<10} {n:>3} {:>11.2e} {:>11.2e} {:>11.2e} {:>11.2e}", m.rotation, m.translation, m.position, m.node);
    }
    println!("{files} reference files checked (tolerance 1e-4, translations and positions relative to L)");
    if !failures.is_empty() {
        for fl in failures.iter().take(30) {
            println!("FAIL {}", fl.0);
        }
        panic!("{} mismatches against the reference", failures.len());
    }
}

/// The same reference through compressed clips, as `tromotion sample
/// --compressed` builds them (default settings: 0.01 cm on virtual points
/// at each joint's farthest skinned vertex, at least 3 cm): joint world positions and skinned vertex positions
/// within 1e-4 × L. Rotation entries are not expected to stay within 1e-4
/// (the bound is on positions); they are reported.
#[test]
fn compressed_clips_match_independent_reference() {
    use tromotion_core::compress::CompressionSettings;
    let Some(shared) = shared_dir() else {
        missing_shared("../shared/reference (set TROMOTION_SHARED to its parent directory)");
        return;
    };
    let index: Value = serde_json::from_str(&std::fs::read_to_string(shared.join("reference/index.json")).unwrap()).unwrap();
    let mut imports: HashMap<String, GltfImport> = HashMap::new();
    let mut failures: Vec<String> = Vec::new();
    let (mut files, mut worst_joint, mut worst_vertex, mut worst_rotation) = (0, 0.0f32, 0.0f32, 0.0f32);
    for entry in index["files"].as_array().unwrap() {
        let file = entry["file"].as_str().unwrap();
        let model = entry["model"].as_str().unwrap();
        let reference: Value = serde_json::from_str(&std::fs::read_to_string(shared.join("reference").join(file)).unwrap()).unwrap();
        let Some(clip) = reference["clip"]["name"].as_str() else { continue };
        let import = imports.entry(model.to_owned()).or_insert_with(|| {
            import_file(shared.join("assets").join(model), &ImportOptions::default()).unwrap_or_else(|e| panic!("{model}: {e}"))
        });
        files += 1;
        let l = length_scale(import);
        let tol = 1e-4f32;
        let compressed: Vec<_> = import
            .clips
            .iter()
            .map(|c| {
                (c.name == clip).then(|| {
                    let settings = CompressionSettings::default();
                    let shells = tromotion_core::gltf::shell_distances(import, c.skeleton, settings.shell_distance_m).unwrap();
                    let (compressed, report) =
                        tromotion_core::compress::compress_clip_with_shells(&c.clip, &import.skeletons[c.skeleton].skeleton, &settings, &shells).unwrap();
                    assert!(report.precision_met, "{file}: {report:?}");
                    compressed
                })
            })
            .collect();
        let mut evaluator = SceneEvaluator::with_compressed(import, &compressed);
        for sample in reference["samples"].as_array().unwrap() {
            let clip_time = sample["clipTime"].as_f64().map_or(0.0, |t| t as f32);
            let token = sample["token"].as_str().unwrap_or("?");
            let eval = evaluator.evaluate(Some(clip), clip_time).unwrap();
            for rs in sample["skins"].as_array().unwrap() {
                let s = rs["index"].as_u64().unwrap() as usize;
                let skin = import.skeletons.iter().position(|k| k.skin_index == s).unwrap();
                for (j, m) in rs["jointWorld"].as_array().unwrap().iter().enumerate() {
                    let (rot, tr) = mat_err(&eval.skins[skin].joint_world[j], m, l);
                    worst_joint = worst_joint.max(tr);
                    worst_rotation = worst_rotation.max(rot);
                    if tr > tol {
                        failures.push(format!("{file} t={token}: skin {s} joint {j} position off by {tr:.2e}·L"));
                    }
                }
            }
            for rm in sample["skinnedMeshes"].as_array().unwrap() {
                let node = rm["node"].as_u64().unwrap() as usize;
                let prim = rm["primitive"].as_u64().unwrap() as usize;
                let m = import.meshes.iter().position(|m| m.node == node && m.primitive_index == prim).unwrap();
                for (v, p) in rm["positions"].as_array().unwrap().iter().enumerate() {
                    let p: Vec<f32> = p.as_array().unwrap().iter().map(f).collect();
                    let ours = eval.positions[m][v].to_array();
                    let e = (0..3).map(|i| (ours[i] - p[i]).abs()).fold(0.0, f32::max) / l;
                    worst_vertex = worst_vertex.max(e);
                    if e > tol {
                        failures.push(format!("{file} t={token}: node {node} prim {prim} vertex {v} off by {e:.2e}·L"));
                    }
                }
            }
        }
    }
    println!(
        "{files} reference files through compressed clips: worst joint position {worst_joint:.2e}·L, vertex {worst_vertex:.2e}·L (tolerance 1e-4); worst rotation entry {worst_rotation:.2e} (not bounded)"
    );
    assert!(files > 0);
    if !failures.is_empty() {
        for fl in failures.iter().take(30) {
            println!("FAIL {fl}");
        }
        panic!("{} mismatches against the reference through compressed clips", failures.len());
    }
}
