//! End-to-end tests of `evdevs optimum` (the DP optimum, its replay, comparisons, trajectory
//! and plot) and `evdevs tune-ecms`: the real binary, its stdout, stderr, exit status and
//! output files, and the trajectory played back by `evdevs run` with a `Replay` strategy.

use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::OnceLock;

use evdevs::cycle::DriveCycle;
use serde_json::Value;

#[path = "regressions/support.rs"]
mod support;
use support::*;

/// The trajectory CSV's header (`evdevs optimum --out`).
const HEADER: &str = "time_s,speed_mps,demand_w,soc,engine_w,motor_w,brake_w,battery_w,fuel_w";

fn model(name: &str) -> String {
    repo(&format!("models/{name}.ron")).display().to_string()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The command failed cleanly: a non-zero exit (not a signal), a message on stderr that
/// mentions each of `about`, no panic.
fn assert_clean_failure(what: &str, out: &Output, about: &[&str]) {
    let err = stderr(out);
    assert!(!out.status.success(), "{what}: should fail; stderr: {err}");
    assert!(out.status.code().is_some(), "{what}: killed by a signal");
    assert!(!err.contains("panicked"), "{what}: panic: {err}");
    assert!(!err.trim().is_empty(), "{what}: no message");
    for a in about {
        assert!(
            err.contains(a),
            "{what}: stderr should mention {a:?}: {err}"
        );
    }
}

/// What `evdevs optimum models/hev_prius.ron --cycle udds --soc-points 101 --controls 21
/// --json --out traj.csv --plot soc.svg --compare models/hev_prius.ron` printed and wrote
/// (run once per test binary: the trajectory is replayed by another test).
struct Full {
    out: Output,
    csv: Option<String>,
    svg: Option<String>,
}

fn full() -> &'static Full {
    static FULL: OnceLock<Full> = OnceLock::new();
    FULL.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let (csv, svg) = (dir.path().join("traj.csv"), dir.path().join("soc.svg"));
        let out = evdevs(&[
            "optimum",
            &model("hev_prius"),
            "--cycle",
            "udds",
            "--soc-points",
            "101",
            "--controls",
            "21",
            "--json",
            "--out",
            s(&csv),
            "--plot",
            s(&svg),
            "--compare",
            &model("hev_prius"),
        ]);
        Full {
            csv: std::fs::read_to_string(&csv).ok(),
            svg: std::fs::read_to_string(&svg).ok(),
            out,
        }
    })
}

fn full_json() -> Value {
    let f = full();
    assert!(f.out.status.success(), "{}", stderr(&f.out));
    serde_json::from_slice(&f.out.stdout).expect("stdout is one JSON object")
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is a number: {v}"))
}

#[test]
fn optimum_json_trajectory_and_plot() {
    let f = full();
    assert!(f.out.status.success(), "{}", stderr(&f.out));
    assert!(!stderr(&f.out).contains("panicked"));
    let v = full_json();
    for key in [
        "fuel_l_per_100km",
        "fuel_kg",
        "soc_initial",
        "soc_final",
        "soc_points",
        "controls",
        "seconds",
        "replayed_fuel_l_per_100km",
        "replayed_soc_final",
        "compare",
    ] {
        assert!(v.get(key).is_some(), "the JSON lacks {key}: {v}");
    }
    let fuel = num(&v, "fuel_l_per_100km");
    assert!(fuel > 0.0 && fuel < 20.0, "{fuel}");
    assert!(num(&v, "fuel_kg") > 0.0);
    assert_eq!(num(&v, "soc_initial"), 0.6);
    let soc_points = v["soc_points"].as_u64().unwrap();
    assert!(soc_points == 101 || soc_points == 100, "{soc_points}");
    assert_eq!(v["controls"].as_u64(), Some(21));
    assert!(num(&v, "seconds") >= 0.0);
    let replayed = num(&v, "replayed_fuel_l_per_100km");
    assert!(
        (replayed / fuel - 1.0).abs() <= 0.02,
        "replay {replayed} vs DP {fuel} L/100km"
    );
    assert!((num(&v, "replayed_soc_final") - num(&v, "soc_final")).abs() <= 0.01);
    let cmp = v["compare"].as_array().expect("compare is an array");
    assert_eq!(cmp.len(), 1, "{v}");
    let rule = num(&cmp[0], "fuel_l_per_100km");
    let excess = num(&cmp[0], "excess_pct");
    assert!(excess >= -2.0, "hev_prius beats the DP optimum: {excess} %");
    assert!(
        (excess - (rule / fuel - 1.0) * 100.0).abs() <= 1e-6,
        "excess {excess} % of {rule} over {fuel}"
    );

    let udds = DriveCycle::bundled("udds").unwrap();
    let csv = f.csv.as_ref().expect("--out written");
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(HEADER));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            let r: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            assert_eq!(r.len(), 9, "{l}");
            r
        })
        .collect();
    assert_eq!(rows.len(), udds.num_points(), "one row per cycle point");
    for (r, t) in rows.iter().zip(udds.time_s()) {
        assert_eq!(r[0], *t, "{r:?}");
        assert!(r.iter().all(|x| x.is_finite()), "{r:?}");
    }
    let last = rows.last().unwrap();
    assert_eq!(last[0], udds.duration_s());
    assert!((last[3] - num(&v, "soc_final")).abs() <= 1e-6, "{last:?}");

    let svg = f.svg.as_ref().expect("--plot written");
    assert!(
        svg.trim_start().starts_with("<svg"),
        "{}",
        &svg[..80.min(svg.len())]
    );
    assert!(svg.trim_end().ends_with("</svg>"));
}

