//! Bad study files and flags, outputs onto inputs, studies too large.

use super::*;

/// A study refused: its topology (`bolt` for the bundled Bolt), cycles, parameters (path,
/// values), sampling, and what the error must say.
type BadStudy = (
    &'static str,
    &'static [&'static str],
    &'static [(&'static str, &'static str)],
    &'static str,
    &'static [&'static str],
);

const MASS: &str = "wheels.road_load.mass_kg";
const LIN: &str = "Linspace(start: 1400.0, end: 2000.0, count: 3)";
const LHS: &str = "LatinHypercube(points: 3, seed: 1)";

const BAD_STUDIES: &[BadStudy] = &[
    (
        "bolt",
        &["a60.csv"],
        &[(MASS, LIN), ("wheels.road_load.mas", "List([1.0])")],
        "Grid",
        &[
            "bad.ron:6:16:",
            "did you mean \"mass_kg\"",
            "its fields are \"mass_kg\"",
        ],
    ),
    (
        SERIES,
        &["a60.csv"],
        &[("genset.engien.max_power_w", "List([1.0])")],
        "Grid",
        &[
            "bad.ron:5:16:",
            "no component \"engien\" in \"genset\"",
            "did you mean \"engine\"",
        ],
    ),
    (
        "bolt",
        &["a60.csv"],
        &[(MASS, "Range(min: 1.0, max: 2.0)")],
        "Grid",
        &[
            "bad.ron",
            "has a Range: a Grid needs Linspace or List values",
        ],
    ),
    (
        "bolt",
        &["a60.csv"],
        &[(MASS, LIN)],
        LHS,
        &["bad.ron", "LatinHypercube samples Range"],
    ),
    ("bolt", &[], &[], "Grid", &["bad.ron", "`cycles` is empty"]),
    (
        "bolt",
        &["a60.csv", "udds", "a60.csv"],
        &[],
        "Grid",
        &["bad.ron:3:", "cycle \"a60.csv\" is listed twice"],
    ),
    (
        "bolt",
        &["udsd"],
        &[],
        "Grid",
        &[
            "bad.ron",
            "unknown drive cycle \"udsd\"",
            "did you mean \"udds\"",
        ],
    ),
    (
        "bolt",
        &["missing.csv"],
        &[],
        "Grid",
        &["bad.ron", "missing.csv"],
    ),
    (
        "bolt",
        &["a60.csv"],
        &[(MASS, LIN), (MASS, LIN)],
        "Grid",
        &["bad.ron:6:16:", "is listed twice"],
    ),
    (
        "bolt",
        &["a60.csv"],
        &[(MASS, "Linspace(start: 1.0, end: 2.0, count: 0)")],
        "Grid",
        &["bad.ron:5:16:", "count must be at least 1"],
    ),
    (
        "bolt",
        &["a60.csv"],
        &[(MASS, "List([])")],
        "Grid",
        &["bad.ron:5:16:", "List is empty"],
    ),
    (
        "bolt",
        &["a60.csv"],
        &[(MASS, "Range(min: 2.0, max: 1.0)")],
        LHS,
        &["bad.ron:5:16:", "min <= max"],
    ),
    (
        "bolt",
        &["a60.csv"],
        &[],
        "LatinHypercube(points: 0, seed: 1)",
        &["bad.ron", "LatinHypercube points must be in 1..="],
    ),
    (
        "nope.ron",
        &["a60.csv"],
        &[],
        "Grid",
        &["study bad.ron", "nope.ron", "cannot read"],
    ),
];

/// `sweep bad.ron --out bad.csv` with `text` as the study fails saying `words`, and writes
/// nothing.
fn refused(d: &Dir, text: &str, words: &[&str]) {
    d.write("bad.ron", text);
    let err = d.fails(&["sweep", "bad.ron", "--out", "bad.csv"]);
    for w in words {
        assert!(err.contains(w), "no {w:?} in {err}\nfor\n{text}");
    }
    assert!(
        !d.exists("bad.csv") && !d.exists("bad.csv.partial"),
        "{text}"
    );
}

/// Bad study files: refused naming the file (with line:column where there is one), nothing
/// written.
#[test]
fn bad_study_files_are_refused() {
    let d = Dir::new();
    copy_models(&d.path(""));
    let bolt = model("bev_bolt");
    let syntax =
        format!("(\n    topology: {bolt:?},\n    cycles: [\"a60.csv\"]\n    parameters: [],\n)");
    refused(&d, &syntax, &["bad.ron:4:5: Expected comma"]);
    let unknown = format!("(topology: {bolt:?}, cycles: [\"a60.csv\"], parameterz: [])");
    refused(
        &d,
        &unknown,
        &[
            "bad.ron:1:",
            "field named `parameterz` in `Study`",
            "expected one of `topology`, `cycles`",
        ],
    );
    for (topology, cycles, params, sampling, words) in BAD_STUDIES {
        let topology = if *topology == "bolt" {
            &bolt
        } else {
            *topology
        };
        let params: Vec<String> = params.iter().map(|(p, v)| param(p, v)).collect();
        refused(&d, &study(topology, cycles, &params, sampling), words);
    }
}

