//! `tromotion`: inspect and sample glTF characters with the TroMotion core.
//!
//! ```text
//! tromotion info MODEL
//! tromotion sample MODEL [--clip NAME] [--times 0,0.5,mid,end] [--loop once|repeat] [--vertices N] [--compressed [--precision-cm X] [--shell-cm Y]]
//! tromotion compress MODEL [--precision-cm 0.01] [--shell-cm 3] [--out DIR] [--json]
//! tromotion memory MODEL [--machine MACHINE.sm.ron [--compressed]]
//! tromotion graph MACHINE.sm.ron [--format dot|svg]
//! ```

use std::process::ExitCode;
use tromotion_cli::report::{sample_report, SampleRequest};
use tromotion_cli::times::{SampleLoop, TimeToken};
use tromotion_cli::mocap::MocapFile;
use tromotion_core::bvh::{import_bvh_file, BvhOptions};
use tromotion_core::fbx::{import_fbx_file, FbxImport, FbxOptions};
use tromotion_core::gltf::{import_file, ImportOptions};

const USAGE: &str = "usage:
  tromotion info MODEL.glb|MODEL.gltf|MOCAP.bvh|ANIMATION.fbx
  tromotion sample MODEL|MOCAP.bvh|ANIMATION.fbx [--clip NAME] [--times 0,0.1,mid,end] [--loop once|repeat] [--vertices N]
                   [--compressed [--precision-cm 0.01 | --precision-of-size 1e-5] [--shell-cm 3]]
  tromotion compress MODEL.glb [--precision-cm 0.01 | --precision-of-size 1e-5] [--shell-cm 3] [--out DIR] [--json]
  tromotion validate MACHINE.ron --model MODEL.glb
  tromotion simulate MACHINE.ron --model MODEL.glb [--script SCRIPT.ron] [--fps 60] [--seconds 10] [--plot OUT.png] [--compressed]
  tromotion memory MODEL.glb [--machine MACHINE.sm.ron [--compressed]]
  tromotion graph MACHINE.ron [--format svg|dot]
  tromotion mm-build --model MODEL.glb [CLIP|MOCAP.bvh|ANIMATION.fbx ...] --out DB.mmdb [--settings S.ron] [--loop] [--tag TAG] [--exclude CLIP:FROM-TO]

sample prints JSON in the skel-anim-oracle/1 schema; without --clip it samples the rest pose;
  for a .bvh or .fbx file it prints every joint's world matrix per time (tromotion-mocap-sample/1);
  with --compressed the clip is compressed first and sampled through the compressed path.
compress prints, per clip and in total: glTF accessor bytes, runtime bytes, compressed bytes,
  ratio, the measured object-space error (cm and / model size) and the time taken; --out DIR
  writes one .troclip file per clip; --json prints one JSON object instead;
  --precision-of-size R sets the precision to R x the model's size (largest node translation),
  for models not authored in metres.
validate prints every error and warning (exit code 1 on errors).
simulate prints one JSON object per frame (docs/state-machines.md describes the script);
  with --plot it draws the run instead (states, transition and blend-space weights, events);
  with --compressed the machine samples compressed clips, as the Bevy plugin does by default.
memory prints Markdown tables: glTF key bytes vs runtime clip bytes, and bytes per character instance.
graph prints the machine's layers, states and transitions as an SVG image (default) or Graphviz dot.
mm-build writes a motion-matching database of the model's clips (default: all) and of motion capture
  retargeted onto the model; --settings reads DatabaseSettings in RON (joints, rate, trajectory, weights);
  --exclude CLIP:FROM-TO (seconds, repeatable) marks frames no search may return.";

