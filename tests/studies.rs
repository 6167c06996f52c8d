//! The studies library (issue 12): study files read into points (grid and Latin hypercube),
//! shards as a partition of the points, a prepared sweep's columns and rows, an interrupted
//! sweep resumed, merged parts, and number cells that read back exactly.
//!
//! `tests/cli_sweep.rs` runs the same through the binary.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use evdevs::studies::output::partial_path;
use evdevs::studies::table;
use evdevs::studies::{
    merge, sweep_to_file, Format, ParamValue, Points, Shard, Study, StudyError, Sweep, SweepOptions,
};
use proptest::prelude::*;

fn parse(text: &str) -> Result<Study, StudyError> {
    Study::parse(text, Path::new("studies/s.ron"))
}

fn num(x: f64) -> ParamValue {
    ParamValue::Number(x)
}

fn ron(s: &str) -> ParamValue {
    ParamValue::Ron(s.into())
}

/// A grid: the mixed-radix product of the values, first parameter slowest; Linspace ends
/// exact, `count: 1` its start; List items as numbers or RON text (trimmed); paths resolved
/// against the study's directory.
#[test]
fn a_grid_is_the_product_of_the_values_in_order() {
    let s = parse(
        r#"(
            topology: "../models/x.ron",
            cycles: ["udds", "c/mine.csv"],
            parameters: [
                (path: "a.x", values: Linspace(start: 0.1, end: 0.7, count: 7)),
                (path: "b.y", values: List([10.0, true, " Some(2.0) "])),
                (path: "c.z", values: Linspace(start: 7.0, end: 9.0, count: 1)),
            ],
        )"#,
    )
    .unwrap();
    assert_eq!(s.topology, Path::new("studies/../models/x.ron"));
    assert_eq!(s.cycles, ["udds", "c/mine.csv"]);
    assert_eq!(s.len(), 21);
    let list = [num(10.0), ron("true"), ron("Some(2.0)")];
    for i in 0..21u64 {
        let p = s.points.point(i);
        assert_eq!(
            p[1..],
            [list[(i % 3) as usize].clone(), num(7.0)],
            "point {i}"
        );
        let ParamValue::Number(x) = p[0] else {
            panic!("point {i}: {p:?}")
        };
        let expected = 0.1 + 0.1 * (i / 3) as f64;
        match i / 3 {
            // The ends exactly.
            0 => assert_eq!(x, 0.1),
            6 => assert_eq!(x, 0.7),
            _ => assert!((x - expected).abs() < 1e-15, "point {i}: {x}"),
        }
    }
    assert!(s.parameters[0].numeric() && !s.parameters[1].numeric());
    let cells: Vec<String> = list.iter().map(ParamValue::cell).collect();
    assert_eq!(cells, ["10", "true", "Some(2.0)"]);
    // Without parameters: one point.
    let one = parse(r#"(topology: "x.ron", cycles: ["udds"])"#).unwrap();
    assert_eq!((one.len(), one.points.point(0)), (1, vec![]));
}

/// The JSON form of a study (the Python package's `sweep(dict)`) reads to the same study as
/// its RON form; its errors name the path and the position, without serde_json's own.
#[test]
fn a_json_study_is_the_ron_study() {
    let ron_text = r#"(
        topology: "../models/x.ron",
        cycles: ["udds", "hwfet"],
        parameters: [
            (path: "a.x", values: Linspace(start: 0.1, end: 0.7, count: 7)),
            (path: "b.y", values: List([10.0, true, "Some(2.0)"])),
        ],
        sampling: Grid,
        metrics: [Perf, Summary],
    )"#;
    let json_text = r#"{
        "topology": "../models/x.ron",
        "cycles": ["udds", "hwfet"],
        "parameters": [
            {"path": "a.x", "values": {"Linspace": {"start": 0.1, "end": 0.7, "count": 7}}},
            {"path": "b.y", "values": {"List": [10.0, true, "Some(2.0)"]}}
        ],
        "sampling": "Grid",
        "metrics": ["Perf", "Summary"]
    }"#;
    let a = parse(ron_text).unwrap();
    let b = Study::parse_json(json_text, Path::new("studies/s.ron")).unwrap();
    assert_eq!((a.len(), b.len()), (21, 21));
    assert_eq!(
        (a.topology, a.cycles, a.parameters),
        (b.topology, b.cycles, b.parameters)
    );
    assert_eq!((a.metrics, a.sampling), (b.metrics, b.sampling));
    let lhs = Study::parse_json(
        r#"{"topology": "x.ron", "cycles": ["udds"],
            "parameters": [{"path": "a.x", "values": {"Range": {"min": 1, "max": 2}}}],
            "sampling": {"LatinHypercube": {"points": 5, "seed": 3}}}"#,
        Path::new("d/<dict>"),
    )
    .unwrap();
    assert_eq!(lhs.len(), 5);
    let err = Study::parse_json(
        "{\n  \"topology\": \"x.ron\",\n  \"cycle\": []\n}",
        Path::new("d/<dict>"),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.starts_with("d/<dict>:3:9: unknown field `cycle`"),
        "{err}"
    );
    assert!(!err.contains(" at line "), "{err}");
    // Regression: a Linspace whose step overflows is refused, not run with infinite values.
    let err = parse(
        r#"(topology: "x.ron", cycles: ["udds"], parameters: [
            (path: "a.x", values: Linspace(start: -1e308, end: 1e308, count: 3))])"#,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("spans more than the largest number"), "{err}");
    let err = Study::parse_json(
        r#"{"topology": "x.ron", "cycles": ["udds"],
            "parameters": [{"path": "a.x", "values": {"Linspce": {"start": 1}}}]}"#,
        Path::new("d/<dict>"),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains(":2:") && err.contains("parameters[0].values: unknown variant `Linspce`"),
        "{err}"
    );
}

