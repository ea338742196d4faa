//! `tromotion compress`: every clip of a model compressed within an error
//! bound, with bytes, ratio and the measured error per clip and in total.

use serde_json::{json, Value};
use std::path::Path;
use std::time::Instant;
use tromotion_core::compress::{compress_clip_with_shells, measure_error_with_shells, CompressedClip, CompressionSettings};
use tromotion_core::gltf::shell_distances;
use tromotion_core::gltf::GltfImport;

/// The model's size as the reference README defines its length scale: the
/// largest node translation (at least 1).
pub fn model_size(import: &GltfImport) -> f32 {
    import.nodes.iter().map(|n| (n.translation[0].powi(2) + n.translation[1].powi(2) + n.translation[2].powi(2)).sqrt()).fold(1.0, f32::max)
}

/// Settings from `--precision-cm` and `--shell-cm` (centimetres; `None`: defaults).
pub fn settings(precision_cm: Option<f32>, shell_cm: Option<f32>) -> CompressionSettings {
    let mut s = CompressionSettings::default();
    if let Some(p) = precision_cm {
        s.precision_m = p / 100.0;
    }
    if let Some(d) = shell_cm {
        s.shell_distance_m = d / 100.0;
    }
    s
}

/// One compressed clip and its figures.
pub struct CompressedEntry {
    /// Index into `GltfImport::clips`.
    pub clip_index: usize,
    /// The compressed clip.
    pub clip: CompressedClip,
    /// The row of the report (JSON object).
    pub row: Value,
}

/// Compresses every clip of `import` (all skeletons), each joint's shell
/// at its farthest skinned vertex (at least `settings.shell_distance_m`).
pub fn compress_all(import: &GltfImport, settings: &CompressionSettings) -> Result<Vec<CompressedEntry>, String> {
    let size = model_size(import);
    let mut out = Vec::new();
    for (i, c) in import.clips.iter().enumerate() {
        let skeleton = &import.skeletons[c.skeleton].skeleton;
        let start = Instant::now();
        let shells = shell_distances(import, c.skeleton, settings.shell_distance_m).map_err(|e| e.to_string())?;
        let (clip, report) = compress_clip_with_shells(&c.clip, skeleton, settings, &shells).map_err(|e| format!("clip '{}': {e}", c.name))?;
        let seconds = start.elapsed().as_secs_f64();
        let measured = measure_error_with_shells(&c.clip, &clip, skeleton, &shells).map_err(|e| format!("clip '{}': {e}", c.name))?;
        let row = json!({
            "name": c.name,
            "skeleton": c.skeleton,
            "gltf_bytes": c.source_accessor_bytes,
            "runtime_bytes": c.clip.memory_bytes(),
            "compressed_bytes": clip.memory_bytes(),
            "file_bytes": clip.to_bytes().len(),
            "max_error_m": measured.max_error_m,
            "max_error_ratio": measured.max_error_m / size,
            "precision_met": report.precision_met,
            "sample_rate_hz": report.sample_rate_hz,
            "key_times": report.key_times,
            "frames": report.frame_count,
            "animated_tracks": report.animated_tracks,
            "constant_tracks": report.constant_tracks,
            "spline_tracks": report.spline_tracks,
            "dropped_tracks": report.dropped_tracks,
            "mean_bits": report.mean_bits,
            "compress_seconds": seconds,
        });
        out.push(CompressedEntry { clip_index: i, clip, row });
    }
    Ok(out)
}

fn safe_file_name(name: &str) -> String {
    let s: String = name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
    if s.is_empty() {
        "clip".into()
    } else {
        s
    }
}

