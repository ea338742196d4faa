//! `tromotion mm-build`: a motion-matching database from a model's clips and
//! motion capture retargeted onto it, written as a file, with a report.

use std::fmt::Write;
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::motion_matching::{DatabaseSettings, MotionDatabase};
use tromotion_core::retarget::retarget_motion_capture_file;
use tromotion_core::{Clip, LoopMode};

/// What to build.
pub struct MmBuild<'a> {
    /// The character (its first skeleton is the database's).
    pub model: &'a str,
    /// Clip names of the model, or `.bvh` / `.fbx` files retargeted onto it (none: every clip of the model).
    pub sources: &'a [String],
    /// Where to write the database.
    pub out: &'a str,
    /// Settings (joint names, rate, trajectory, weights).
    pub settings: DatabaseSettings,
    /// Loop every clip (locomotion cycles); else each keeps its own loop mode.
    pub looping: bool,
    /// Tags for every clip.
    pub tags: Vec<String>,
    /// Frames never searched: `(clip, from seconds, to seconds)`.
    pub exclude: Vec<(String, f32, f32)>,
}

/// Parses `--exclude CLIP:FROM-TO` (seconds, clip time).
pub fn parse_exclude(text: &str) -> Result<(String, f32, f32), String> {
    let bad = || format!("--exclude '{text}': write CLIP:FROM-TO in seconds, e.g. 131_01:2.5-3.1");
    let (clip, range) = text.rsplit_once(':').ok_or_else(bad)?;
    let (from, to) = range.split_once('-').ok_or_else(bad)?;
    let (from, to) = (from.trim().parse::<f32>().map_err(|_| bad())?, to.trim().parse::<f32>().map_err(|_| bad())?);
    if clip.is_empty() || !(from.is_finite() && to.is_finite() && from <= to) {
        return Err(bad());
    }
    Ok((clip.to_owned(), from, to))
}

/// Builds, writes and reports.
pub fn mm_build(request: &MmBuild) -> Result<String, String> {
    let import = import_file(request.model, &ImportOptions::default()).map_err(|e| format!("{}: {e}", request.model))?;
    let skeleton = &import.skeletons.first().ok_or_else(|| format!("{}: no skeleton", request.model))?.skeleton;
    let own: Vec<&Clip> = import.clips.iter().filter(|c| c.skeleton == 0).map(|c| &c.clip).collect();
    let mut clips: Vec<Clip> = Vec::new();
    if request.sources.is_empty() {
        clips.extend(own.iter().map(|c| (*c).clone()));
    }
    for source in request.sources {
        let lower = source.to_ascii_lowercase();
        if lower.ends_with(".bvh") || lower.ends_with(".fbx") {
            clips.extend(retarget_motion_capture_file(source, skeleton).map_err(|e| e.to_string())?);
        } else {
            let names: Vec<&str> = own.iter().map(|c| c.name()).collect();
            let clip = own
                .iter()
                .find(|c| c.name() == source)
                .ok_or_else(|| format!("no clip named '{source}' in {}; valid clips: {}", request.model, names.join(", ")))?;
            clips.push((*clip).clone());
        }
    }
    if request.looping {
        clips = clips.iter().map(|c| c.with_loop_mode(LoopMode::Repeat)).collect();
    }
    let tags: Vec<&str> = request.tags.iter().map(String::as_str).collect();
    let set: Vec<(&Clip, &[&str])> = clips.iter().map(|c| (c, tags.as_slice())).collect();
    let start = std::time::Instant::now();
    let mut db = MotionDatabase::build(skeleton, &set, &request.settings).map_err(|e| e.to_string())?;
    for (clip, from, to) in &request.exclude {
        db.exclude_range(clip, *from, *to).map_err(|e| format!("--exclude {clip}:{from}-{to}: {e}"))?;
    }
    let seconds = start.elapsed().as_secs_f64();
    let bytes = db.to_bytes();
    std::fs::write(request.out, &bytes).map_err(|e| format!("cannot write '{}': {e}", request.out))?;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: {} frames at {} Hz, {} features per frame, built in {:.2} s",
        request.out,
        db.frame_count(),
        db.sample_rate_hz(),
        db.feature_count(),
        seconds
    );
    let _ = writeln!(
        s,
        "file {} bytes ({:.1} per frame); in memory {} bytes ({:.1} per frame, with the search boxes)",
        bytes.len(),
        bytes.len() as f64 / db.frame_count().max(1) as f64,
        db.memory_bytes(),
        db.memory_bytes() as f64 / db.frame_count().max(1) as f64
    );
    if db.excluded_frame_count() > 0 {
        let _ = writeln!(s, "{} frames marked unusable (--exclude)", db.excluded_frame_count());
    }
    for c in db.clips() {
        let _ = writeln!(
            s,
            "  '{}': {} frames ({} not searched at the end){}",
            c.name,
            c.frame_count,
            c.excluded_end,
            if c.tags.is_empty() { String::new() } else { format!(", tags {}", c.tags.join(", ")) }
        );
    }
    Ok(s)
}