/// Latin-hypercube values of `s`, parameter by parameter.
fn lhs_values(s: &Study) -> Vec<Vec<f64>> {
    match &s.points {
        Points::Lhs(v) => v.clone(),
        Points::Grid(_) => panic!("not a Latin hypercube"),
    }
}

fn lhs_study(points: u64, seed: u64, ranges: &[(f64, f64)]) -> Study {
    let params: String = ranges
        .iter()
        .enumerate()
        .map(|(j, (a, b))| format!("(path: \"p{j}.x\", values: Range(min: {a:?}, max: {b:?})),"))
        .collect();
    let text = format!(
        "(topology: \"x.ron\", cycles: [\"udds\"], parameters: [{params}], \
         sampling: LatinHypercube(points: {points}, seed: {seed}))"
    );
    parse(&text).unwrap()
}

/// Whether each value is in its own of `values.len()` equal strata of `[min, max]`.
fn one_per_stratum(values: &[f64], min: f64, max: f64) -> bool {
    let n = values.len();
    let mut seen = vec![false; n];
    values.iter().all(|&x| {
        let k = (((x - min) / (max - min) * n as f64).floor() as usize).min(n - 1);
        (min..=max).contains(&x) && !std::mem::replace(&mut seen[k], true)
    })
}

/// A Latin hypercube read from a study file: one point per stratum of every range, the same
/// points for the same seed, others for another; a range of one value gives it everywhere.
#[test]
fn a_latin_hypercube_is_stratified_and_seeded() {
    let ranges = [(1400.0, 2000.0), (0.2, 0.35), (-5.0, 5.0)];
    let s = lhs_study(64, 11, &ranges);
    assert_eq!(s.len(), 64);
    let v = lhs_values(&s);
    for (j, &(a, b)) in ranges.iter().enumerate() {
        assert!(one_per_stratum(&v[j], a, b), "parameter {j}: {:?}", v[j]);
    }
    assert_eq!(
        s.points.point(5),
        v.iter().map(|p| num(p[5])).collect::<Vec<_>>()
    );
    assert_eq!(lhs_values(&lhs_study(64, 11, &ranges)), v);
    let other = lhs_values(&lhs_study(64, 12, &ranges));
    for j in 0..3 {
        assert_ne!(
            other[j], v[j],
            "parameter {j}: seed 12 draws seed 11's values"
        );
    }
    let flat = lhs_values(&lhs_study(5, 1, &[(3.0, 3.0), (0.0, 1.0)]));
    assert_eq!(flat[0], [3.0; 5]);
    let single = lhs_values(&lhs_study(1, 1, &[(0.0, 1.0)]));
    assert!(single[0].len() == 1 && (0.0..=1.0).contains(&single[0][0]));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Any size, seed and range: one point per stratum.
    #[test]
    fn any_latin_hypercube_is_stratified(
        n in 1u64..300, seed in any::<u64>(), min in -1e3f64..1e3, width in 1.0f64..1e4,
    ) {
        let v = lhs_values(&lhs_study(n, seed, &[(min, min + width), (0.0, 1.0)]));
        prop_assert!(one_per_stratum(&v[0], min, min + width));
        prop_assert!(one_per_stratum(&v[1], 0.0, 1.0));
    }

    /// A number cell reads back as the same `f64`, with `str::parse` (the table's readers) and
    /// as RON (a parameter's cell is the override's value).
    #[test]
    fn number_cells_read_back_exactly(x in any::<f64>().prop_filter("finite", |x| x.is_finite())) {
        let cell = table::number(x);
        prop_assert_eq!(cell.parse::<f64>().ok(), Some(x), "{}", cell);
        prop_assert_eq!(ron::from_str::<f64>(&cell).ok(), Some(x), "{}", cell);
    }
}