#[test]
fn optimum_human_output_names_the_optimum_the_replay_and_the_comparison() {
    let out = evdevs(&[
        "optimum",
        &model("hev_prius"),
        "--cycle",
        "udds",
        "--soc-points",
        "101",
        "--controls",
        "21",
        "--compare",
        &model("hev_prius_ecms"),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    for want in ["DP optimum", "replayed", "hev_prius_ecms.ron", "L/100km"] {
        assert!(
            text.contains(want),
            "stdout should mention {want:?}: {text}"
        );
    }
    assert!(
        serde_json::from_str::<Value>(&text).is_err(),
        "not JSON: {text}"
    );
}

#[test]
fn optimum_failures_are_clean_and_write_nothing() {
    let (prius, bev) = (model("hev_prius"), model("bev_bolt"));
    let missing = repo("models/no_such_model.ron").display().to_string();
    let grid = ["--soc-points", "51", "--controls", "11"];
    let cases: [(&str, Vec<&str>, &[&str]); 6] = [
        (
            "a BEV",
            [&[bev.as_str(), "--cycle", "udds"][..], &grid].concat(),
            &["bev_bolt", "hybrid"],
        ),
        (
            "--soc-points 1",
            vec![
                &prius,
                "--cycle",
                "udds",
                "--soc-points",
                "1",
                "--controls",
                "11",
            ],
            &["soc", "points", "1"],
        ),
        (
            "--controls 0",
            vec![
                &prius,
                "--cycle",
                "udds",
                "--soc-points",
                "51",
                "--controls",
                "0",
            ],
            &["controls"],
        ),
        (
            "a missing topology",
            [&[missing.as_str(), "--cycle", "udds"][..], &grid].concat(),
            &["no_such_model.ron"],
        ),
        (
            "an unknown cycle",
            [&[prius.as_str(), "--cycle", "nosuchcycle"][..], &grid].concat(),
            &["nosuchcycle"],
        ),
        (
            "a missing --compare topology",
            [
                &[prius.as_str(), "--cycle", "udds", "--compare", &missing][..],
                &grid,
            ]
            .concat(),
            &["no_such_model.ron"],
        ),
    ];
    for (what, args, about) in cases {
        let dir = tempfile::tempdir().unwrap();
        let (csv, svg) = (dir.path().join("traj.csv"), dir.path().join("soc.svg"));
        let mut all = vec!["optimum"];
        all.extend(args);
        all.extend(["--out", s(&csv), "--plot", s(&svg)]);
        let out = evdevs(&all);
        assert_clean_failure(what, &out, about);
        assert!(!csv.exists(), "{what}: wrote the trajectory");
        assert!(!svg.exists(), "{what}: wrote the plot");
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert!(left.is_empty(), "{what}: left files {left:?}");
    }
}

#[test]
fn optimum_refuses_to_overwrite_its_topology() {
    let dir = tempfile::tempdir().unwrap();
    let topo = dir.path().join("prius.ron");
    std::fs::copy(repo("models/hev_prius.ron"), &topo).unwrap();
    let before = std::fs::read(&topo).unwrap();
    let svg = dir.path().join("soc.svg");
    let csv = dir.path().join("traj.csv");
    let cases: [(&str, &[&str], &str); 3] = [
        (
            "--out is the topology",
            &["--out", s(&topo), "--plot", s(&svg)],
            "--out",
        ),
        (
            "--out is the topology, spelt relative to the working directory",
            &["--out", "./prius.ron", "--plot", s(&svg)],
            "--out",
        ),
        (
            "--plot is the topology",
            &["--out", s(&csv), "--plot", s(&topo)],
            "--plot",
        ),
    ];
    for (what, outputs, flag) in cases {
        let mut args = vec![
            "optimum",
            s(&topo),
            "--cycle",
            "udds",
            "--soc-points",
            "101",
            "--controls",
            "21",
        ];
        args.extend_from_slice(outputs);
        let out = evdevs_in(dir.path(), &args);
        assert_clean_failure(what, &out, &[flag, "prius.ron"]);
        assert_eq!(
            std::fs::read(&topo).unwrap(),
            before,
            "{what}: the topology was changed"
        );
        assert!(!svg.exists() && !csv.exists(), "{what}: wrote an output");
        let names: Vec<PathBuf> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        assert_eq!(names, vec![topo.clone()], "{what}: left files");
    }
}

// (The slowest test, 22 runs: its name sorts first, so it starts first.)
#[test]
fn ecms_tuning_balances_the_series_hybrid_and_refuses_a_bev() {
    let out = evdevs(&[
        "tune-ecms",
        &model("series_hybrid"),
        "--cycle",
        "hwfet",
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["balanced"].as_bool(), Some(true), "{v}");
    let s = num(&v, "equivalence");
    assert!(s > 1.0 && s < 5.0, "equivalence {s}: {v}");
    assert!(num(&v, "fuel_l_per_100km") > 0.0, "{v}");
    assert!(
        num(&v, "battery_to_fuel").abs() <= evdevs::run::SOC_BALANCE_TOL,
        "{v}"
    );

    let out = evdevs(&["tune-ecms", &model("bev_bolt"), "--cycle", "udds"]);
    assert_clean_failure("tune-ecms on a BEV", &out, &["bev_bolt"]);
}

#[test]
fn run_replays_the_optimum_written_by_optimum() {
    let v = full_json();
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("traj.csv");
    std::fs::write(&csv, full().csv.as_ref().expect("--out written")).unwrap();
    let abs = std::path::absolute(&csv).unwrap();
    let summary = dir.path().join("summary.json");
    let set = format!("controller.strategy=Replay(file: \"{}\")", abs.display());
    let out = evdevs(&[
        "run",
        &model("hev_prius"),
        "--cycle",
        "udds",
        "--set",
        &set,
        "--summary",
        s(&summary),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    let (got, want) = (num(&r, "fuel_l_per_100km"), num(&v, "fuel_l_per_100km"));
    assert!(
        (got / want - 1.0).abs() <= 0.02,
        "the replay burns {got} L/100km, the optimum {want}"
    );
    let soc = num(&r, "soc_final");
    assert!(
        (soc - num(&v, "soc_final")).abs() <= 0.01,
        "final SOC {soc}: {v}"
    );
}

#[test]
fn pareto_keeps_the_non_dominated_rows_of_a_table() {
    let dir = tempfile::tempdir().unwrap();
    let table = dir.path().join("t.csv");
    std::fs::write(
        &table,
        "point,cycle,status,fuel,t60\n0,udds,ok,5,9\n1,udds,ok,4,10\n2,udds,ok,4.5,10.5\n3,udds,failed,1,1\n",
    )
    .unwrap();
    let front = dir.path().join("front.csv");
    let t = table.to_str().unwrap();
    let out = evdevs(&[
        "pareto",
        t,
        "--minimize",
        "fuel",
        "--minimize",
        "t60",
        "--out",
        front.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&front).unwrap();
    assert_eq!(
        text,
        "point,cycle,status,fuel,t60\n0,udds,ok,5,9\n1,udds,ok,4,10\n"
    );
    // A misspelt column: an error naming the file and the column, nothing written.
    let bad = dir.path().join("bad.csv");
    let out = evdevs(&[
        "pareto",
        t,
        "--minimize",
        "fule",
        "--out",
        bad.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("t.csv") && err.contains("did you mean fuel"),
        "{err}"
    );
    assert!(!bad.exists());
}