fn main() -> ExitCode {
    use std::io::Write;
    let args: Vec<String> = std::env::args().skip(1).collect();
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    // `simulate` streams its trace; the other commands return their text.
    let result = match args.first().map(String::as_str) {
        Some("simulate") => simulate(&args[1..], &mut out),
        _ => run(&args).map_err(Failure::Input).and_then(|text| out.write_all(text.as_bytes()).map_err(Failure::Write)),
    };
    match result.and_then(|()| out.flush().map_err(Failure::Write)) {
        Ok(()) => ExitCode::SUCCESS,
        // `tromotion simulate ... | head -1`: the reader has all it wants.
        Err(Failure::Write(e)) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
        Err(Failure::Write(e)) => {
            eprintln!("error: cannot write the output: {e}");
            ExitCode::FAILURE
        }
        Err(Failure::Input(e)) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Why a command failed: its input, or writing its output.
enum Failure {
    Input(String),
    Write(std::io::Error),
}

fn simulate(rest: &[String], out: &mut dyn std::io::Write) -> Result<(), Failure> {
    let (machine, options) = rest.split_first().ok_or_else(|| Failure::Input(format!("simulate needs a MACHINE.ron\n{USAGE}")))?;
    // `--compressed` (no value): the machine on compressed clips.
    let compressed = options.iter().any(|o| o == "--compressed");
    let options: Vec<String> = options.iter().filter(|o| *o != "--compressed").cloned().collect();
    let flags = parse_flags(&options, &["--model", "--script", "--fps", "--seconds", "--plot"]).map_err(Failure::Input)?;
    let model = flags.get("--model").ok_or_else(|| Failure::Input(format!("simulate needs --model MODEL.glb\n{USAGE}")))?;
    let number = |name: &str, default: f32| -> Result<f32, Failure> {
        flags.get(name).map_or(Ok(default), |v| v.parse().map_err(|_| Failure::Input(format!("{name} needs a number, got '{v}'"))))
    };
    let script = match flags.get("--script") {
        Some(path) => tromotion_cli::machine::read_script(path).map_err(Failure::Input)?,
        None => Vec::new(),
    };
    let (fps, seconds) = (number("--fps", 60.0)?, number("--seconds", 10.0)?);
    let failure = |e| match e {
        tromotion_cli::machine::SimulateError::Input(m) => Failure::Input(m),
        tromotion_cli::machine::SimulateError::Write(e) => Failure::Write(e),
    };
    let Some(plot_path) = flags.get("--plot") else {
        return tromotion_cli::machine::simulate(machine, model, &script, fps, seconds, compressed, out).map_err(failure);
    };
    // A picture instead of the trace.
    if !plot_path.ends_with(".png") {
        return Err(Failure::Input(format!("--plot writes a PNG image: give a path ending in .png, got '{plot_path}'")));
    }
    let frames = (seconds * fps).round();
    if frames > tromotion_cli::plot::MAX_PLOT_FRAMES as f32 {
        return Err(Failure::Input(format!("--plot draws at most {} frames; this run has {frames} (lower --seconds or --fps)", tromotion_cli::plot::MAX_PLOT_FRAMES)));
    }
    let mut recorder = tromotion_cli::plot::PlotRecorder::default();
    tromotion_cli::machine::simulate_recording(machine, model, &script, fps, seconds, compressed, &mut std::io::sink(), Some(&mut recorder)).map_err(failure)?;
    let name = |p: &str| std::path::Path::new(p).file_name().map_or(p.to_owned(), |f| f.to_string_lossy().into_owned());
    let title = match flags.get("--script") {
        Some(s) => format!("{} - {}", name(machine), name(s)),
        None => name(machine),
    };
    let png = recorder.png(&title).map_err(Failure::Input)?;
    std::fs::write(plot_path, png).map_err(|e| Failure::Input(format!("cannot write '{plot_path}': {e}")))?;
    writeln!(out, "wrote {plot_path} ({} frames, {seconds} s)", recorder.frames()).map_err(Failure::Write)
}

/// An FBX import as the motion reports see it.
fn fbx_file(fbx: &FbxImport) -> MocapFile<'_> {
    MocapFile { kind: "FBX", skeleton: &fbx.skeleton, clips: &fbx.clips, channels: None, sample_rate_hz: fbx.sample_rate_hz }
}

fn run(args: &[String]) -> Result<String, String> {
    let (command, rest) = args.split_first().ok_or_else(|| USAGE.to_owned())?;
    match command.as_str() {
        "info" => {
            let [model] = rest else { return Err(format!("info takes one MODEL argument\n{USAGE}")) };
            if tromotion_cli::mocap::is_bvh(model) {
                let bvh = import_bvh_file(model, &BvhOptions::default()).map_err(|e| e.to_string())?;
                return Ok(tromotion_cli::mocap::info_text(model, &MocapFile::bvh(&bvh)));
            }
            if tromotion_cli::mocap::is_fbx(model) {
                let fbx = import_fbx_file(model, &FbxOptions::default()).map_err(|e| e.to_string())?;
                return Ok(tromotion_cli::mocap::info_text(model, &fbx_file(&fbx)));
            }
            let import = import_file(model, &ImportOptions::default()).map_err(|e| format!("{model}: {e}"))?;
            Ok(tromotion_cli::info::info_text(model, &import))
        }
        "sample" => {
            let (model, options) = rest.split_first().ok_or_else(|| format!("sample needs a MODEL\n{USAGE}"))?;
            let mut request =
                SampleRequest { clip: None, times: TimeToken::parse_list("0,0.1,mid,end,end+0.25")?, loop_mode: SampleLoop::Once, vertices: 64, compressed: None };
            let (mut compressed, mut precision_cm, mut shell_cm, mut of_size) = (false, None, None, None);
            let mut it = options.iter();
            while let Some(flag) = it.next() {
                let mut value = || it.next().cloned().ok_or_else(|| format!("{flag} needs a value"));
                match flag.as_str() {
                    "--clip" => request.clip = Some(value()?),
                    "--times" => request.times = TimeToken::parse_list(&value()?)?,
                    "--loop" => {
                        request.loop_mode = match value()?.as_str() {
                            "once" | "once-clamp" | "clamp" => SampleLoop::Once,
                            "repeat" => SampleLoop::Repeat,
                            other => return Err(format!("unknown loop mode '{other}'; valid: once, repeat")),
                        }
                    }
                    "--vertices" => request.vertices = value()?.parse().map_err(|_| "--vertices needs a number".to_owned())?,
                    "--compressed" => compressed = true,
                    "--precision-cm" => precision_cm = Some(number(flag, &value()?)?),
                    "--precision-of-size" => of_size = Some(number(flag, &value()?)?),
                    "--shell-cm" => shell_cm = Some(number(flag, &value()?)?),
                    other => return Err(format!("unknown option '{other}'\n{USAGE}")),
                }
            }
            if !compressed && (precision_cm.is_some() || shell_cm.is_some() || of_size.is_some()) {
                return Err("--precision-cm, --precision-of-size and --shell-cm need --compressed".into());
            }
            if precision_cm.is_some() && of_size.is_some() {
                return Err("give --precision-cm or --precision-of-size, not both".into());
            }
            request.compressed = compressed.then(|| tromotion_cli::compress::settings(precision_cm, shell_cm));
            let file = std::path::Path::new(model).file_name().map_or(model.clone(), |f| f.to_string_lossy().into_owned());
            if tromotion_cli::mocap::is_bvh(model) || tromotion_cli::mocap::is_fbx(model) {
                if request.compressed.is_some() {
                    return Err("--compressed applies to glTF models only".into());
                }
                let limit = BvhOptions::default().max_file_bytes;
                let bytes = tromotion_core::bounded_read::read_bounded(std::path::Path::new(model), limit).map_err(|e| format!("cannot read '{model}': {e}"))?;
                let report = if tromotion_cli::mocap::is_bvh(model) {
                    if request.clip.is_some() {
                        return Err("a BVH file holds one clip: --clip applies to glTF and FBX files".into());
                    }
                    let bvh = tromotion_core::bvh::import_bvh_slice(&bytes, model, &BvhOptions::default()).map_err(|e| e.to_string())?;
                    tromotion_cli::mocap::sample_report(&file, &bytes, &MocapFile::bvh(&bvh), None, &request.times, request.loop_mode)?
                } else {
                    let fbx = tromotion_core::fbx::import_fbx_slice(&bytes, model, &FbxOptions::default()).map_err(|e| e.to_string())?;
                    tromotion_cli::mocap::sample_report(&file, &bytes, &fbx_file(&fbx), request.clip.as_deref(), &request.times, request.loop_mode)?
                };
                return serde_json::to_string_pretty(&report).map(|s| s + "\n").map_err(|e| e.to_string());
            }
            // One read of the file: hashed and imported from the same bytes.
            let path = std::path::Path::new(model);
            let bytes = tromotion_core::gltf::read_model(path, &ImportOptions::default()).map_err(|e| e.to_string())?;
            let import = tromotion_core::gltf::import_slice(&bytes, path.parent(), &ImportOptions::default()).map_err(|e| format!("{model}: {e}"))?;
            if let (Some(settings), Some(r)) = (request.compressed.as_mut(), of_size) {
                settings.precision_m = r * tromotion_cli::compress::model_size(&import);
            }
            let report = sample_report(&file, &bytes, &import, &request)?;
            serde_json::to_string_pretty(&report).map(|s| s + "\n").map_err(|e| e.to_string())
        }
        "compress" => {
            let (model, options) = rest.split_first().ok_or_else(|| format!("compress needs a MODEL\n{USAGE}"))?;
            let (mut precision_cm, mut shell_cm, mut out_dir, mut as_json, mut of_size) = (None, None, None, false, None);
            let mut it = options.iter();
            while let Some(flag) = it.next() {
                let mut value = || it.next().cloned().ok_or_else(|| format!("{flag} needs a value"));
                match flag.as_str() {
                    "--precision-cm" => precision_cm = Some(number(flag, &value()?)?),
                    "--precision-of-size" => of_size = Some(number(flag, &value()?)?),
                    "--shell-cm" => shell_cm = Some(number(flag, &value()?)?),
                    "--out" => out_dir = Some(value()?),
                    "--json" => as_json = true,
                    other => return Err(format!("unknown option '{other}'; valid: --precision-cm, --precision-of-size, --shell-cm, --out, --json\n{USAGE}")),
                }
            }
            let import = import_file(model, &ImportOptions::default()).map_err(|e| format!("{model}: {e}"))?;
            if precision_cm.is_some() && of_size.is_some() {
                return Err("give --precision-cm or --precision-of-size, not both".into());
            }
            let mut settings = tromotion_cli::compress::settings(precision_cm, shell_cm);
            if let Some(r) = of_size {
                settings.precision_m = r * tromotion_cli::compress::model_size(&import);
            }
            tromotion_cli::compress::compress_text(model, &import, &settings, out_dir.as_deref(), as_json)
        }
        "mm-build" => {
            let (mut model, mut out, mut settings_path, mut looping, mut tags, mut sources) = (None, None, None, false, Vec::new(), Vec::new());
            let mut exclude = Vec::new();
            let mut it = rest.iter();
            while let Some(arg) = it.next() {
                let mut value = || it.next().cloned().ok_or_else(|| format!("{arg} needs a value"));
                match arg.as_str() {
                    "--model" => model = Some(value()?),
                    "--out" => out = Some(value()?),
                    "--settings" => settings_path = Some(value()?),
                    "--tag" => tags.push(value()?),
                    "--loop" => looping = true,
                    "--exclude" => exclude.push(tromotion_cli::mm_build::parse_exclude(&value()?)?),
                    flag if flag.starts_with("--") => return Err(format!("unknown option '{flag}'; valid: --model, --out, --settings, --tag, --loop, --exclude\n{USAGE}")),
                    source => sources.push(source.to_owned()),
                }
            }
            let model = model.ok_or_else(|| format!("mm-build needs --model MODEL.glb\n{USAGE}"))?;
            let out = out.ok_or_else(|| format!("mm-build needs --out DB.mmdb\n{USAGE}"))?;
            let settings = match settings_path {
                Some(p) => {
                    let text = tromotion_core::ron_file::read_text(&p).map_err(|e| e.to_string())?;
                    tromotion_core::ron_file::parse(&text, &p).map_err(|e| e.to_string())?
                }
                None => Default::default(),
            };
            tromotion_cli::mm_build::mm_build(&tromotion_cli::mm_build::MmBuild { model: &model, sources: &sources, out: &out, settings, looping, tags, exclude })
        }
        "validate" => {
            let (machine, options) = rest.split_first().ok_or_else(|| format!("validate needs a MACHINE.ron\n{USAGE}"))?;
            let flags = parse_flags(options, &["--model"])?;
            let model = flags.get("--model").ok_or_else(|| format!("validate needs --model MODEL.glb\n{USAGE}"))?;
            tromotion_cli::machine::validate(machine, model)
        }
        "memory" => {
            let (model, options) = rest.split_first().ok_or_else(|| format!("memory needs a MODEL\n{USAGE}"))?;
            // `--compressed` (no value): the machine on compressed clips.
            let compressed = options.iter().any(|o| o == "--compressed");
            let options: Vec<String> = options.iter().filter(|o| *o != "--compressed").cloned().collect();
            let flags = parse_flags(&options, &["--machine"])?;
            if compressed && !flags.contains_key("--machine") {
                return Err(format!("memory --compressed needs --machine MACHINE.sm.ron\n{USAGE}"));
            }
            tromotion_cli::memory::memory_text(model, flags.get("--machine").map(String::as_str), compressed)
        }
        "graph" => {
            let (machine, options) = rest.split_first().ok_or_else(|| format!("graph needs a MACHINE.ron\n{USAGE}"))?;
            let flags = parse_flags(options, &["--format"])?;
            let format = tromotion_cli::graph::GraphFormat::parse(flags.get("--format").map_or("svg", String::as_str))?;
            tromotion_cli::graph::graph_text(machine, format)
        }
        "help" | "--help" | "-h" => Ok(format!("{USAGE}\n")),
        other => Err(format!("unknown command '{other}'\n{USAGE}")),
    }
}

/// A positive finite number for `flag`.
fn number(flag: &str, text: &str) -> Result<f32, String> {
    match text.parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("{flag} needs a positive number, got '{text}'")),
    }
}

/// `--flag value` pairs, only the allowed flags.
fn parse_flags(options: &[String], allowed: &[&str]) -> Result<std::collections::HashMap<String, String>, String> {
    let mut flags = std::collections::HashMap::new();
    let mut it = options.iter();
    while let Some(flag) = it.next() {
        if !allowed.contains(&flag.as_str()) {
            return Err(format!("unknown option '{flag}'; valid: {}\n{USAGE}", allowed.join(", ")));
        }
        let value = it.next().ok_or_else(|| format!("{flag} needs a value"))?;
        flags.insert(flag.clone(), value.clone());
    }
    Ok(flags)
}
