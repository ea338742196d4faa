//! `bench_report`: turns TroMotion benchmark results into PNG plots and
//! Markdown tables.
//!
//! ```text
//! cargo run --release --manifest-path tools/bench_report/Cargo.toml -- \
//!     --criterion target/criterion --bevy bench-results/bevy.csv --out docs/bench
//! ```
//!
//! Inputs (each optional: a missing one skips its plots and tables with a
//! notice):
//! - `--criterion DIR` (default `target/criterion`): criterion 0.5 output of
//!   `cargo bench -p tromotion_core`; every `<group>/<id>/new/benchmark.json`
//!   with its `estimates.json` is read.
//! - `--bevy FILE` (default `bench-results/bevy.csv`): the CSV written by the
//!   `bench_bevy` example (`mode,count,...,mean_ms,...,segment_ms`).
//!
//! Outputs, in `--out DIR` (default `docs/bench`): `cost_vs_joints.png`,
//! `cost_vs_characters.png` and `tables.md` (also printed to stdout).
//!
//! Text is drawn with a TrueType font read at run time: `--font PATH`, else
//! DejaVu Sans (`fonts-dejavu-core`), else any `.ttf` under /usr/share/fonts.

#![warn(missing_docs)]

mod bevy;
mod criterion;
mod font;
mod plot;
mod suite;
mod tables;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

const USAGE: &str =
    "usage: bench_report [--criterion DIR] [--bevy FILE] [--out DIR] [--font FILE.ttf]
  --criterion DIR  criterion output directory      (default target/criterion)
  --bevy FILE      bench_bevy CSV                  (default bench-results/bevy.csv)
  --out DIR        where the PNGs and tables.md go (default docs/bench)
  --font FILE      TrueType font for the plots     (default DejaVu Sans)";

/// Command-line options.
struct Args {
    criterion: PathBuf,
    bevy: PathBuf,
    out: PathBuf,
    font: Option<PathBuf>,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        criterion: PathBuf::from("target/criterion"),
        bevy: PathBuf::from("bench-results/bevy.csv"),
        out: PathBuf::from("docs/bench"),
        font: None,
    };
    let mut it = std::env::args_os().skip(1);
    while let Some(flag) = it.next() {
        let flag = flag.to_string_lossy().into_owned();
        if flag == "-h" || flag == "--help" {
            println!("{USAGE}");
            std::process::exit(0);
        }
        let value = it
            .next()
            .map(PathBuf::from)
            .ok_or_else(|| format!("{flag} needs a value"))?;
        match flag.as_str() {
            "--criterion" => args.criterion = value,
            "--bevy" => args.bevy = value,
            "--out" => args.out = value,
            "--font" => args.font = Some(value),
            _ => return Err(format!("unknown argument `{flag}`")),
        }
    }
    Ok(args)
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), String> {
    let args = parse_args().map_err(|e| format!("{e}\n{USAGE}"))?;
    let font = font::find(args.font.as_deref())?;
    font::register(&font)?;

    let benches = if args.criterion.is_dir() {
        let benches = criterion::read_dir(&args.criterion)?;
        println!(
            "read {} criterion benchmarks from {}",
            benches.len(),
            args.criterion.display()
        );
        warn_stale(&benches);
        Some(benches).filter(|b| !b.is_empty())
    } else {
        println!(
            "notice: no criterion directory at {}: skipping its plots and tables",
            args.criterion.display()
        );
        None
    };
    let bevy_rows = if args.bevy.is_file() {
        let rows = bevy::read_csv(&args.bevy)?;
        println!("read {} rows from {}", rows.len(), args.bevy.display());
        Some(rows).filter(|r| !r.is_empty())
    } else {
        println!(
            "notice: no {}: skipping the Bevy app lines and table",
            args.bevy.display()
        );
        None
    };
    if let Some(benches) = &benches {
        let missing: Vec<&str> = suite::PER_JOINT_GROUPS
            .iter()
            .chain(&[suite::CPU_SKINNING, suite::STATE_MACHINE])
            .chain(suite::CROWD_GROUPS)
            .copied()
            .filter(|g| suite::in_group(benches, g).next().is_none())
            .collect();
        if !missing.is_empty() {
            println!("notice: no results for {}", missing.join(", "));
        }
        let unknown: Vec<&str> = suite::groups(benches)
            .into_iter()
            .filter(|g| !suite::is_known(g))
            .collect();
        if !unknown.is_empty() {
            println!(
                "notice: groups listed under \"Other groups\" only: {}",
                unknown.join(", ")
            );
        }
    }

    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
    let joints_png = args.out.join("cost_vs_joints.png");
    let drawn = match &benches {
        Some(b) => plot::cost_vs_joints(b, &joints_png)
            .map_err(|e| format!("{}: {e}", joints_png.display()))?,
        None => false,
    };
    report(drawn, &joints_png, "no per-joint criterion results");
    let chars_png = args.out.join("cost_vs_characters.png");
    let drawn = plot::cost_vs_characters(benches.as_deref(), bevy_rows.as_deref(), &chars_png)
        .map_err(|e| format!("{}: {e}", chars_png.display()))?;
    report(drawn, &chars_png, "no crowd results and no bevy.csv rows");

    let md = tables::render(benches.as_deref(), bevy_rows.as_deref());
    let md_path = args.out.join("tables.md");
    std::fs::write(&md_path, &md)
        .map_err(|e| format!("cannot write {}: {e}", md_path.display()))?;
    println!("wrote {}\n", md_path.display());
    print!("{md}");
    Ok(())
}

fn report(drawn: bool, path: &std::path::Path, why_not: &str) {
    if drawn {
        println!("wrote {}", path.display());
    } else {
        println!("notice: {} not drawn: {why_not}", path.display());
    }
}

/// Criterion never deletes old results: point out groups much older than the
/// newest result (e.g. a renamed or removed benchmark).
fn warn_stale(benches: &[criterion::Bench]) {
    let Some(newest) = benches.iter().filter_map(|b| b.modified).max() else {
        return;
    };
    let day = Duration::from_secs(24 * 3600);
    let mut stale: Vec<&str> = benches
        .iter()
        .filter(|b| {
            b.modified
                .is_some_and(|m| newest.duration_since(m).unwrap_or_default() > day)
        })
        .map(|b| b.group.as_str())
        .collect();
    stale.dedup();
    if !stale.is_empty() {
        println!(
            "notice: results more than a day older than the newest ones: {}",
            stale.join(", ")
        );
    }
}
