//! Reading a criterion 0.5 output directory (`target/criterion`).
//!
//! Criterion writes one directory per benchmark, `<root>/<group>/<value>/` or,
//! for `BenchmarkId::new(function, value)`, `<root>/<group>/<function>/<value>/`.
//! Inside, `new/` holds the latest run (`benchmark.json`, `estimates.json`,
//! ...), `base/` the previous one and `change/` the relative change between
//! them. Only `new/` is read here.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

use serde_json::Value;

/// A benchmark's throughput, as criterion recorded it in `benchmark.json`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Throughput {
    /// `Throughput::Elements(n)`: joints, vertices, characters...
    Elements(u64),
    /// `Throughput::Bytes(n)` or `BytesDecimal(n)`.
    Bytes(u64),
}

/// One benchmark's latest (`new/`) result.
#[derive(Clone, Debug, PartialEq)]
pub struct Bench {
    /// `group_id`, e.g. `local_to_model`.
    pub group: String,
    /// `function_id`, if the benchmark had one (e.g. `update`).
    pub function: Option<String>,
    /// `value_str`, e.g. the rig name `gen64` or the character count `1000`.
    pub value: String,
    /// The id inside the group: `function/value`, or `value` alone.
    pub id: String,
    /// The declared throughput, if any.
    pub throughput: Option<Throughput>,
    /// Mean time per iteration, in nanoseconds.
    pub mean_ns: f64,
    /// Median time per iteration, in nanoseconds.
    pub median_ns: f64,
    /// When `new/estimates.json` was last written (to spot stale results).
    pub modified: Option<SystemTime>,
}

impl Bench {
    /// Elements per iteration, if the throughput is `Elements`.
    pub fn elements(&self) -> Option<u64> {
        match self.throughput {
            Some(Throughput::Elements(n)) if n > 0 => Some(n),
            _ => None,
        }
    }

    /// Mean nanoseconds per element (joint, vertex, character).
    pub fn ns_per_element(&self) -> Option<f64> {
        self.elements().map(|n| self.mean_ns / n as f64)
    }

    /// Median nanoseconds per element.
    pub fn median_ns_per_element(&self) -> Option<f64> {
        self.elements().map(|n| self.median_ns / n as f64)
    }
}

/// Reads every benchmark under `root` that has a `new/benchmark.json`, sorted
/// by group then id. Unreadable benchmarks are reported on stderr and skipped.
pub fn read_dir(root: &Path) -> Result<Vec<Bench>, String> {
    if !root.is_dir() {
        return Err(format!("{} is not a directory", root.display()));
    }
    let mut new_dirs = Vec::new();
    collect_new_dirs(root, &mut new_dirs);
    let mut benches = Vec::new();
    for dir in new_dirs {
        match read_bench(&dir) {
            Ok(b) => benches.push(b),
            Err(e) => eprintln!("notice: skipping {}: {e}", dir.display()),
        }
    }
    benches.sort_by(|a, b| (&a.group, &a.id).cmp(&(&b.group, &b.id)));
    Ok(benches)
}

/// Finds the `new/` directories that hold a `benchmark.json` (symlinks are not
/// followed).
fn collect_new_dirs(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    let mut subdirs: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
        .map(|e| e.path())
        .collect();
    subdirs.sort();
    for sub in subdirs {
        if sub.file_name().is_some_and(|n| n == "new") {
            if sub.join("benchmark.json").is_file() {
                out.push(sub);
            }
        } else if !sub
            .file_name()
            .is_some_and(|n| n == "base" || n == "change")
        {
            collect_new_dirs(&sub, out);
        }
    }
}

