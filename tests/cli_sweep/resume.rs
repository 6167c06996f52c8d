//! `--resume`: after SIGKILL and SIGINT, from a partial file cut anywhere, and what it refuses.

#[cfg(unix)]
use std::process::Stdio;
#[cfg(unix)]
use std::time::{Duration, Instant};

use super::*;

/// 500 Bolt UDDS points: a second or two, rows written after the first 256.
#[cfg(unix)]
fn long_study(d: &Dir) {
    let params = [param(
        "wheels.road_load.mass_kg",
        "Linspace(start: 1400.0, end: 2000.0, count: 500)",
    )];
    d.write(
        "long.ron",
        &study(&model("bev_bolt"), &["udds"], &params, "Grid"),
    );
}

/// Lines (newlines) in a file, 0 if there is none.
#[cfg(unix)]
fn lines(p: &Path) -> usize {
    std::fs::read(p).map_or(0, |b| b.iter().filter(|&&c| c == b'\n').count())
}

/// Starts `sweep long.ron --out k.csv --jobs 1`, waits until its partial file holds rows, then
/// runs `meanwhile` and sends `signal` (`KILL`, `INT`). Returns the sweep's output.
#[cfg(unix)]
fn interrupt(d: &Dir, signal: &str, meanwhile: impl FnOnce()) -> Output {
    let mut child = Command::new(BIN)
        .current_dir(d.path(""))
        .args(["sweep", "long.ron", "--out", "k.csv", "--jobs", "1"])
        .env_remove("RUST_LOG")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while lines(&d.path("k.csv.partial")) < 2 {
        if child.try_wait().unwrap().is_some() || start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!(
                "the sweep ended before it wrote rows: {:?}",
                child.wait_with_output()
            );
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    meanwhile();
    assert!(
        child.try_wait().unwrap().is_none(),
        "the sweep finished before the signal: make the study longer"
    );
    let pid = child.id().to_string();
    let k = Command::new("kill")
        .args([&format!("-{signal}"), &pid])
        .status()
        .unwrap();
    assert!(k.success());
    child.wait_with_output().unwrap()
}

/// Killed (SIGKILL, SIGINT) once rows are written, the sweep leaves `<out>.partial` and no
/// `<out>`; a second sweep onto the same file meanwhile is refused; without `--resume` the
/// partial file is refused; `--resume` (with other `--jobs`) writes the uninterrupted table.
#[cfg(unix)]
#[test]
fn resume_after_a_kill_gives_the_uninterrupted_table() {
    use std::os::unix::process::ExitStatusExt;
    let d = Dir::new();
    long_study(&d);
    d.ok(&["sweep", "long.ron", "--out", "full.csv", "--jobs", "1"]);
    for signal in ["KILL", "INT"] {
        let o = interrupt(&d, signal, || {
            let err = d.fails(&["sweep", "long.ron", "--out", "k.csv", "--resume"]);
            assert!(err.contains("another sweep is writing this file"), "{err}");
        });
        match signal {
            "KILL" => assert_eq!(o.status.signal(), Some(9), "{:?}", o.status),
            // 128 + SIGINT, as `evdevs run` exits on a signal.
            _ => assert_eq!(o.status.code(), Some(130), "{:?}", o.status),
        }
        assert!(!d.exists("k.csv"), "{signal}: the table exists");
        let partial = d.read("k.csv.partial");
        assert!(partial.len() < d.read("full.csv").len());
        assert!(
            d.read("full.csv").starts_with(&partial),
            "{signal}: the partial is no prefix"
        );
        let err = d.fails(&["sweep", "long.ron", "--out", "k.csv"]);
        assert!(
            err.contains("k.csv.partial") && err.contains("--resume"),
            "{err}"
        );
        assert!(d.read("k.csv.partial") == partial);
        let out = d.ok(&[
            "sweep", "long.ron", "--out", "k.csv", "--resume", "--jobs", "2",
        ]);
        assert!(out.contains("points resumed"), "{out}");
        assert!(
            d.read("k.csv") == d.read("full.csv"),
            "{signal}: the resumed table differs"
        );
        assert!(!d.exists("k.csv.partial"));
        std::fs::remove_file(d.path("k.csv")).unwrap();
    }
}

/// Interrupted by SIGINT, the sweep should say that the partial file is kept and `--resume`
/// continues it (the library's `Interrupted` error), not that nothing was written.
#[cfg(unix)]
#[test]
fn an_interrupted_sweep_says_how_to_resume() {
    let d = Dir::new();
    long_study(&d);
    let o = interrupt(&d, "INT", || {});
    let err = stderr(&o);
    assert!(
        err.contains("k.csv.partial") && err.contains("--resume"),
        "{err}"
    );
}

/// A study of 20 points on two cycles and its table `full.csv`.
fn twenty_points(d: &Dir) -> Vec<u8> {
    let params = [param(
        "wheels.road_load.mass_kg",
        "Linspace(start: 1400.0, end: 2000.0, count: 20)",
    )];
    d.write(
        "r.ron",
        &study(&model("bev_bolt"), &["a60.csv", "b40.csv"], &params, "Grid"),
    );
    d.ok(&["sweep", "r.ron", "--out", "full.csv"]);
    d.read("full.csv")
}

/// Byte offset of the start of line `n` (0-based) of `text`.
fn line_start(text: &[u8], n: usize) -> usize {
    if n == 0 {
        return 0;
    }
    text.iter()
        .enumerate()
        .filter(|(_, &c)| c == b'\n')
        .nth(n - 1)
        .map_or(0, |(i, _)| i + 1)
}

/// `--resume` from `full[..cut]` as the partial file gives `full`.
fn resume_from_cut(d: &Dir, full: &[u8], cut: usize) {
    std::fs::write(d.path("c.csv.partial"), &full[..cut]).unwrap();
    let out = d.ok(&["sweep", "r.ron", "--out", "c.csv", "--resume"]);
    assert!(
        d.read("c.csv") == full,
        "cut at byte {cut}: the table differs ({out})"
    );
    assert!(!d.exists("c.csv.partial"));
}

/// A partial file cut anywhere after the first point (mid-row, between the two cycles of a
/// point, at a point's end, complete) resumes to the uninterrupted table.
#[test]
fn resume_drops_a_row_cut_mid_write() {
    let d = Dir::new();
    let full = twenty_points(&d);
    let row = |n: usize| line_start(&full, n);
    for cut in [
        row(3) + 17, // mid-row: point 1, first cycle
        row(4),      // between the two cycles of point 1
        row(4) + 40, // mid-row: point 1, second cycle
        row(11),     // the end of point 4
        row(11) - 1, // the last newline of point 4 cut
        full.len(),  // everything
    ] {
        resume_from_cut(&d, &full, cut);
    }
}

/// `--resume` onto a finished table of the same study and shard (a requeued cluster task
/// that had finished): nothing runs, the table is left as it is; onto a finished table of
/// another shard: the sweep runs and replaces it.
#[test]
fn resume_onto_a_finished_table_runs_nothing() {
    let d = Dir::new();
    let full = twenty_points(&d);
    let out = d.ok(&["sweep", "r.ron", "--out", "full.csv", "--resume"]);
    assert!(
        out.contains("full.csv: already complete (20 points, 40 rows)"),
        "{out}"
    );
    assert!(d.read("full.csv") == full && !d.exists("full.csv.partial"));
    let out = d.ok(&[
        "sweep", "r.ron", "--out", "full.csv", "--resume", "--shard", "1/2",
    ]);
    assert!(out.contains("10 points x 2 cycles = 20 rows"), "{out}");
    let t = Table::read(&d.read("full.csv"));
    assert_eq!(
        t.points(),
        (0..20)
            .step_by(2)
            .flat_map(|p| [p, p])
            .collect::<Vec<u64>>()
    );
}

/// A partial file holding the header alone (a kill before the first rows are written), or
/// the first point cut mid-row, should resume to the uninterrupted table.
#[test]
fn resume_from_a_partial_without_a_complete_point() {
    let d = Dir::new();
    let full = twenty_points(&d);
    for cut in [
        line_start(&full, 1),
        line_start(&full, 1) + 20,
        line_start(&full, 2) + 5,
    ] {
        resume_from_cut(&d, &full, cut);
    }
}

/// A study whose parameter values span lines (a RON map written over several lines): a
/// partial cut inside such a cell should still resume.
#[test]
fn resume_with_multi_line_values() {
    let d = Dir::new();
    let map = "\"Map(\n            x: [0.0, 1.0],\n            eff: [0.9, 0.9],\n        )\"";
    let params = [
        param(
            "motor.efficiency",
            &format!("List([{map}, \"Constant(0.85)\"])"),
        ),
        param(
            "wheels.road_load.mass_kg",
            "Linspace(start: 1400.0, end: 2000.0, count: 3)",
        ),
    ];
    d.write(
        "r.ron",
        &study(&model("bev_bolt"), &["a60.csv"], &params, "Grid"),
    );
    d.ok(&["sweep", "r.ron", "--out", "full.csv"]);
    let full = d.read("full.csv");
    // Inside point 1's Map cell (its first line is line 5 of the file).
    resume_from_cut(&d, &full, line_start(&full, 6) + 3);
}

/// A partial file of another study (other columns; the same columns with other values; another
/// shard) is refused with `--resume`, left as it is, and no table is written.
#[test]
fn resume_refuses_a_partial_of_another_study() {
    let d = Dir::new();
    let full = twenty_points(&d);
    let other = [param("wheels.road_load.drag_coef", "List([0.3, 0.31])")];
    d.write(
        "other.ron",
        &study(&model("bev_bolt"), &["a60.csv", "b40.csv"], &other, "Grid"),
    );
    d.ok(&["sweep", "other.ron", "--out", "other.csv"]);
    let heavier = std::fs::read_to_string(d.path("r.ron"))
        .unwrap()
        .replace("1400.0", "1300.0");
    d.write("heavier.ron", &heavier);
    d.ok(&["sweep", "heavier.ron", "--out", "heavier.csv"]);
    let cases: [(&str, &[&str], &[&str]); 3] = [
        (
            "other.csv",
            &[],
            &["its header differs from this study's columns"],
        ),
        (
            "heavier.csv",
            &[],
            &["line 2: expected point 0 on cycle \"a60.csv\" with 1400"],
        ),
        ("full.csv", &["--shard", "2/2"], &["expected point 1"]),
    ];
    for (from, extra, words) in cases {
        let bytes = d.read(from);
        let partial = bytes[..line_start(&bytes, 5)].to_vec();
        std::fs::write(d.path("c.csv.partial"), &partial).unwrap();
        let mut args = vec!["sweep", "r.ron", "--out", "c.csv", "--resume"];
        args.extend_from_slice(extra);
        let err = d.fails(&args);
        for w in words
            .iter()
            .chain(&["c.csv.partial", "not from this study"])
        {
            assert!(err.contains(w), "{from}: no {w:?} in {err}");
        }
        assert!(
            d.read("c.csv.partial") == partial,
            "{from}: the partial changed"
        );
        assert!(!d.exists("c.csv"));
    }
    assert!(d.read("full.csv") == full);
}

/// A partial file with more points than the study (a longer study with the same first
/// points) is refused.
#[test]
fn resume_refuses_more_rows_than_the_study_has() {
    let d = Dir::new();
    let mass = |v: &str| [param("wheels.road_load.mass_kg", v)];
    let short = mass("List([1400.0, 1500.0])");
    let long = mass("List([1400.0, 1500.0, 1600.0])");
    d.write(
        "short.ron",
        &study(&model("bev_bolt"), &["a60.csv"], &short, "Grid"),
    );
    d.write(
        "long.ron",
        &study(&model("bev_bolt"), &["a60.csv"], &long, "Grid"),
    );
    d.ok(&["sweep", "long.ron", "--out", "long.csv"]);
    std::fs::copy(d.path("long.csv"), d.path("s.csv.partial")).unwrap();
    let err = d.fails(&["sweep", "short.ron", "--out", "s.csv", "--resume"]);
    assert!(
        err.contains("line 4: more rows than the study has points"),
        "{err}"
    );
    assert!(!d.exists("s.csv"));
}
