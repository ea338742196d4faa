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

/// Without `../shared`: a printed notice, or under `CI=true` (CI always has
/// `../shared` beside the checkout) a failure, so a broken reference check
/// cannot pass silently.
fn missing_shared(what: &str) {
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("CI=true but {what} is missing: CI must run with ../shared beside the checkout");
    }
    println!("SKIPPED: {what} not found (../shared is optional outside CI)");
}

/// Diffing TroMotion against the independent reference with the tool itself.
#[test]
fn sample_output_diffs_clean_against_the_reference() {
    let shared = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared");
    let reference_path = shared.join("reference/RiggedFigure__animation_0__repeat.json");
    if !reference_path.exists() {
        missing_shared(&reference_path.display().to_string());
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

fn asset(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/demo").join(name).to_string_lossy().into_owned()
}

#[test]
fn validate_reports_errors_with_exit_code_and_accepts_the_demo_machine() {
    let (ok, out, err) = tromotion(&["validate", &asset("character.sm.ron"), "--model", &demo()]);
    assert!(ok, "{err}");
    assert!(out.contains("valid (2 layers"), "{out}");
    let dir = std::env::temp_dir();
    let text = std::fs::read_to_string(asset("character.sm.ron")).unwrap();
    for (name, edit, needles) in [
        ("unknown-clip.ron", text.replace("\"Walk\"", "\"Wlak\""), vec!["unknown clip 'Wlak'", "valid clips: Idle, Walk"]),
        ("syntax.ron", text.replacen("(name: \"speed\", value: Float(0.0)),", "(name: \"speed\", value: Float(0.0))", 1), vec![":7:", "Expected comma"]),
        ("type.ron", text.replace("Trigger(\"jump\")", "Trigger(\"waving\")"), vec!["'waving' is Bool but is used as Trigger"]),
        ("state.ron", text.replace("to: \"Jump\"", "to: \"Jmup\""), vec!["unknown state 'Jmup'", "Locomotion, Jump"]),
    ] {
        let path = dir.join(format!("tromotion-cli-{name}"));
        std::fs::write(&path, edit).unwrap();
        let (ok, _, err) = tromotion(&["validate", path.to_str().unwrap(), "--model", &demo()]);
        assert!(!ok, "{name} should fail");
        for n in needles {
            assert!(err.contains(n), "{name}: '{n}' not in {err}");
        }
    }
    // Every error of a file in one run, then its warnings.
    let many = text.replace("(\"Walk\", 1.4)", "(\"Wlak\", 1.4)").replace("to: \"Jump\"", "to: \"Jmup\"").replace("Trigger(\"jump\")", "Trigger(\"waving\")").replace("(clip: \"Jump\", loop_mode: Once)", "(clip: \"Jump\")");
    let path = dir.join("tromotion-cli-many.ron");
    std::fs::write(&path, many).unwrap();
    let (ok, _, err) = tromotion(&["validate", path.to_str().unwrap(), "--model", &demo()]);
    assert!(!ok);
    for n in ["unknown clip 'Wlak'", "unknown state 'Jmup'", "'waving' is Bool but is used as Trigger", "warning:", "plays once", "invalid (3 errors"] {
        assert!(err.contains(n), "'{n}' not in {err}");
    }
    // Warnings do not fail validation.
    let unreachable = text.replace("(from: \"Locomotion\", to: \"Jump\"", "(from: \"Jump\", to: \"Jump\"");
    let path = dir.join("tromotion-cli-unreachable.ron");
    std::fs::write(&path, unreachable).unwrap();
    let (ok, out, err) = tromotion(&["validate", path.to_str().unwrap(), "--model", &demo()]);
    assert!(ok, "{err}");
    assert!(out.contains("warning:") && out.contains("'Jump' is unreachable"), "{out}");
    let (ok, _, err) = tromotion(&["validate", &asset("character.sm.ron")]);
    assert!(!ok && err.contains("--model"), "{err}");
}

#[test]
fn simulate_prints_a_json_trace_per_frame() {
    let (ok, out, err) = tromotion(&[
        "simulate", &asset("character.sm.ron"), "--model", &demo(), "--script", &asset("walk_jump_wave.script.ron"), "--fps", "30", "--seconds", "6",
    ]);
    assert!(ok, "{err}");
    let frames: Vec<Value> = out.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(frames.len(), 180);
    let state = |f: &Value, layer: usize| f["layers"][layer]["state"].as_str().unwrap().to_owned();
    // The trigger at 1.5 s starts Locomotion->Jump on the frame after it.
    let jump = frames.iter().position(|f| f["events"].as_array().unwrap().iter().any(|e| e["name"] == "Locomotion->Jump" && e["kind"] == "transition_started")).unwrap();
    assert_eq!(jump, 45, "frame index of the jump");
    let started = frames[jump]["events"].as_array().unwrap().iter().find(|e| e["kind"] == "transition_started").unwrap().clone();
    assert_eq!((started["layer"].as_str(), started["from"].as_str(), started["state"].as_str()), (Some("base"), Some("Locomotion"), Some("Jump")), "{started}");
    assert_eq!(state(&frames[jump], 0), "Jump");
    assert!(frames[jump]["layers"][0]["transition"]["progress"].as_f64().unwrap() > 0.0);
    // Waving from 3.0 s to 5.0 s on the upper layer.
    assert_eq!(state(&frames[100], 1), "Wave");
    assert_eq!(state(&frames[170], 1), "Rest");
    // Root motion while running (3.5 m/s at 30 fps) and none when stopped.
    let z = frames[120]["root_motion"]["translation"][2].as_f64().unwrap();
    assert!((z - 3.5 / 30.0).abs() < 1e-3, "{z}");
    // A bad script is an error with its location.
    let bad = std::env::temp_dir().join("tromotion-cli-bad.script.ron");
    std::fs::write(&bad, "[(time: 1.0, set: \"sped\", to: 2.0)]").unwrap();
    let (ok, _, err) = tromotion(&["simulate", &asset("character.sm.ron"), "--model", &demo(), "--script", bad.to_str().unwrap()]);
    assert!(!ok && err.contains("unknown variable 'sped'") && err.contains("speed"), "{err}");
    std::fs::write(&bad, "[(time: 1.0, set: \"speed\" to: 2.0)]").unwrap();
    let (ok, _, err) = tromotion(&["simulate", &asset("character.sm.ron"), "--model", &demo(), "--script", bad.to_str().unwrap()]);
    assert!(!ok && err.contains(":1:"), "{err}");
    let (ok, _, err) = tromotion(&["simulate", &asset("character.sm.ron"), "--model", &demo(), "--fps", "-3"]);
    assert!(!ok && err.contains("--fps"), "{err}");
}

#[test]
fn simulate_compressed_keeps_states_events_and_root_motion() {
    // The machine on compressed clips (the Bevy plugin's default) makes the
    // same decisions as on exact ones: states, transitions, events and root
    // motion come from the clips' timing and root tracks, which stay exact.
    let run = |extra: &[&str]| {
        let mut args = vec!["simulate", "ASSET", "--model", "MODEL", "--script", "SCRIPT", "--fps", "30", "--seconds", "6"];
        args.extend_from_slice(extra);
        let (machine, model, script) = (asset("character.sm.ron"), demo(), asset("walk_jump_wave.script.ron"));
        let args: Vec<&str> = args.iter().map(|a| match *a {
            "ASSET" => machine.as_str(),
            "MODEL" => model.as_str(),
            "SCRIPT" => script.as_str(),
            a => a,
        }).collect();
        let (ok, out, err) = tromotion(&args);
        assert!(ok, "{err}");
        (out, err)
    };
    let ((exact, quiet), (compressed, note)) = (run(&[]), run(&["--compressed"]));
    assert!(quiet.is_empty(), "{quiet}");
    assert!(note.contains("5 of 5 clips compressed") && !note.contains("kept exact"), "{note}");
    assert_eq!(exact.lines().count(), 180);
    assert_eq!(exact, compressed, "the compressed machine's trace differs from the exact one's");
    let (ok, _, err) = tromotion(&["simulate", &asset("character.sm.ron"), "--model", &demo(), "--compressed", "--seconds", "0.1", "--fps", "bad"]);
    assert!(!ok && err.contains("--fps"), "{err}");
}

/// Runs `tromotion` with `args`, writing a script file first; returns (ok, stdout, stderr).
fn simulate_with_script(script: &str, name: &str) -> (bool, String, String) {
    let path = std::env::temp_dir().join(format!("tromotion-cli-{name}.script.ron"));
    std::fs::write(&path, script).unwrap();
    tromotion(&["simulate", &asset("character.sm.ron"), "--model", &demo(), "--script", path.to_str().unwrap(), "--seconds", "1"])
}

#[test]
fn script_errors_name_file_line_and_column_in_plain_words() {
    // An unknown field (`value:` for `to:`) is an error, not silently nothing.
    let (ok, _, err) = simulate_with_script("[\n  (time: 1.0, set: \"speed\", value: 2.0),\n]", "unknown-field");
    assert!(!ok && err.contains(":2:") && err.contains("value"), "{err}");
    // A type error says the variable's type and an example, at the entry's position.
    let (ok, _, err) = simulate_with_script("[\n  (time: 0.0, set: \"speed\", to: 1.0),\n  (time: 0.5, set: \"speed\", to: true),\n]", "type");
    assert!(!ok, "{err}");
    assert!(err.contains("type.script.ron:3:3") && err.contains("'speed' is a float variable") && err.contains("got true"), "{err}");
    assert!(!err.contains("Some(") && !err.contains("Bool(") && !err.contains("trigger"), "{err}");
    // A value given to a trigger is explained as such.
    let (ok, _, err) = simulate_with_script("[(time: 0.0, set: \"jump\", to: true)]", "trigger");
    assert!(!ok && err.contains(":1:2") && err.contains("'jump' is a trigger"), "{err}");
    // Unknown variables list the valid ones, with the position.
    let (ok, _, err) = simulate_with_script("// comment (with a paren\n[(time: 0.0, set: \"sped\", to: 1.0)]", "unknown-var");
    assert!(!ok && err.contains("unknown-var.script.ron:2:2") && err.contains("speed"), "{err}");
}

#[test]
fn simulate_streams_and_exits_quietly_on_a_closed_pipe() {
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};
    // An hour at 60 fps: the first line arrives long before the run could
    // end, and closing the pipe ends the process without a panic.
    let mut child = Command::new(env!("CARGO_BIN_EXE_tromotion"))
        .args(["simulate", &asset("character.sm.ron"), "--model", &demo(), "--seconds", "3600"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut first).unwrap();
    assert!(first.starts_with("{\"frame\":1") || first.contains("\"frame\":1"), "{first}");
    // (the reader is dropped here: the pipe is closed)
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "status {:?}, stderr: {stderr}", output.status);
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn machine_files_are_checked_before_reading_and_report_encoding_problems() {
    let dir = std::env::temp_dir();
    // Over the 1 MiB limit: refused from its size (a sparse file: nothing is read).
    let big = dir.join("tromotion-cli-big.sm.ron");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(64 << 20).unwrap();
    let (ok, _, err) = tromotion(&["validate", big.to_str().unwrap(), "--model", &demo()]);
    assert!(!ok && err.contains("larger than the 1048576-byte limit"), "{err}");
    // A UTF-8 byte-order mark is accepted.
    let text = std::fs::read_to_string(asset("character.sm.ron")).unwrap();
    let bom = dir.join("tromotion-cli-bom.sm.ron");
    std::fs::write(&bom, format!("\u{feff}{text}")).unwrap();
    let (ok, out, err) = tromotion(&["validate", bom.to_str().unwrap(), "--model", &demo()]);
    assert!(ok && out.contains("valid"), "{out}{err}");
    // Latin-1 bytes: the position of the first one.
    let latin = dir.join("tromotion-cli-latin1.sm.ron");
    let mut bytes = b"// caf".to_vec();
    bytes.push(0xe9);
    bytes.extend_from_slice(b"\n(variables: [])");
    std::fs::write(&latin, bytes).unwrap();
    let (ok, _, err) = tromotion(&["validate", latin.to_str().unwrap(), "--model", &demo()]);
    assert!(!ok && err.contains("latin1.sm.ron:1:7") && err.contains("not UTF-8"), "{err}");
}

#[test]
fn memory_prints_a_table_row_per_clip_and_per_instance_parts() {
    let (ok, out, err) = tromotion(&["memory", &demo(), "--machine", &asset("character.sm.ron")]);
    assert!(ok, "{err}");
    // Every number cell of a table row, by the row's first cell.
    let rows: Vec<Vec<String>> = out.lines().filter(|l| l.starts_with("| ") && !l.starts_with("| Clip") && !l.starts_with("| Part")).map(|l| l.trim_matches('|').split(" | ").map(|c| c.trim().to_owned()).collect()).collect();
    let row = |name: &str| rows.iter().find(|r| r[0] == name || r[0].starts_with(name)).unwrap_or_else(|| panic!("no row '{name}' in:\n{out}"));
    let positive = |cell: &str| cell.parse::<f64>().is_ok_and(|x| x > 0.0);
    for clip in ["Idle", "Walk", "Run", "Jump", "Wave", "**Total**"] {
        let r = row(clip);
        assert_eq!(r.len(), 5, "{r:?}");
        assert!(r[1..].iter().all(|c| positive(c)), "clip {clip}: {r:?}");
    }
    // With a machine: what a `CharacterRuntime` owns (the sampling contexts
    // are inside the machine's context), summing to each table's total, in
    // two tables: with skinning matrices, then as the Bevy plugin keeps it
    // (no skinning-matrix buffer), whose total is "Total per instance".
    let with_at = out.find("With skinning matrices (`SkinningOutput::ModelSpace`").unwrap_or_else(|| panic!("no table with skinning matrices in:\n{out}"));
    let plugin_at = out.find("As the Bevy plugin keeps it (`SkinningOutput::None`").unwrap_or_else(|| panic!("no plugin table in:\n{out}"));
    assert!(with_at < plugin_at);
    let table_rows = |text: &str| -> Vec<Vec<String>> { text.lines().filter(|l| l.starts_with("| ") && !l.starts_with("| Part")).map(|l| l.trim_matches('|').split(" | ").map(|c| c.trim().to_owned()).collect()).collect() };
    let (with, plugin) = (table_rows(&out[with_at..plugin_at]), table_rows(&out[plugin_at..]));
    let cell = |rows: &[Vec<String>], name: &str| -> f64 {
        let r = rows.iter().find(|r| r[0].starts_with(name)).unwrap_or_else(|| panic!("no row '{name}' in:\n{out}"));
        assert_eq!(r.len(), 2, "{r:?}");
        r[1].parse::<f64>().unwrap()
    };
    let parts = ["Pose buffer", "Model-space", "Skinning", "Event buffer", "`StateMachineInstance`", "`StateMachineContext`", "`CharacterRuntime` itself"];
    for part in parts {
        assert!(cell(&with, part) > 0.0, "{part} (with skinning matrices)");
        assert!(part == "Skinning" || cell(&plugin, part) > 0.0, "{part} (plugin)");
    }
    let sum = |rows: &[Vec<String>]| parts.iter().map(|p| cell(rows, p)).sum::<f64>();
    assert_eq!(sum(&with), cell(&with, "**Total with skinning matrices**"));
    assert_eq!(sum(&plugin), cell(&plugin, "**Total per instance**"));
    // The plugin keeps no skinning matrices: exactly 23 joints × 64 B less.
    assert_eq!(cell(&plugin, "Skinning"), 0.0);
    assert_eq!(cell(&with, "Skinning"), 23.0 * 64.0);
    assert_eq!(cell(&with, "**Total with skinning matrices**") - cell(&plugin, "**Total per instance**"), 23.0 * 64.0);
    // Issue 11's floor: the demo machine's character within 6 KB as the plugin keeps it.
    assert!(cell(&plugin, "**Total per instance**") <= 6144.0, "{out}");
    assert!(out.contains("**Total per instance** is this configuration") && out.contains("`TroMotionSkin`"), "{out}");
    // Jobs only (no machine): two sampling contexts and the buffers.
    let (ok, out, err) = tromotion(&["memory", &demo()]);
    assert!(ok, "{err}");
    for part in ["| 2 × `SamplingContext`", "| Pose buffer", "| Model-space", "| Skinning", "| **Total per instance**"] {
        assert!(out.lines().any(|l| l.starts_with(part)), "no row '{part}' in:\n{out}");
    }
    // The skeleton line: "Skeleton 0 of 1 ('CharacterSkin'): 23 joints, N bytes".
    let skeleton = out.lines().find(|l| l.starts_with("Skeleton 0 of 1")).unwrap_or_else(|| panic!("{out}"));
    let bytes = skeleton.split("joints, ").nth(1).and_then(|r| r.split(' ').next()).unwrap();
    assert!(skeleton.contains("23 joints") && positive(bytes), "{skeleton}");
    // On compressed clips: the clip table, and a smaller context (no key cursors).
    let (ok, packed, err) = tromotion(&["memory", &demo(), "--machine", &asset("character.sm.ron"), "--compressed"]);
    assert!(ok, "{err}");
    let context = |text: &str| -> f64 {
        let l = text.lines().find(|l| l.starts_with("| `StateMachineContext`")).unwrap_or_else(|| panic!("{text}"));
        l.trim_matches('|').split(" | ").nth(1).unwrap().trim().parse().unwrap()
    };
    let (_, exact, _) = tromotion(&["memory", &demo(), "--machine", &asset("character.sm.ron")]);
    assert!(context(&packed) < context(&exact), "context on compressed clips {} vs exact {}", context(&packed), context(&exact));
    for (clip, from) in [("Walk", "compressed"), ("Jump", "compressed")] {
        let l = packed.lines().find(|l| l.starts_with(&format!("| {clip} |")) && l.ends_with(&format!("| {from} |"))).unwrap_or_else(|| panic!("no '{clip}' row sampled from {from} in:\n{packed}"));
        assert!(l.contains(" | "), "{l}");
    }
    let (ok, _, err) = tromotion(&["memory", &demo(), "--compressed"]);
    assert!(!ok && err.contains("--compressed needs --machine"), "{err}");
    // Without a machine there are no state machine rows; unknown flags fail.
    let (ok, out, _) = tromotion(&["memory", &demo()]);
    assert!(ok && !out.contains("StateMachine") && out.contains("**Total per instance**"), "{out}");
    let (ok, _, err) = tromotion(&["memory", &demo(), "--machnie", "x"]);
    assert!(!ok && err.contains("--machine"), "{err}");
}

#[test]
fn compress_prints_the_schema_and_writes_files_that_read_back() {
    let dir = std::env::temp_dir().join(format!("tromotion-cli-compress-{}", std::process::id()));
    let (ok, out, err) = tromotion(&["compress", &demo(), "--json", "--out", dir.to_str().unwrap()]);
    assert!(ok, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let clips = v["clips"].as_array().unwrap();
    assert!(!clips.is_empty());
    for c in clips.iter().chain([&v["total"]]) {
        for key in ["gltf_bytes", "runtime_bytes", "compressed_bytes", "max_error_m", "max_error_ratio"] {
            assert!(c[key].is_number(), "{key} missing in {c}");
        }
    }
    for c in clips {
        // Every demo clip meets the bound, the cubic Jump too (its splines
        // keep their Hermite keys), and is smaller than the runtime clip.
        assert!(c["precision_met"].as_bool().unwrap(), "{c}");
        assert!(c["max_error_m"].as_f64().unwrap() <= 1e-4 + 1e-9, "{c}");
        assert!(c["compressed_bytes"].as_u64().unwrap() < c["runtime_bytes"].as_u64().unwrap(), "{c}");
        let file = dir.join(format!("{}.troclip", c["name"].as_str().unwrap()));
        let clip = tromotion_core::CompressedClip::read_file(&file).unwrap();
        assert_eq!(clip.name(), c["name"].as_str().unwrap());
    }
    std::fs::remove_dir_all(&dir).unwrap();
    // The Markdown table and the typed refusals.
    let (ok, out, _) = tromotion(&["compress", &demo(), "--precision-cm", "0.1"]);
    assert!(ok && out.contains("| **Total**") && !out.contains("precision not met"), "{out}");
    // A bound below what f32 frames hold through the hierarchy is reported
    // as missed, honestly.
    let (ok, out, _) = tromotion(&["compress", &demo(), "--precision-cm", "0.0000001"]);
    assert!(ok && out.lines().any(|l| l.starts_with("| Walk") && l.ends_with("precision not met")), "{out}");
    let (ok, _, err) = tromotion(&["compress", &demo(), "--precision-cm", "-1"]);
    assert!(!ok && err.contains("positive number"), "{err}");
    let (ok, _, err) = tromotion(&["sample", &demo(), "--precision-cm", "0.1"]);
    assert!(!ok && err.contains("need --compressed"), "{err}");
}

#[test]
fn sample_compressed_stays_within_the_bound_of_the_exact_sample() {
    let (ok, exact, err) = tromotion(&["sample", &demo(), "--clip", "Walk", "--times", "0,0.3,mid,end"]);
    assert!(ok, "{err}");
    let (ok, packed, err) = tromotion(&["sample", &demo(), "--clip", "Walk", "--times", "0,0.3,mid,end", "--compressed"]);
    assert!(ok, "{err}");
    let (a, b): (Value, Value) = (serde_json::from_str(&exact).unwrap(), serde_json::from_str(&packed).unwrap());
    assert!(b["clip"]["compressed"]["precision_m"].is_number());
    let mut worst = 0.0f64;
    for (sa, sb) in a["samples"].as_array().unwrap().iter().zip(b["samples"].as_array().unwrap()) {
        for (ka, kb) in sa["skins"].as_array().unwrap().iter().zip(sb["skins"].as_array().unwrap()) {
            for (ma, mb) in ka["jointWorld"].as_array().unwrap().iter().zip(kb["jointWorld"].as_array().unwrap()) {
                for i in 12..15 {
                    worst = worst.max((ma[i].as_f64().unwrap() - mb[i].as_f64().unwrap()).abs());
                }
            }
        }
    }
    assert!(worst > 0.0 && worst <= 1e-4, "joint positions differ by {worst} m");
}

#[test]
fn graph_draws_the_demo_machine_and_refuses_bad_input() {
    let machine = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/demo/character.sm.ron");
    let (ok, svg, err) = tromotion(&["graph", machine]);
    assert!(ok, "{err}");
    assert!(svg.starts_with("<svg") && svg.contains("Locomotion") && svg.contains("jump! · 0.2 s inertial"), "{svg}");
    let (ok, dot, _) = tromotion(&["graph", machine, "--format", "dot"]);
    assert!(ok && dot.starts_with("digraph") && dot.contains("\"0:Locomotion\" -> \"0:Jump\""), "{dot}");
    // The committed pictures are what the command draws now.
    let committed = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/images/demo-machine.svg")).unwrap();
    assert_eq!(committed, svg, "regenerate docs/images/demo-machine.svg (tools/pictures.sh)");
    let (ok, _, err) = tromotion(&["graph", machine, "--format", "png"]);
    assert!(!ok && err.contains("valid: dot, svg"), "{err}");
    let dir = std::env::temp_dir().join("tromotion-cli-graph.ron");
    std::fs::write(&dir, "(layers: [(name: \"a\", initial: \"x\", states: [(name: \"x\", motion: Empty)], transitions: [(from: \"x\", to: \"x\", durration: 1.0)])])").unwrap();
    let (ok, _, err) = tromotion(&["graph", dir.to_str().unwrap()]);
    assert!(!ok && err.contains("tromotion-cli-graph.ron:1:") && err.contains("durration"), "{err}");
}

#[test]
fn simulate_plots_a_run_as_png() {
    let machine = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/demo/character.sm.ron");
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/demo/walk_jump_wave.script.ron");
    let out = std::env::temp_dir().join("tromotion-cli-plot.png");
    let _ = std::fs::remove_file(&out);
    let (ok, stdout, err) = tromotion(&["simulate", machine, "--model", &demo(), "--script", script, "--seconds", "8", "--plot", out.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(stdout.starts_with("wrote ") && stdout.contains("480 frames"), "the trace is replaced by a summary: {stdout}");
    let png = std::fs::read(&out).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let width = u32::from_be_bytes(png[16..20].try_into().unwrap());
    let height = u32::from_be_bytes(png[20..24].try_into().unwrap());
    assert_eq!(width, 1200);
    // Two layers, one with a blend space: taller than two bands and charts.
    assert!(height > 400 && height < 1000, "{height}");
    let (ok, _, err) = tromotion(&["simulate", machine, "--model", &demo(), "--plot", "x.svg"]);
    assert!(!ok && err.contains("ending in .png"), "{err}");
    let (ok, _, err) = tromotion(&["simulate", machine, "--model", &demo(), "--seconds", "86400", "--plot", "x.png"]);
    assert!(!ok && err.contains("at most 200000 frames"), "{err}");
}

#[test]
fn info_and_sample_read_bvh_motion_capture() {
    let dir = std::env::temp_dir();
    let path = dir.join("tromotion-cli-walk.bvh");
    let text = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT LeftUpLeg\n {\n  OFFSET 1 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -4 0\n  }\n }\n}\nMOTION\nFrames: 3\nFrame Time: 0.5\n0 10 0 0 0 0 0 0 0\n2 10 0 0 0 0 90 0 0\n4 10 0 0 0 0 0 0 0\n";
    std::fs::write(&path, text).unwrap();
    let file = path.to_str().unwrap();
    let (ok, out, err) = tromotion(&["info", file]);
    assert!(ok, "{err}");
    for needle in ["BVH, 3 joints, 9 channels, 3 frames", "LeftUpLeg", "LeftUpLeg_end", "Zrotation Xrotation Yrotation", "'tromotion-cli-walk': 1.0000 s"] {
        assert!(out.contains(needle), "missing {needle} in:\n{out}");
    }
    let (ok, out, err) = tromotion(&["sample", file, "--times", "0,mid,end"]);
    assert!(ok, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!((v["format"].as_str(), v["kind"].as_str()), (Some("tromotion-mocap-sample/1"), Some("BVH")));
    assert_eq!(v["joints"][2]["parent"], 1);
    // At mid (0.5 s) the root is at x = 2 and the leg turned 90° about Z:
    // its end site sits at (2 + 1 + 4, 10, 0).
    let end_site = &v["samples"][1]["world_matrices"][2];
    let xyz: Vec<f64> = (12..15).map(|i| end_site[i].as_f64().unwrap()).collect();
    assert!((xyz[0] - 7.0).abs() < 1e-5 && (xyz[1] - 10.0).abs() < 1e-5 && xyz[2].abs() < 1e-5, "{xyz:?}");
    assert_eq!(v["samples"][2]["time"], 1.0);
    // Errors name the file, line and column; glTF-only options are refused.
    let (ok, _, err) = tromotion(&["sample", file, "--clip", "Walk"]);
    assert!(!ok && err.contains("--clip applies to glTF and FBX files"), "{err}");
    let bad = dir.join("tromotion-cli-bad.bvh");
    std::fs::write(&bad, text.replace("Frame Time: 0.5", "Frame Time: soon")).unwrap();
    let (ok, _, err) = tromotion(&["info", bad.to_str().unwrap()]);
    assert!(!ok && err.contains("tromotion-cli-bad.bvh:18:13: expected frame time, found 'soon'"), "{err}");
}

#[test]
fn info_and_sample_read_fbx_animation() {
    let fbx = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/assets/mocap/pab_walk.fbx");
    if !fbx.exists() {
        return missing_shared(&fbx.display().to_string());
    }
    let file = fbx.to_str().unwrap();
    let (ok, out, err) = tromotion(&["info", file]);
    assert!(ok, "{err}");
    for needle in ["FBX, 68 joints, 1 clips sampled at 30.00 Hz", "Hips", "LeftUpLeg", "'walk': 1.3333 s"] {
        assert!(out.contains(needle), "missing {needle} in:\n{out}");
    }
    let (ok, out, err) = tromotion(&["sample", file, "--clip", "walk", "--times", "0,end"]);
    assert!(ok, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["kind"], "FBX");
    // The hips about a metre up (metres, Y up), moving forward over the walk.
    let hips = v["joints"].as_array().unwrap().iter().position(|j| j["name"] == "Hips").unwrap();
    let at = |s: usize, i: usize| v["samples"][s]["world_matrices"][hips][i].as_f64().unwrap();
    assert!((0.8..1.2).contains(&at(0, 13)), "hips height {}", at(0, 13));
    let travel = ((at(1, 12) - at(0, 12)).powi(2) + (at(1, 14) - at(0, 14)).powi(2)).sqrt();
    assert!(travel > 0.5, "hips travel {travel} m over the walk");
    let (ok, _, err) = tromotion(&["sample", file, "--clip", "run"]);
    assert!(!ok && err.contains("no clip named 'run'; valid clips: walk"), "{err}");
}

#[test]
fn mm_build_writes_a_database_that_reads_back() {
    let out = std::env::temp_dir().join("tromotion-cli-demo.mmdb");
    let (ok, text, err) = tromotion(&["mm-build", "--model", &demo(), "Idle", "Walk", "Run", "--loop", "--tag", "locomotion", "--out", out.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(text.contains("27 features per frame") && text.contains("'Walk': 61 frames (0 not searched at the end), tags locomotion"), "{text}");
    let db = tromotion_core::motion_matching::MotionDatabase::from_bytes(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(db.clips().len(), 3);
    assert!(text.contains(&format!("{} frames at 60 Hz", db.frame_count())), "{text}");
    let (ok, text, err) = tromotion(&["mm-build", "--model", &demo(), "Walk", "--loop", "--exclude", "Walk:0.5-1", "--out", out.to_str().unwrap()]);
    assert!(ok && text.contains("31 frames marked unusable"), "{text}{err}");
    assert_eq!(tromotion_core::motion_matching::MotionDatabase::from_bytes(&std::fs::read(&out).unwrap()).unwrap().excluded_frame_count(), 31);
    let (ok, _, err) = tromotion(&["mm-build", "--model", &demo(), "Walk", "--exclude", "Walk:1-0.5", "--out", out.to_str().unwrap()]);
    assert!(!ok && err.contains("write CLIP:FROM-TO"), "{err}");
    let (ok, _, err) = tromotion(&["mm-build", "--model", &demo(), "Moon", "--out", out.to_str().unwrap()]);
    assert!(!ok && err.contains("no clip named 'Moon'") && err.contains("valid clips: Idle, Walk"), "{err}");
    let (ok, _, err) = tromotion(&["mm-build", "--model", &demo()]);
    assert!(!ok && err.contains("mm-build needs --out"), "{err}");
}

#[test]
fn validate_reads_the_motion_databases_next_to_the_machine() {
    let dir = std::env::temp_dir().join(format!("tromotion-cli-mm-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let db = dir.join("locomotion.mmdb");
    let (ok, _, err) = tromotion(&["mm-build", "--model", &demo(), "Idle", "Walk", "Run", "--loop", "--out", db.to_str().unwrap()]);
    assert!(ok, "{err}");
    let machine = |database: &str| {
        format!(
            r#"(variables: [(name: "vx", value: Float(0.0)), (name: "vz", value: Float(0.0))],
               layers: [(name: "base", initial: "Move", states: [
                   (name: "Move", motion: MotionMatching((database: "{database}", velocity_x: "vx", velocity_z: "vz"))),
               ])])"#
        )
    };
    let good = dir.join("mm.sm.ron");
    std::fs::write(&good, machine("locomotion.mmdb")).unwrap();
    let (ok, text, err) = tromotion(&["validate", good.to_str().unwrap(), "--model", &demo()]);
    assert!(ok && text.contains("valid (1 layers, 1 states, 2 variables"), "{text}{err}");
    // A path out of the machine's folder, and a missing file: typed errors naming them.
    std::fs::write(&good, machine("../locomotion.mmdb")).unwrap();
    let (ok, _, err) = tromotion(&["validate", good.to_str().unwrap(), "--model", &demo()]);
    assert!(!ok && err.contains("'../locomotion.mmdb' must be a relative path inside"), "{err}");
    std::fs::write(&good, machine("missing.mmdb")).unwrap();
    let (ok, _, err) = tromotion(&["validate", good.to_str().unwrap(), "--model", &demo()]);
    assert!(!ok && err.contains("missing.mmdb"), "{err}");
    // A corrupted database.
    let mut bytes = std::fs::read(&db).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 0x55;
    std::fs::write(dir.join("broken.mmdb"), &bytes).unwrap();
    std::fs::write(&good, machine("broken.mmdb")).unwrap();
    let (ok, _, err) = tromotion(&["validate", good.to_str().unwrap(), "--model", &demo()]);
    assert!(!ok && err.contains("checksum"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_committed_locomotion_database_is_reproducible_and_its_machine_valid() {
    // The command in assets/demo/locomotion.sm.ron's header rebuilds the committed file byte for byte.
    let out = std::env::temp_dir().join(format!("tromotion-locomotion-{}.mmdb", std::process::id()));
    let (ok, _, err) = tromotion(&["mm-build", "--model", &demo(), "Idle", "Walk", "Run", "--loop", "--tag", "locomotion", "--out", out.to_str().unwrap()]);
    assert!(ok, "{err}");
    let committed = std::fs::read(asset("locomotion.mmdb")).unwrap();
    assert!(std::fs::read(&out).unwrap() == committed, "assets/demo/locomotion.mmdb is stale: rebuild it with the command in locomotion.sm.ron");
    let _ = std::fs::remove_file(&out);
    let (ok, text, err) = tromotion(&["validate", &asset("locomotion.sm.ron"), "--model", &demo()]);
    assert!(ok && text.contains("valid (2 layers, 4 states, 4 variables, 0 warnings)"), "{text}{err}");
}
