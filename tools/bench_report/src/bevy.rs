//! Reading `bench-results/bevy.csv`, written by the `bench_bevy` example.
//!
//! Header: `mode,count,frames,mean_ms,median_ms,p95_ms,segment_ms` (columns
//! are found by name, so their order does not matter and extra ones are
//! ignored). `segment_ms` is the per-frame time spent in animation, transform
//! propagation and skin preparation; `mean_ms` the whole frame.

use std::path::Path;

/// One row of `bevy.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct BevyRow {
    /// Run mode: `baseline`, `bevy`, `tromotion-direct`, ... (any name).
    pub mode: String,
    /// Number of characters in the scene.
    pub count: u64,
    /// Mean whole-frame time, in milliseconds.
    pub mean_ms: f64,
    /// Per-frame animation + propagation + skin preparation time, in ms.
    pub segment_ms: f64,
}

/// Reads and parses a `bevy.csv` file.
pub fn read_csv(path: &Path) -> Result<Vec<BevyRow>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    parse_csv(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Parses the CSV text. Blank lines and `#` comments are skipped. When a
/// (mode, count) pair appears more than once, the last row wins (a re-run
/// appended to the file).
pub fn parse_csv(text: &str) -> Result<Vec<BevyRow>, String> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (_, header) = lines.next().ok_or("empty file")?;
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let col = |name: &str| {
        names
            .iter()
            .position(|n| *n == name)
            .ok_or_else(|| format!("header has no `{name}` column: {header}"))
    };
    let (mode_c, count_c, mean_c, seg_c) = (
        col("mode")?,
        col("count")?,
        col("mean_ms")?,
        col("segment_ms")?,
    );
    let mut rows: Vec<BevyRow> = Vec::new();
    for (line_no, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let field = |c: usize| {
            fields
                .get(c)
                .copied()
                .ok_or_else(|| format!("line {line_no}: too few fields"))
        };
        let number = |c: usize| -> Result<f64, String> {
            field(c)?.parse().map_err(|e| {
                format!(
                    "line {line_no}: `{}` in column {}: {e}",
                    fields[c], names[c]
                )
            })
        };
        let row = BevyRow {
            mode: field(mode_c)?.to_owned(),
            count: field(count_c)?
                .parse()
                .map_err(|e| format!("line {line_no}: bad count: {e}"))?,
            mean_ms: number(mean_c)?,
            segment_ms: number(seg_c)?,
        };
        rows.retain(|r| !(r.mode == row.mode && r.count == row.count));
        rows.push(row);
    }
    Ok(rows)
}

/// The mode names in first-seen order, `baseline` and `bevy` first if present.
pub fn modes(rows: &[BevyRow]) -> Vec<String> {
    let mut modes: Vec<String> = Vec::new();
    for r in rows {
        if !modes.contains(&r.mode) {
            modes.push(r.mode.clone());
        }
    }
    let rank = |m: &String| match m.as_str() {
        "baseline" => 0,
        "bevy" => 1,
        _ => 2,
    };
    modes.sort_by_key(rank); // stable: keeps file order within a rank
    modes
}

/// The character counts in ascending order.
pub fn counts(rows: &[BevyRow]) -> Vec<u64> {
    let mut counts: Vec<u64> = rows.iter().map(|r| r.count).collect();
    counts.sort_unstable();
    counts.dedup();
    counts
}

/// The row for `mode` at `count`, if any.
pub fn find<'a>(rows: &'a [BevyRow], mode: &str, count: u64) -> Option<&'a BevyRow> {
    rows.iter().find(|r| r.mode == mode && r.count == count)
}

/// A human label for a mode in plots: `bevy` is Bevy's own `bevy_animation`.
pub fn mode_label(mode: &str) -> String {
    let engine = if mode == "bevy" {
        "bevy_animation"
    } else {
        mode
    };
    format!("Bevy app: {engine} (anim+propagation+skin)")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_by_column_name_and_last_row_wins() {
        let text = "mode,count,frames,mean_ms,median_ms,p95_ms,segment_ms\n\
                    bevy,100,300,5.0,4.9,6.0,2.0\n\
                    \n\
                    tromotion-direct,100,300,4.0,3.9,5.0,0.5\n\
                    bevy,100,300,6.0,5.9,7.0,3.0\n";
        let rows = parse_csv(text).unwrap();
        assert_eq!(rows.len(), 2);
        let bevy = find(&rows, "bevy", 100).unwrap();
        assert_eq!((bevy.mean_ms, bevy.segment_ms), (6.0, 3.0));
        assert_eq!(modes(&rows), ["bevy", "tromotion-direct"]);
        assert_eq!(counts(&rows), [100]);
        assert!(parse_csv("mode,count\nbevy,1\n").is_err());
        assert!(parse_csv("mode,count,mean_ms,segment_ms\nbevy,x,1,1\n").is_err());
    }
}