fn read_json(path: &Path) -> Result<Value, String> {
    let text = fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Reads one benchmark from its `new/` directory.
pub fn read_bench(new_dir: &Path) -> Result<Bench, String> {
    let meta = read_json(&new_dir.join("benchmark.json"))?;
    let estimates_path = new_dir.join("estimates.json");
    let est = read_json(&estimates_path)?;
    let text = |key: &str| meta.get(key).and_then(Value::as_str).map(str::to_owned);
    let group = text("group_id").ok_or("benchmark.json has no group_id")?;
    let function = text("function_id");
    let value = text("value_str");
    let id = match (&function, &value) {
        (Some(f), Some(v)) => format!("{f}/{v}"),
        (Some(f), None) => f.clone(),
        (None, Some(v)) => v.clone(),
        (None, None) => String::from("(none)"),
    };
    let throughput = meta.get("throughput").and_then(parse_throughput);
    let point = |key: &str| {
        est.get(key)
            .and_then(|e| e.get("point_estimate"))
            .and_then(Value::as_f64)
            .ok_or_else(|| format!("estimates.json has no {key}.point_estimate"))
    };
    Ok(Bench {
        group,
        function,
        value: value.unwrap_or_else(|| id.clone()),
        id,
        throughput,
        mean_ns: point("mean")?,
        median_ns: point("median")?,
        modified: fs::metadata(&estimates_path)
            .and_then(|m| m.modified())
            .ok(),
    })
}

/// `{"Elements": 23}`, `{"Bytes": 4096}`, `{"BytesDecimal": 4096}` or `null`.
fn parse_throughput(v: &Value) -> Option<Throughput> {
    let obj = v.as_object()?;
    if let Some(n) = obj.get("Elements").and_then(Value::as_u64) {
        return Some(Throughput::Elements(n));
    }
    obj.get("Bytes")
        .or_else(|| obj.get("BytesDecimal"))
        .and_then(Value::as_u64)
        .map(Throughput::Bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Writes a fake criterion benchmark directory like criterion 0.5 does.
    fn write_bench(root: &Path, dir: &str, meta: &str, mean: f64, median: f64) {
        let new = root.join(dir).join("new");
        fs::create_dir_all(&new).unwrap();
        fs::write(new.join("benchmark.json"), meta).unwrap();
        let est = format!(
            r#"{{"mean":{{"point_estimate":{mean},"standard_error":1.0}},
               "median":{{"point_estimate":{median},"standard_error":1.0}}}}"#
        );
        fs::write(new.join("estimates.json"), est).unwrap();
    }

    fn temp_root(name: &str) -> PathBuf {
        let root = std::env::temp_dir().join(format!("bench_report_{name}_{}", std::process::id()));
        let _ = fs::remove_dir_all(&root);
        root
    }

    #[test]
    fn reads_ns_per_element_and_function_ids() {
        let root = temp_root("parse");
        write_bench(
            &root,
            "local_to_model/gen64",
            r#"{"group_id":"local_to_model","function_id":null,"value_str":"gen64",
                "throughput":{"Elements":64}}"#,
            640.0,
            320.0,
        );
        write_bench(
            &root,
            "state_machine/update/1000",
            r#"{"group_id":"state_machine","function_id":"update","value_str":"1000",
                "throughput":{"Elements":1000}}"#,
            50_000.0,
            48_000.0,
        );
        // Not a result: `change/` holds relative changes and must be ignored.
        let change = root.join("local_to_model/gen64/change");
        fs::create_dir_all(&change).unwrap();
        fs::write(
            change.join("estimates.json"),
            r#"{"mean":{"point_estimate":-0.5}}"#,
        )
        .unwrap();

        let benches = read_dir(&root).unwrap();
        assert_eq!(benches.len(), 2);
        let ltm = &benches[0];
        assert_eq!(
            (ltm.group.as_str(), ltm.id.as_str()),
            ("local_to_model", "gen64")
        );
        assert_eq!(ltm.throughput, Some(Throughput::Elements(64)));
        assert_eq!(ltm.ns_per_element(), Some(10.0));
        assert_eq!(ltm.median_ns_per_element(), Some(5.0));
        let sm = &benches[1];
        assert_eq!(sm.id, "update/1000");
        assert_eq!(sm.function.as_deref(), Some("update"));
        assert_eq!(sm.value, "1000");
        assert_eq!(sm.ns_per_element(), Some(50.0));
        fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn missing_throughput_gives_no_per_element_cost() {
        let root = temp_root("nothroughput");
        write_bench(
            &root,
            "misc/x",
            r#"{"group_id":"misc","function_id":null,"value_str":"x","throughput":null}"#,
            100.0,
            90.0,
        );
        let benches = read_dir(&root).unwrap();
        assert_eq!(benches[0].throughput, None);
        assert_eq!(benches[0].ns_per_element(), None);
        assert!(read_dir(&root.join("missing")).is_err());
        fs::remove_dir_all(&root).unwrap();
    }
}
