//! `tromotion sample`: JSON in the schema of the independent reference files
//! (`skel-anim-oracle/1`), so TroMotion can be diffed against another
//! implementation.

use tromotion_core::gltf::SceneEvaluator;
use crate::times::{SampleLoop, TimeToken};
use serde_json::{json, Value};
use sha2::{Digest, Sha256};
use tromotion_core::glam::{Mat4, Vec3};
use tromotion_core::gltf::GltfImport;

/// What to sample.
#[derive(Clone, Debug)]
pub struct SampleRequest {
    /// Clip name (`None`: rest pose, one sample).
    pub clip: Option<String>,
    /// Times to sample.
    pub times: Vec<TimeToken>,
    /// Loop handling.
    pub loop_mode: SampleLoop,
    /// Vertices written per skinned primitive.
    pub vertices: usize,
    /// Sample through compressed clips built with these settings.
    pub compressed: Option<tromotion_core::compress::CompressionSettings>,
}

fn round7(x: f64) -> Value {
    if x == 0.0 || !x.is_finite() {
        return json!(0.0);
    }
    let digits = 7 - (x.abs().log10().floor() as i32 + 1);
    let f = 10f64.powi(digits);
    json!((x * f).round() / f)
}
fn mat(m: &Mat4) -> Value {
    Value::Array(m.to_cols_array().iter().map(|&x| round7(x as f64)).collect())
}
fn vec3(v: &Vec3) -> Value {
    Value::Array(v.to_array().iter().map(|&x| round7(x as f64)).collect())
}

/// Builds the report. `model_file` and `model_bytes` describe the sampled file.
pub fn sample_report(model_file: &str, model_bytes: &[u8], import: &GltfImport, request: &SampleRequest) -> Result<Value, String> {
    let clip = match &request.clip {
        Some(name) => {
            let found = import.clips.iter().find(|c| &c.name == name).ok_or_else(|| {
                let mut names: Vec<&str> = import.clips.iter().map(|c| c.name.as_str()).collect();
                names.dedup();
                format!("no clip named '{name}'; valid clips: {}", if names.is_empty() { "(none)".to_owned() } else { names.join(", ") })
            })?;
            Some(found)
        }
        None => None,
    };
    // With --compressed: the sampled clip (on every skeleton) compressed first.
    let compressed: Vec<Option<tromotion_core::CompressedClip>> = match (&request.compressed, clip) {
        (Some(settings), Some(c)) => import
            .clips
            .iter()
            .map(|other| {
                (other.name == c.name)
                    .then(|| {
                        let shells = tromotion_core::gltf::shell_distances(import, other.skeleton, settings.shell_distance_m).map_err(|e| e.to_string())?;
                        tromotion_core::compress::compress_clip_with_shells(&other.clip, &import.skeletons[other.skeleton].skeleton, settings, &shells)
                            .map(|(clip, _)| clip)
                            .map_err(|e| e.to_string())
                    })
                    .transpose()
            })
            .collect::<Result<_, String>>()?,
        _ => Vec::new(),
    };
    let mut evaluator = SceneEvaluator::with_compressed(import, &compressed);
    let skins: Vec<Value> = import
        .skeletons
        .iter()
        .map(|s| {
            let ibm = s.skeleton.inverse_bind_matrices();
            json!({
                "index": s.skin_index,
                "name": s.name,
                "joints": s.skin_joints.iter().map(|&j| s.joint_nodes[j as usize]).collect::<Vec<_>>(),
                "jointNames": s.skin_joints.iter().map(|&j| import.nodes[s.joint_nodes[j as usize]].name.clone()).collect::<Vec<_>>(),
                "inverseBindMatrices": s.skin_joints.iter().map(|&j| mat(&ibm[j as usize])).collect::<Vec<_>>(),
            })
        })
        .collect();
    let meshes: Vec<Value> = import
        .meshes
        .iter()
        .map(|m| {
            let n = m.mesh.vertex_count().min(request.vertices);
            json!({
                "node": m.node, "nodeName": m.node_name, "mesh": m.mesh_index, "primitive": m.primitive_index,
                "skin": import.skeletons[m.skeleton].skin_index, "vertexCount": m.mesh.vertex_count(),
                "bindMode": "attached", "bindMatrix": mat(&Mat4::IDENTITY),
                "restPositions": m.mesh.positions()[..n].iter().map(vec3).collect::<Vec<_>>(),
            })
        })
        .collect();
    let times: Vec<Option<&TimeToken>> = if clip.is_some() { request.times.iter().map(Some).collect() } else { vec![None] };
    let duration = clip.map_or(0.0, |c| c.clip.duration_seconds() as f64);
    let mut samples = Vec::new();
    for token in times {
        let (time, clip_time) = match token {
            Some(t) => {
                let time = t.seconds(duration);
                (Some(time), Some(request.loop_mode.clip_time(time, duration)))
            }
            None => (None, None),
        };
        let eval = evaluator.evaluate(clip.map(|c| c.name.as_str()), clip_time.unwrap_or(0.0) as f32).map_err(|e| e.to_string())?;
        let skins: Vec<Value> = import
            .skeletons
            .iter()
            .zip(&eval.skins)
            .map(|(s, e)| json!({ "index": s.skin_index, "jointWorld": e.joint_world.iter().map(mat).collect::<Vec<_>>(), "skinning": e.skinning.iter().map(mat).collect::<Vec<_>>() }))
            .collect();
        let meshes: Vec<Value> = import
            .meshes
            .iter()
            .zip(&eval.positions)
            .map(|(m, p)| {
                let world = eval.node_world[m.node];
                let n = p.len().min(request.vertices);
                json!({ "node": m.node, "primitive": m.primitive_index, "meshWorld": mat(&world), "bindMatrixInverse": mat(&world.inverse()),
                        "positions": p[..n].iter().map(vec3).collect::<Vec<_>>() })
            })
            .collect();
        let nodes: Vec<Value> = import.nodes.iter().enumerate().map(|(i, n)| json!({ "node": i, "name": n.name, "world": mat(&eval.node_world[i]) })).collect();
        samples.push(json!({
            "token": token.map(|t| t.token.clone()), "time": time, "clipTime": clip_time,
            "skins": skins, "skinnedMeshes": meshes, "nodes": nodes,
        }));
    }
    let sha: String = Sha256::digest(model_bytes).iter().map(|b| format!("{b:02x}")).collect();
    Ok(json!({
        "format": "skel-anim-oracle/1",
        "generator": { "tool": "tromotion", "version": env!("CARGO_PKG_VERSION") },
        "model": { "file": model_file, "bytes": model_bytes.len(), "sha256": sha },
        "clip": clip.map(|c| json!({ "name": c.name, "index": c.animation_index, "duration": duration, "loop": request.loop_mode.name(),
                                     "compressed": request.compressed.map(|s| json!({ "precision_m": s.precision_m, "shell_distance_m": s.shell_distance_m })) })),
        "conventions": {
            "matrices": "column-major, M * v",
            "world": "scene-root space",
            "skinning": "jointWorld * inverseBindMatrix",
        },
        "skins": skins,
        "skinnedMeshes": meshes,
        "samples": samples,
    }))
}
