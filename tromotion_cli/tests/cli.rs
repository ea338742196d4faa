//! The `tromotion` command-line tool, run as a user would.

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn tromotion(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_tromotion")).args(args).output().unwrap();
    (out.status.success(), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn demo() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/demo/character.glb").to_string_lossy().into_owned()
}

#[test]
fn errors_go_to_stderr_with_a_nonzero_exit_code() {
    let (ok, out, err) = tromotion(&[]);
    assert!(!ok && out.is_empty() && err.contains("usage"));
    let (ok, _, err) = tromotion(&["info", "/nonexistent/model.glb"]);
    assert!(!ok && err.contains("cannot read"), "{err}");
    let (ok, _, err) = tromotion(&["sample", &demo(), "--clip", "Moonwalk"]);
    assert!(!ok && err.contains("no clip named 'Moonwalk'") && err.contains("Walk") && err.contains("Idle"), "{err}");
    let (ok, _, err) = tromotion(&["sample", &demo(), "--clip", "Walk", "--loop", "sideways"]);
    assert!(!ok && err.contains("valid: once, repeat"), "{err}");
    let (ok, _, err) = tromotion(&["sample", &demo(), "--times", "soon"]);
    assert!(!ok && err.contains("bad time 'soon'"), "{err}");
    let (ok, _, err) = tromotion(&["frobnicate"]);
    assert!(!ok && err.contains("unknown command"), "{err}");
    // A file that is not glTF.
    let bogus = std::env::temp_dir().join("tromotion-cli-bogus.glb");
    std::fs::write(&bogus, b"glTF\x02\x00\x00\x00garbage").unwrap();
    let (ok, _, err) = tromotion(&["info", bogus.to_str().unwrap()]);
    assert!(!ok && err.contains("cannot parse the glTF"), "{err}");
}

#[test]
fn info_lists_skins_joints_clips_and_meshes() {
    let (ok, out, _) = tromotion(&["info", &demo()]);
    assert!(ok);
    for needle in ["1 skins", "hips", "hand.R", "'Walk'", "CUBICSPLINE", "STEP", "skinned meshes", "vertices"] {
        assert!(out.contains(needle), "missing {needle} in:\n{out}");
    }
}

#[test]
fn sample_prints_the_reference_schema() {
    let (ok, out, err) = tromotion(&["sample", &demo(), "--clip", "Walk", "--times", "0,mid,end+0.25", "--loop", "repeat", "--vertices", "5"]);
    assert!(ok, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["format"], "skel-anim-oracle/1");
    assert_eq!(v["clip"]["name"], "Walk");
    assert_eq!(v["clip"]["loop"], "repeat");
    assert_eq!(v["model"]["sha256"].as_str().unwrap().len(), 64);
    let samples = v["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 3);
    assert_eq!(samples[2]["token"], "end+0.25");
    assert!((samples[2]["clipTime"].as_f64().unwrap() - 0.25).abs() < 1e-9);
    let skin = &samples[1]["skins"][0];
    assert_eq!(skin["jointWorld"].as_array().unwrap().len(), 22);
    assert_eq!(skin["skinning"][0].as_array().unwrap().len(), 16);
    assert_eq!(samples[0]["skinnedMeshes"][0]["positions"].as_array().unwrap().len(), 5);
    // Walk moves the root forward: world z of joint 0 ("root") at mid is 0.7.
    let z = skin["jointWorld"][0][14].as_f64().unwrap();
    assert!((z - 0.7).abs() < 1e-4, "{z}");
}

/// Diffing TroMotion against the independent reference with the tool itself.
#[test]
fn sample_output_diffs_clean_against_the_reference() {
    let shared = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared");
    let reference_path = shared.join("reference/RiggedFigure__animation_0__repeat.json");
    if !reference_path.exists() {
        println!("SKIPPED: {} not found", reference_path.display());
        return;
    }
    let reference: Value = serde_json::from_str(&std::fs::read_to_string(&reference_path).unwrap()).unwrap();
    let model = shared.join("assets/RiggedFigure.glb");
    let (ok, out, err) = tromotion(&["sample", model.to_str().unwrap(), "--clip", "animation_0", "--times", "0,mid,end,end+0.25,2*end+0.1", "--loop", "repeat"]);
    assert!(ok, "{err}");
    let ours: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(ours["model"]["sha256"], reference["model"]["sha256"]);
    assert_eq!(ours["skins"][0]["joints"], reference["skins"][0]["joints"]);
    let mut worst = 0.0f64;
    fn walk(a: &Value, b: &Value, worst: &mut f64, path: &str) {
        match (a, b) {
            (Value::Array(x), Value::Array(y)) => {
                assert_eq!(x.len(), y.len(), "{path}");
                for (i, (u, v)) in x.iter().zip(y).enumerate() {
                    walk(u, v, worst, &format!("{path}[{i}]"));
                }
            }
            (Value::Number(u), Value::Number(v)) => *worst = worst.max((u.as_f64().unwrap() - v.as_f64().unwrap()).abs()),
            _ => {}
        }
    }
    for (a, b) in ours["samples"].as_array().unwrap().iter().zip(reference["samples"].as_array().unwrap()) {
        assert_eq!(a["clipTime"].as_f64().unwrap(), b["clipTime"].as_f64().unwrap());
        walk(&a["skins"], &b["skins"], &mut worst, "skins");
        walk(&a["skinnedMeshes"][0]["positions"], &b["skinnedMeshes"][0]["positions"], &mut worst, "positions");
    }
    // RiggedFigure's L is ~1.5: 1e-4 * L.
    assert!(worst < 1.5e-4, "worst difference {worst}");
}