/// The `compress` command: a Markdown table (or one JSON object with
/// `--json`), and `.troclip` files in `out_dir` when given.
pub fn compress_text(model: &str, import: &GltfImport, settings: &CompressionSettings, out_dir: Option<&str>, as_json: bool) -> Result<String, String> {
    let start = Instant::now();
    let entries = compress_all(import, settings)?;
    let seconds = start.elapsed().as_secs_f64();
    let size = model_size(import);
    if let Some(dir) = out_dir {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create '{dir}': {e}"))?;
        let several = import.skeletons.len() > 1;
        for e in &entries {
            let c = &import.clips[e.clip_index];
            let name = if several { format!("{}.skin{}", safe_file_name(&c.name), c.skeleton) } else { safe_file_name(&c.name) };
            let path = Path::new(dir).join(format!("{name}.troclip"));
            e.clip.write_file(&path).map_err(|err| format!("cannot write '{}': {err}", path.display()))?;
        }
    }
    let sum = |key: &str| entries.iter().map(|e| e.row[key].as_u64().unwrap_or(0)).sum::<u64>();
    let max_error = entries.iter().map(|e| e.row["max_error_m"].as_f64().unwrap_or(0.0)).fold(0.0, f64::max);
    let total = json!({
        "gltf_bytes": sum("gltf_bytes"),
        "runtime_bytes": sum("runtime_bytes"),
        "compressed_bytes": sum("compressed_bytes"),
        "file_bytes": sum("file_bytes"),
        "max_error_m": max_error,
        "max_error_ratio": max_error / size as f64,
        "compress_seconds": seconds,
    });
    if as_json {
        let report = json!({
            "model": model,
            "model_size": size,
            "precision_m": settings.precision_m,
            "shell_distance_m": settings.shell_distance_m,
            "clips": entries.iter().map(|e| e.row.clone()).collect::<Vec<_>>(),
            "total": total,
        });
        return serde_json::to_string_pretty(&report).map(|s| s + "\n").map_err(|e| e.to_string());
    }
    let mut out = format!(
        "# Compression: {model}\n\nPrecision {} cm on virtual points at each joint's farthest skinned vertex (at least {} cm); model size {size:.3} (largest node translation); error measured on virtual points through the hierarchy.\n\n",
        settings.precision_m * 100.0,
        settings.shell_distance_m * 100.0
    );
    out += "| Clip | Skel | Rate Hz | Frames | glTF bytes | Runtime bytes | Compressed bytes | Ratio to glTF | Max error cm | Error / size | Seconds |\n";
    out += "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for e in &entries {
        let r = &e.row;
        let ratio = r["gltf_bytes"].as_f64().unwrap_or(0.0) / r["compressed_bytes"].as_f64().unwrap_or(1.0);
        out += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {ratio:.2}:1 | {:.4} | {:.1e} | {:.3} |{}\n",
            r["name"].as_str().unwrap_or(""),
            r["skeleton"],
            if r["key_times"].as_bool() == Some(true) {
                format!("key times (mean {:.1})", r["sample_rate_hz"].as_f64().unwrap_or(0.0))
            } else {
                r["sample_rate_hz"].to_string()
            },
            match r["spline_tracks"].as_u64() {
                Some(n) if n > 0 => format!("{} (+ {n} spline tracks as keys)", r["frames"]),
                _ => r["frames"].to_string(),
            },
            r["gltf_bytes"],
            r["runtime_bytes"],
            r["compressed_bytes"],
            r["max_error_m"].as_f64().unwrap_or(0.0) * 100.0,
            r["max_error_ratio"].as_f64().unwrap_or(0.0),
            r["compress_seconds"].as_f64().unwrap_or(0.0),
            if r["precision_met"].as_bool() == Some(false) { " precision not met" } else { "" }
        );
    }
    let ratio = total["gltf_bytes"].as_f64().unwrap_or(0.0) / total["compressed_bytes"].as_f64().unwrap_or(1.0).max(1.0);
    out += &format!(
        "| **Total** ({} clips) | | | | {} | {} | {} | {ratio:.2}:1 | {:.4} | {:.1e} | {seconds:.3} |\n",
        entries.len(),
        total["gltf_bytes"],
        total["runtime_bytes"],
        total["compressed_bytes"],
        max_error * 100.0,
        max_error / size as f64
    );
    Ok(out)
}