/// Errors of a study file carry the file and, where the text has one, the line and column.
#[test]
fn study_errors_name_the_file_and_the_position() {
    let e =
        parse("(\n  topology: \"x.ron\",\n  cycles: [\"udds\"]\n  parameters: [],\n)").unwrap_err();
    match &e {
        StudyError::Syntax { line, col, .. } => assert_eq!((*line, *col), (4, 3), "{e}"),
        _ => panic!("{e:?}"),
    }
    assert!(e.to_string().starts_with("studies/s.ron:4:3: "), "{e}");
    let text = "(topology: \"x.ron\", cycles: [\"udds\"], parameters: [\n\
                (path: \"a.x\", values: List([1.0])),\n\
                (path: \"b.y\", values: List([])),\n])";
    let e = parse(text).unwrap_err();
    match &e {
        StudyError::Invalid {
            line_col, message, ..
        } => {
            assert_eq!(*line_col, Some((3, 8)), "{e}");
            assert!(
                message.contains("\"b.y\"") && message.contains("List is empty"),
                "{e}"
            );
        }
        _ => panic!("{e:?}"),
    }
    for (text, words) in [
        (r#"(topology: "x.ron", cycles: [])"#, "`cycles` is empty"),
        (
            r#"(topology: "x.ron", cycles: ["udds", "udds"])"#,
            "listed twice",
        ),
        (
            r#"(topology: "x.ron", cycles: ["udds"], parameters: [(path: "a.x", values: Range(min: 0.0, max: 1.0))])"#,
            "a Grid needs Linspace or List values",
        ),
        (
            r#"(topology: "x.ron", cycles: ["udds"], parameters: [(path: "a.x", values: List([1.0]))], sampling: LatinHypercube(points: 2, seed: 0))"#,
            "LatinHypercube samples Range",
        ),
        (
            r#"(topology: "x.ron", cycles: ["udds"], parameters: [(path: "a.x", values: Linspace(start: 0.0, end: 1.0, count: 40000)), (path: "b.y", values: Linspace(start: 0.0, end: 1.0, count: 40000))])"#,
            "more than the 1000000000",
        ),
    ] {
        let e = parse(text).unwrap_err();
        assert!(matches!(e, StudyError::Invalid { .. }), "{e:?}");
        assert!(e.to_string().contains(words), "{text}: {e}");
    }
}

/// `--shard I/N`: the shards' points partition `0..n`, each ascending and ≡ I−1 (mod N).
#[test]
fn shards_partition_the_points() {
    for n in 0..40u64 {
        for count in 1..9u64 {
            let mut all = Vec::new();
            for index in 1..=count {
                let s = Shard { index, count };
                let pts: Vec<u64> = (0..s.len(n)).map(|k| s.point(k, n).unwrap()).collect();
                assert_eq!(s.point(s.len(n), n), None, "{s:?} of {n}");
                assert_eq!(s.is_empty(n), pts.is_empty());
                assert!(pts.iter().all(|p| p % count == index - 1), "{s:?}: {pts:?}");
                assert!(pts.windows(2).all(|w| w[0] < w[1]));
                all.extend(pts);
            }
            all.sort_unstable();
            assert_eq!(all, (0..n).collect::<Vec<_>>(), "{count} shards of {n}");
        }
    }
    // No overflow at the ends of u64.
    let big = Shard {
        index: u64::MAX,
        count: u64::MAX,
    };
    assert_eq!(big.point(0, u64::MAX), Some(u64::MAX - 1));
    assert_eq!(big.point(1, u64::MAX), None);
    assert_eq!((big.len(u64::MAX), big.len(5)), (1, 0));
    assert_eq!(Shard::parse("2/8"), Ok(Shard { index: 2, count: 8 }));
    for bad in [
        "0/3", "4/3", "1/0", "", "/", "3", "a/b", "1/2/3", "-1/3", "1.5/3",
    ] {
        let e = Shard::parse(bad).unwrap_err();
        assert!(e.contains("I/N"), "{bad}: {e}");
    }
}

/// A temporary directory with a 60-second cycle (`a60.csv`) and a study file written in it;
/// the study names the cycle by its absolute path (see `cycles_are_relative_to_the_study`).
struct Fixture {
    dir: tempfile::TempDir,
}

impl Fixture {
    fn new() -> Fixture {
        let dir = tempfile::tempdir().unwrap();
        let udds = std::fs::read_to_string(root().join("models/cycles/udds.csv")).unwrap();
        let head: String = udds.lines().take(62).map(|l| l.to_owned() + "\n").collect();
        std::fs::write(dir.path().join("a60.csv"), head).unwrap();
        Fixture { dir }
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// The cycle's name in the studies: its absolute path.
    fn a60(&self) -> String {
        self.path("a60.csv").display().to_string()
    }

    /// A Bolt study on `a60.csv` (and `udds` if `both`) with `parameters` (RON list items).
    fn sweep(&self, name: &str, parameters: &str, both: bool) -> Result<Sweep, StudyError> {
        let bolt = root().join("models/bev_bolt.ron");
        let a60 = self.a60();
        let cycles = if both {
            format!("{a60:?}, \"udds\"")
        } else {
            format!("{a60:?}")
        };
        let text = format!(
            "(\n    topology: {:?},\n    cycles: [{cycles}],\n    parameters: [\n        \
             {parameters}\n    ],\n)\n",
            bolt.display().to_string()
        );
        let p = self.path(name);
        std::fs::write(&p, text).unwrap();
        Sweep::prepare(Study::load(&p)?)
    }
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A prepared sweep: its header, its inputs, rows of an ok point and of failing points (the
/// error as status, empty metrics), one row per cycle in order.
#[test]
fn a_sweep_knows_its_columns_and_runs_a_point_per_row() {
    let f = Fixture::new();
    let s = f
        .sweep(
            "s.ron",
            r#"(path: "wheels.road_load.mass_kg", values: List([1500.0, -1.0, "Some(3)"])),"#,
            true,
        )
        .unwrap();
    assert_eq!(s.parameters, ["wheels.road_load.mass_kg"]);
    for key in [
        "battery_wh_per_km",
        "energy_kwh.aero",
        "packs.0.soc_final",
        "soc_final",
    ] {
        assert!(
            s.metrics.iter().any(|m| m == key),
            "no {key} in {:?}",
            s.metrics
        );
    }
    assert!(!s
        .metrics
        .iter()
        .any(|m| m == "wall_s" || m.starts_with("warnings")));
    assert_eq!(s.header(), table::header(&s.parameters, &s.metrics));
    assert_eq!(
        s.header()[..4],
        ["point", "cycle", "wheels.road_load.mass_kg", "status"]
    );
    let inputs = s.inputs();
    for p in [
        f.path("s.ron"),
        root().join("models/bev_bolt.ron"),
        f.path("a60.csv"),
    ] {
        assert!(inputs.contains(&p), "{} not in {inputs:?}", p.display());
    }
    let ok = s.run_point(0);
    let cycles: Vec<&str> = ok.iter().map(|r| r.cycle.as_str()).collect();
    assert_eq!(cycles, [f.a60().as_str(), "udds"]);
    for r in &ok {
        assert_eq!(
            (r.point, r.params.as_slice(), r.status.as_str()),
            (0, &["1500".to_owned()][..], "ok")
        );
        assert_eq!(r.metrics.len(), s.metrics.len());
        assert!(
            r.metrics
                .iter()
                .all(|c| c.parse::<f64>().is_ok_and(f64::is_finite)),
            "{r:?}"
        );
    }
    for (i, why) in [(1, "must be finite and > 0"), (2, "Expected float")] {
        for r in s.run_point(i) {
            assert_eq!(r.params, [s.param_cells(i)[0].clone()]);
            assert!(r.status.contains(why), "point {i}: {}", r.status);
            assert!(
                r.metrics.iter().all(String::is_empty),
                "point {i}: {:?}",
                r.metrics
            );
        }
    }
}

/// Preparing a sweep refuses an unknown parameter path at its line, an unknown cycle, a
/// missing topology.
#[test]
fn preparing_refuses_what_the_topology_or_the_cycles_do_not_have() {
    let f = Fixture::new();
    let e = f
        .sweep(
            "s.ron",
            r#"(path: "wheels.road_load.mas", values: List([1.0])),"#,
            false,
        )
        .err()
        .unwrap();
    match &e {
        StudyError::Invalid {
            line_col, message, ..
        } => {
            assert_eq!(*line_col, Some((5, 16)), "{e}");
            assert!(message.contains("did you mean \"mass_kg\""), "{e}");
        }
        _ => panic!("{e:?}"),
    }
    let p = f.path("c.ron");
    std::fs::write(&p, r#"(topology: "../nowhere.ron", cycles: ["udds"])"#).unwrap();
    let e = Sweep::prepare(Study::load(&p).unwrap()).err().unwrap();
    assert!(matches!(e, StudyError::Topology(_)), "{e:?}");
    let bolt = root().join("models/bev_bolt.ron");
    std::fs::write(
        &p,
        format!(
            "(topology: {:?}, cycles: [\"udsd\"])",
            bolt.display().to_string()
        ),
    )
    .unwrap();
    let e = Sweep::prepare(Study::load(&p).unwrap()).err().unwrap();
    assert!(
        matches!(&e, StudyError::Cycle { name, .. } if name == "udsd"),
        "{e:?}"
    );
}

/// A cycle path in a study is relative to the study file (as its topology is), not to the
/// working directory.
#[test]
fn cycles_are_relative_to_the_study() {
    let f = Fixture::new();
    let p = f.path("s.ron");
    let bolt = root().join("models/bev_bolt.ron");
    std::fs::write(
        &p,
        format!(
            "(topology: {:?}, cycles: [\"a60.csv\"])",
            bolt.display().to_string()
        ),
    )
    .unwrap();
    let s = Sweep::prepare(Study::load(&p).unwrap()).unwrap_or_else(|e| panic!("{e}"));
    assert!(s.inputs().contains(&f.path("a60.csv")), "{:?}", s.inputs());
}

/// An unknown path should be refused whatever point 0's value is: a value that is not RON
/// (`"(("`) hides it, and every point becomes an error row.
#[test]
fn an_unknown_path_is_refused_whatever_the_first_value() {
    let f = Fixture::new();
    let e = f
        .sweep(
            "s.ron",
            r#"(path: "wheels.road_load.mas", values: List(["((", 1.0])),"#,
            false,
        )
        .err();
    assert!(matches!(e, Some(StudyError::Invalid { .. })), "{e:?}");
}

const THIRTY: &str = r#"(path: "wheels.road_load.mass_kg", values: Linspace(start: 1400.0, end: 2000.0, count: 30)),"#;

fn options(jobs: usize, shard: Shard, resume: bool) -> SweepOptions {
    SweepOptions {
        jobs,
        shard,
        resume,
        format: Format::Csv,
    }
}

/// Runs `s` into `out` until `k` points are done: the `Interrupted` error's count of points.
fn interrupted(s: &Sweep, out: &Path, opts: &SweepOptions, k: u64) -> u64 {
    let done = AtomicU64::new(0);
    let e = sweep_to_file(
        s,
        out,
        opts,
        &|p| done.store(p.done, Ordering::SeqCst),
        &|| done.load(Ordering::SeqCst) >= k,
    )
    .unwrap_err();
    match e {
        StudyError::Interrupted {
            done,
            total,
            partial,
        } => {
            assert_eq!(total, opts.shard.len(s.study.len()));
            assert_eq!(partial, partial_path(out));
            assert!(!out.exists(), "the table exists after an interruption");
            done
        }
        e => panic!("{e:?}"),
    }
}

/// Stopped by its cancel flag after k points (1 and 2 threads, all points and a shard), a
/// sweep keeps the finished points in `<out>.partial`; resumed, it writes the table of an
/// uninterrupted sweep and says how many points it found done.
#[test]
fn an_interrupted_sweep_resumes_to_the_uninterrupted_table() {
    let f = Fixture::new();
    let s = f.sweep("s.ron", THIRTY, true).unwrap();
    for (jobs, shard, k) in [
        (1, Shard::ALL, 7),
        (2, Shard::ALL, 3),
        (1, Shard { index: 2, count: 3 }, 4),
    ] {
        let full = f.path("full.csv");
        let all =
            sweep_to_file(&s, &full, &options(jobs, shard, false), &|_| {}, &|| false).unwrap();
        assert_eq!(
            (all.points, all.resumed, all.rows),
            (shard.len(30), 0, 2 * shard.len(30))
        );
        let out = f.path("out.csv");
        let done = interrupted(&s, &out, &options(jobs, shard, false), k);
        assert!(done < shard.len(30), "{done} points done");
        if jobs == 1 {
            assert_eq!(done, k);
        } else if done == 0 {
            // Possible with two threads (the other one did the k points); the resume of an
            // empty partial is a_sweep_interrupted_before_its_first_point_resumes.
            std::fs::remove_file(partial_path(&out)).unwrap();
            continue;
        }
        let resumed =
            sweep_to_file(&s, &out, &options(jobs, shard, true), &|_| {}, &|| false).unwrap();
        assert_eq!(resumed.resumed, done);
        assert_eq!((resumed.points, resumed.rows), (all.points, all.rows));
        assert!(
            std::fs::read(&out).unwrap() == std::fs::read(&full).unwrap(),
            "{jobs} {shard:?}"
        );
        assert!(!partial_path(&out).exists());
        std::fs::remove_file(&out).unwrap();
    }
}

/// Stopped before its first point, a sweep leaves the header alone in `<out>.partial`;
/// resumed, it should write the uninterrupted table.
#[test]
fn a_sweep_interrupted_before_its_first_point_resumes() {
    let f = Fixture::new();
    let s = f.sweep("s.ron", THIRTY, false).unwrap();
    let full = f.path("full.csv");
    sweep_to_file(&s, &full, &options(1, Shard::ALL, false), &|_| {}, &|| {
        false
    })
    .unwrap();
    let out = f.path("out.csv");
    assert_eq!(interrupted(&s, &out, &options(1, Shard::ALL, false), 0), 0);
    sweep_to_file(&s, &out, &options(1, Shard::ALL, true), &|_| {}, &|| false).unwrap();
    assert!(std::fs::read(&out).unwrap() == std::fs::read(&full).unwrap());
}

/// Progress counts the points up to the shard's total; the outcome counts rows and the rows
/// not `ok`.
#[test]
fn progress_and_outcome_count_points_and_rows() {
    let f = Fixture::new();
    let s = f
        .sweep(
            "s.ron",
            r#"(path: "wheels.road_load.mass_kg", values: List([1500.0, -1.0, 1600.0, "x"])),"#,
            true,
        )
        .unwrap();
    let seen = std::sync::Mutex::new(Vec::new());
    let o = sweep_to_file(
        &s,
        &f.path("t.csv"),
        &options(2, Shard::ALL, false),
        &|p| seen.lock().unwrap().push((p.done, p.total)),
        &|| false,
    )
    .unwrap();
    assert_eq!((o.points, o.resumed, o.rows, o.not_ok), (4, 0, 8, 4));
    let mut seen = seen.into_inner().unwrap();
    assert!(seen.iter().all(|&(_, t)| t == 4));
    seen.sort_unstable();
    assert_eq!(
        seen.iter().map(|p| p.0).collect::<Vec<_>>(),
        [0, 1, 2, 3, 4]
    );
}

/// Merged, the parts of every shard give the unsharded table and count its points and rows;
/// a part left out is an error naming the missing points; no parts, an error.
#[test]
fn merged_parts_give_the_unsharded_table() {
    let f = Fixture::new();
    let s = f.sweep("s.ron", THIRTY, true).unwrap();
    let full = f.path("full.csv");
    sweep_to_file(&s, &full, &options(2, Shard::ALL, false), &|_| {}, &|| {
        false
    })
    .unwrap();
    let parts: Vec<PathBuf> = (1..=4)
        .map(|index| {
            let p = f.path(&format!("p{index}.csv"));
            let shard = Shard { index, count: 4 };
            sweep_to_file(&s, &p, &options(1, shard, false), &|_| {}, &|| false).unwrap();
            p
        })
        .rev()
        .collect();
    let out = f.path("merged.csv");
    for study in [None, Some(&s)] {
        let m = merge(&parts, &out, Format::Csv, study).unwrap();
        assert_eq!((m.points, m.rows), (30, 60));
        assert!(std::fs::read(&out).unwrap() == std::fs::read(&full).unwrap());
        std::fs::remove_file(&out).unwrap();
    }
    let e = merge(&parts[1..], &out, Format::Csv, Some(&s)).unwrap_err();
    // parts[0] is shard 4/4: points 3, 7, …, 27.
    assert!(
        matches!(&e, StudyError::Merge(m) if m.starts_with("7 points missing: 3, 7, 11")),
        "{e}"
    );
    assert!(!out.exists());
    assert!(matches!(
        merge(&[], &out, Format::Csv, None),
        Err(StudyError::Merge(_))
    ));
}
