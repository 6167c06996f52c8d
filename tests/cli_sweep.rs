//! End-to-end tests of `evdevs sweep` and `evdevs sweep merge` (issue 12), on the real binary:
//! `--set` against edited files, grid and Latin-hypercube tables, the same bytes whatever
//! `--jobs`, shards merged into the unsharded table, `--resume` after a kill, failing points as
//! status rows, bad study files and flags, and the table's columns. Parquet, `--plot` and
//! charge-sustaining studies are tested with their modules.
//!
//! The studies run on cycles cut to their first minute (`a60.csv`, `b40.csv`), where a Bolt
//! run takes well under a millisecond, except where a test needs a sweep long enough to kill.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

#[path = "regressions/support.rs"]
mod support;
use support::*;

/// A temporary directory holding short cycles: `a60.csv` (the first 60 s of UDDS), `b40.csv`
/// (the first 40 s of HWFET) and `hill.csv` (the first 120 s of UDDS on a 3 % grade).
struct Dir {
    tmp: tempfile::TempDir,
}

impl Dir {
    fn new() -> Dir {
        let d = Dir {
            tmp: tempfile::tempdir().unwrap(),
        };
        for (name, bundled, seconds) in [("a60.csv", "udds", 60), ("b40.csv", "hwfet", 40)] {
            let text =
                std::fs::read_to_string(repo(&format!("models/cycles/{bundled}.csv"))).unwrap();
            let head: String = text
                .lines()
                .take(seconds + 2)
                .map(|l| l.to_owned() + "\n")
                .collect();
            d.write(name, &head);
        }
        // Two minutes of UDDS up a 3 % grade.
        let udds = std::fs::read_to_string(repo("models/cycles/udds.csv")).unwrap();
        let hill: String = std::iter::once("time_s,speed_mps,grade\n".to_owned())
            .chain(
                udds.lines()
                    .skip(1)
                    .take(121)
                    .map(|l| format!("{l},0.03\n")),
            )
            .collect();
        d.write("hill.csv", &hill);
        d
    }

    fn path(&self, name: &str) -> PathBuf {
        self.tmp.path().join(name)
    }

    fn write(&self, name: &str, text: &str) -> PathBuf {
        file(self.tmp.path(), name, text)
    }