/// `--shard` outside 1..=N and `--jobs 0` are refused before anything runs.
#[test]
fn bad_flags_are_refused() {
    let d = Dir::new();
    d.write(
        "s.ron",
        &study(&model("bev_bolt"), &["a60.csv"], &[], "Grid"),
    );
    for shard in ["0/3", "4/3", "1/0", "3", "a/b", "1/3/5"] {
        let err = d.fails(&["sweep", "s.ron", "--out", "o.csv", "--shard", shard]);
        assert!(
            err.contains("--shard") && err.contains("I/N"),
            "{shard}: {err}"
        );
    }
    let err = d.fails(&["sweep", "s.ron", "--out", "o.csv", "--jobs", "0"]);
    assert!(err.contains("--jobs 0"), "{err}");
    assert!(!d.exists("o.csv") && !d.exists("o.csv.partial"));
}

/// `--out` onto the study, its topology or a cycle (as written or by another name for the
/// same file) is refused and the inputs are untouched.
#[test]
fn out_must_not_be_an_input() {
    let d = Dir::new();
    std::fs::copy(repo("models/bev_bolt.ron"), d.path("bolt.ron")).unwrap();
    d.write("s.ron", &study("bolt.ron", &["a60.csv"], &[], "Grid"));
    let inputs = ["s.ron", "bolt.ron", "a60.csv"];
    let before: Vec<Vec<u8>> = inputs.iter().map(|i| d.read(i)).collect();
    let absolute = d.path("bolt.ron").display().to_string();
    for out in ["s.ron", "bolt.ron", "a60.csv", "./s.ron", &absolute] {
        let err = d.fails(&["sweep", "s.ron", "--out", out]);
        assert!(
            err.contains("refusing to overwrite an input"),
            "{out}: {err}"
        );
    }
    for (i, b) in inputs.iter().zip(&before) {
        assert!(d.read(i) == *b, "{i} changed");
        assert!(!d.exists(&format!("{i}.partial")));
    }
}

/// `--out` onto a sub-topology file the topology includes should be refused too (as `evdevs
/// run --out` refuses it).
#[test]
fn out_must_not_be_an_included_file() {
    let d = Dir::new();
    copy_models(&d.path(""));
    d.write("s.ron", &study(SERIES, &["a60.csv"], &[], "Grid"));
    let before = d.read("genset.ron");
    let err = d.fails(&["sweep", "s.ron", "--out", "genset.ron"]);
    assert!(err.contains("refusing to overwrite an input"), "{err}");
    assert!(d.read("genset.ron") == before, "genset.ron overwritten");
}

/// Runs `evdevs args…` in `d` with at most 2 GB of address space.
#[cfg(unix)]
fn in_2_gb(d: &Dir, args: &[&str]) -> Output {
    Command::new("sh")
        .current_dir(d.path(""))
        .arg("-c")
        .arg("ulimit -v 2000000 && exec \"$0\" \"$@\"")
        .arg(BIN)
        .args(args)
        .env_remove("RUST_LOG")
        .output()
        .unwrap()
}

/// A Linspace of more points than a study may have is refused with the limit, not by running
/// out of memory.
#[cfg(unix)]
#[test]
fn too_many_points_are_refused_before_they_are_made() {
    let d = Dir::new();
    let p = [param(
        "motor.max_power_w",
        "Linspace(start: 1.0, end: 2.0, count: 20000000000)",
    )];
    d.write(
        "s.ron",
        &study(&model("bev_bolt"), &["a60.csv"], &p, "Grid"),
    );
    let o = in_2_gb(&d, &["sweep", "s.ron", "--out", "o.csv"]);
    assert_eq!(o.status.code(), Some(1), "{:?}: {}", o.status, stderr(&o));
    assert!(
        stderr(&o).contains("more than the 1000000000"),
        "{}",
        stderr(&o)
    );
}

/// A study of the most points allowed (10⁹) is read without holding them all: one shard of one
/// point runs in bounded memory.
#[cfg(unix)]
#[test]
fn the_largest_study_allowed_is_not_held_in_memory() {
    // A grid's points are computed from their index: 10^9 Linspace points run in 2 GB.
    let d = Dir::new();
    let p = [param(
        "motor.max_power_w",
        "Linspace(start: 100000.0, end: 200000.0, count: 1000000000)",
    )];
    d.write(
        "s.ron",
        &study(&model("bev_bolt"), &["a60.csv"], &p, "Grid"),
    );
    let shard = "1000000000/1000000000";
    let o = in_2_gb(&d, &["sweep", "s.ron", "--out", "o.csv", "--shard", shard]);
    assert!(o.status.success(), "{:?}: {}", o.status, stderr(&o));
    assert_eq!(Table::read(&d.read("o.csv")).points(), [999_999_999]);
    // A Latin hypercube is drawn at once: beyond its cap it is refused, saying so.
    let p = [param(
        "motor.max_power_w",
        "Range(min: 100000.0, max: 200000.0)",
    )];
    let lhs = "LatinHypercube(points: 1000000000, seed: 1)";
    d.write("s.ron", &study(&model("bev_bolt"), &["a60.csv"], &p, lhs));
    let o = in_2_gb(&d, &["sweep", "s.ron", "--out", "o.csv", "--shard", shard]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("LatinHypercube points must be in 1..=10000000"),
        "{}",
        stderr(&o)
    );
}