    fn read(&self, name: &str) -> Vec<u8> {
        std::fs::read(self.path(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
    }

    fn exists(&self, name: &str) -> bool {
        self.path(name).exists()
    }

    /// Runs `evdevs args…` in the directory.
    fn run(&self, args: &[&str]) -> Output {
        evdevs_in(self.tmp.path(), args)
    }

    /// Runs `evdevs args…`, which must succeed; its stdout.
    fn ok(&self, args: &[&str]) -> String {
        let o = self.run(args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        String::from_utf8(o.stdout).unwrap()
    }

    /// Runs `evdevs args…`, which must fail cleanly (exit 1, or 2 for a bad flag; no signal, no
    /// panic); its stderr.
    fn fails(&self, args: &[&str]) -> String {
        let o = self.run(args);
        let err = stderr(&o);
        assert!(
            matches!(o.status.code(), Some(1 | 2)),
            "{args:?}: {:?}: {err}",
            o.status
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        err
    }
}

/// A bundled model's path, for a study's `topology`.
fn model(name: &str) -> String {
    repo(&format!("models/{name}.ron")).display().to_string()
}

/// A parameter of a study, as RON.
fn param(path: &str, values: &str) -> String {
    format!("(path: {path:?}, values: {values})")
}

/// A study file's text.
fn study(topology: &str, cycles: &[&str], parameters: &[String], sampling: &str) -> String {
    let cycles: Vec<String> = cycles.iter().map(|c| format!("{c:?}")).collect();
    let parameters: String = parameters
        .iter()
        .map(|p| format!("        {p},\n"))
        .collect();
    format!(
        "(\n    topology: {topology:?},\n    cycles: [{}],\n    parameters: [\n{parameters}    ],\n    \
         sampling: {sampling},\n)\n",
        cycles.join(", ")
    )
}

/// A sweep table, read back.
struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    fn read(bytes: &[u8]) -> Table {
        let mut rd = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(bytes);
        let mut records = rd
            .records()
            .map(|r| r.unwrap().iter().map(str::to_owned).collect::<Vec<_>>());
        let header = records.next().expect("a header");
        let rows: Vec<Vec<String>> = records.collect();
        for (i, r) in rows.iter().enumerate() {
            assert_eq!(r.len(), header.len(), "row {i}: {r:?}");
        }
        Table { header, rows }
    }

    fn col(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {:?}", self.header))
    }

    fn column(&self, name: &str) -> Vec<&str> {
        let c = self.col(name);
        self.rows.iter().map(|r| r[c].as_str()).collect()
    }

    /// The point of each row.
    fn points(&self) -> Vec<u64> {
        self.column("point")
            .iter()
            .map(|p| p.parse().unwrap())
            .collect()
    }

    /// No cell is NaN or infinite; every point is an integer; every metric cell of an `ok`
    /// row is a number or empty.
    fn assert_clean(&self) {
        let status = self.col("status");
        for row in &self.rows {
            assert!(row[0].parse::<u64>().is_ok(), "point {:?}", row[0]);
            for (h, cell) in self.header.iter().zip(row) {
                if let Ok(x) = cell.parse::<f64>() {
                    assert!(x.is_finite(), "{h} = {cell} in {row:?}");
                }
            }
            if row[status] == "ok" {
                for (h, cell) in self.header[status + 1..].iter().zip(&row[status + 1..]) {
                    assert!(
                        cell.is_empty() || cell.parse::<f64>().is_ok(),
                        "{h} = {cell:?}"
                    );
                }
            }
        }
    }
}

/// The numeric leaves of a run summary as a sweep's columns name them (objects joined with
/// dots, arrays by index), `wall_s` and `warnings` left out; `null` as `None`.
fn leaves(prefix: &str, v: &Value, out: &mut Vec<(String, Option<f64>)>) {
    let join = |k: &str| {
        if prefix.is_empty() {
            k.to_owned()
        } else {
            format!("{prefix}.{k}")
        }
    };
    match v {
        Value::Number(n) => out.push((prefix.to_owned(), n.as_f64())),
        Value::Null => out.push((prefix.to_owned(), None)),
        Value::Object(o) => {
            for (k, v) in o {
                if !(prefix.is_empty() && (k == "wall_s" || k == "warnings")) {
                    leaves(&join(k), v, out);
                }
            }
        }
        Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                leaves(&join(&i.to_string()), v, out);
            }
        }
        Value::Bool(_) | Value::String(_) => {}
    }
}

/// `a == b`, but for the last bit: serde_json (without its `float_roundtrip` feature) may
/// read a number one unit in the last place off.
fn same_f64(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 2.0 * f64::EPSILON * a.abs().max(b.abs())
}

const BOLT: &str = "bev_bolt.ron";
const SERIES: &str = "series_genset.ron";

/// Copies the Bolt, and the series hybrid with its genset part, into `dir`.
fn copy_models(dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    for (from, to) in [
        ("models/bev_bolt.ron", BOLT),
        ("tests/data/parts/series_genset.ron", SERIES),
        ("tests/data/parts/genset.ron", "genset.ron"),
    ] {
        std::fs::copy(repo(from), dir.join(to)).unwrap();
    }
}

#[path = "cli_sweep/bad_inputs.rs"]
mod bad_inputs;
#[path = "cli_sweep/resume.rs"]
mod resume;
#[path = "cli_sweep/set.rs"]
mod set;
#[path = "cli_sweep/shards.rs"]
mod shards;
#[path = "cli_sweep/table.rs"]
mod table;
