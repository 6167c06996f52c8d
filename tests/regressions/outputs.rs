//! Regressions: outputs (issue 11, reproductions 1–4 and 12). Each test runs the binary the
//! way the issue reported the defect and asserts the fixed behaviour.

use super::support::*;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A temporary directory holding a copy of the Bolt as `t.ron`.
fn with_topology() -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    fs::copy(repo("models/bev_bolt.ron"), d.path().join("t.ron")).unwrap();
    d
}

/// The names in `dir`, sorted.
fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn temp_files(dir: &Path) -> Vec<String> {
    entries(dir)
        .into_iter()
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

/// Asserts a refused run: non-zero exit, the message naming both files, `kept` unchanged.
fn assert_refused(o: &Output, needles: &[&str], kept: &Path, before: &[u8]) {
    assert!(!o.status.success(), "exit 0: {}", stderr(o));
    let e = stderr(o);
    for n in needles {
        assert!(e.contains(n), "{n:?} not in {e}");
    }
    assert!(!e.contains("panicked"), "{e}");
    assert_eq!(
        fs::read(kept).unwrap(),
        before,
        "{} changed",
        kept.display()
    );
}

#[test]
fn out_onto_the_topology_is_refused_and_the_file_is_kept() {
    let d = with_topology();
    let t = d.path().join("t.ron");
    let before = fs::read(&t).unwrap();
    for option in ["--out", "--summary", "--plot", "--trace-json"] {
        let o = evdevs_in(
            d.path(),
            &[
                "run", "t.ron", "--cycle", "udds", "--until", "5", option, "t.ron",
            ],
        );
        assert_refused(&o, &[option, "t.ron", "topology"], &t, &before);
        // Also through other spellings of the same file.
        let abs = t.display().to_string();
        let dotted = format!(
            "../{}/./t.ron",
            d.path().file_name().unwrap().to_string_lossy()
        );
        for alias in [abs.as_str(), dotted.as_str()] {
            let o = evdevs_in(
                d.path(),
                &[
                    "run", "t.ron", "--cycle", "udds", "--until", "5", option, alias,
                ],
            );
            assert_refused(&o, &[option, "topology"], &t, &before);
        }
    }
    assert_eq!(entries(d.path()), vec!["t.ron".to_string()]);
    // `evdevs graph --out` too.
    let o = evdevs_in(d.path(), &["graph", "t.ron", "--out", "t.ron"]);
    assert_refused(&o, &["--out", "topology"], &t, &before);
}

#[test]
fn out_onto_the_cycle_the_events_or_a_sub_topology_file_is_refused() {
    let d = with_topology();
    let cycle = d.path().join("cycle.csv");
    fs::write(&cycle, "time_s,speed_mps\n0,0\n5,1\n10,0\n").unwrap();
    let events = d.path().join("ev.ron");
    fs::write(
        &events,
        "Events([(at: Time(1.0), target: \"driver.pedal\", value: Value(0.1))])",
    )
    .unwrap();
    for (file, extra) in [
        ("cycle.csv", vec![]),
        ("ev.ron", vec!["--events", "ev.ron"]),
    ] {
        let before = fs::read(d.path().join(file)).unwrap();
        let mut args = vec!["run", "t.ron", "--cycle", "cycle.csv", "--out", file];
        args.extend(extra);
        let o = evdevs_in(d.path(), &args);
        assert_refused(&o, &["--out", file], &d.path().join(file), &before);
    }
    // A sub-topology file the topology includes.
    for f in ["series_genset.ron", "genset.ron"] {
        fs::copy(repo("tests/data/parts").join(f), d.path().join(f)).unwrap();
    }
    let sub = d.path().join("genset.ron");
    let before = fs::read(&sub).unwrap();
    let o = evdevs_in(
        d.path(),
        &[
            "run",
            "series_genset.ron",
            "--cycle",
            "udds",
            "--until",
            "5",
            "--summary",
            "genset.ron",
        ],
    );
    assert_refused(
        &o,
        &["--summary", "genset.ron", "sub-topology"],
        &sub,
        &before,
    );
}

#[test]
fn out_and_summary_on_one_path_are_refused() {
    let d = with_topology();
    let pairs = [
        ("--out", "--summary"),
        ("--out", "--plot"),
        ("--summary", "--trace-json"),
        ("--plot", "--trace-json"),
    ];
    for (a, b) in pairs {
        let o = evdevs_in(
            d.path(),
            &[
                "run", "t.ron", "--cycle", "udds", "--until", "5", a, "same", b, "same",
            ],
        );
        assert!(!o.status.success(), "{a} {b}: exit 0");
        let e = stderr(&o);
        assert!(
            e.contains(a) && e.contains(b) && e.contains("same file"),
            "{e}"
        );
        assert!(
            !d.path().join("same").exists(),
            "{a} {b}: an output was written"
        );
    }
    // Through a symlink, too.
    std::os::unix::fs::symlink("real.json", d.path().join("alias.json")).unwrap();
    let o = evdevs_in(
        d.path(),
        &[
            "run",
            "t.ron",
            "--cycle",
            "udds",
            "--until",
            "5",
            "--out",
            "real.json",
            "--summary",
            "alias.json",
        ],
    );
    assert!(!o.status.success());
    assert!(stderr(&o).contains("same file"), "{}", stderr(&o));
    assert!(!d.path().join("real.json").exists());
}

#[test]
fn summary_to_dev_null_writes_in_place() {
    let null = Path::new("/dev/null");
    if fs::OpenOptions::new().write(true).open(null).is_err() {
        eprintln!("skipped: /dev/null is not writable");
        return;
    }
    use std::os::unix::fs::FileTypeExt;
    let d = with_topology();
    let o = evdevs_in(
        d.path(),
        &[
            "run",
            "t.ron",
            "--cycle",
            "udds",
            "--until",
            "5",
            "--summary",
            "/dev/null",
            "--out",
            "s.csv",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let ft = fs::symlink_metadata(null).unwrap().file_type();
    assert!(ft.is_char_device(), "/dev/null is no longer a device");
    assert!(fs::read_to_string(d.path().join("s.csv"))
        .unwrap()
        .starts_with("time_s,"));
    assert!(temp_files(Path::new("/dev")).is_empty());
}

#[test]
fn output_through_a_symlink_writes_the_target() {
    let d = with_topology();
    let elsewhere = tempfile::tempdir().unwrap();
    let target = elsewhere.path().join("series.csv");
    fs::write(&target, "old").unwrap();
    let link = d.path().join("link.csv");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    // A dangling link: its target is created.
    let new_target = elsewhere.path().join("summary.json");
    std::os::unix::fs::symlink(&new_target, d.path().join("s.json")).unwrap();
    let o = evdevs_in(
        d.path(),
        &[
            "run",
            "t.ron",
            "--cycle",
            "udds",
            "--until",
            "5",
            "--out",
            "link.csv",
            "--summary",
            "s.json",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(fs::read_to_string(&target).unwrap().starts_with("time_s,"));
    assert_eq!(
        fs::read_to_string(&link).unwrap(),
        fs::read_to_string(&target).unwrap()
    );
    assert!(fs::symlink_metadata(d.path().join("s.json"))
        .unwrap()
        .file_type()
        .is_symlink());
    let v: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(&new_target).unwrap()).unwrap();
    assert_eq!(v["duration_s"].as_f64(), Some(5.0));
    assert!(temp_files(d.path()).is_empty() && temp_files(elsewhere.path()).is_empty());
}

/// A drive cycle of `n` UDDS in a row, as a CSV file in `dir`.
fn repeated_udds(dir: &Path, n: usize) -> PathBuf {
    let udds = fs::read_to_string(repo("models/cycles/udds.csv")).unwrap();
    let mut lines = udds
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'));
    let header = lines.next().unwrap().to_string();
    let points: Vec<(f64, String)> = lines
        .map(|l| {
            let (t, rest) = l.split_once(',').unwrap();
            (t.trim().parse::<f64>().unwrap(), rest.to_string())
        })
        .collect();
    let period = points.last().unwrap().0 + 1.0;
    let mut text = header + "\n";
    for k in 0..n {
        for (t, rest) in &points {
            text.push_str(&format!("{},{rest}\n", t + k as f64 * period));
        }
    }
    let p = dir.join("long.csv");
    fs::write(&p, text).unwrap();
    p
}

#[test]
fn sigterm_during_a_long_run_leaves_no_temp_file() {
    for (signal, code) in [("TERM", 143), ("INT", 130)] {
        let d = with_topology();
        repeated_udds(d.path(), 63);
        let mut child = Command::new(BIN)
            .current_dir(d.path())
            .args([
                "run",
                "t.ron",
                "--cycle",
                "long.csv",
                "--out",
                "out.csv",
                "--summary",
                "s.json",
                "--trace-json",
                "trace.jsonl",
            ])
            .env_remove("RUST_LOG")
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(1000));
        // While it runs, the series and the trace are in unlinked spools: nothing to see.
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before the signal"
        );
        assert_eq!(
            entries(d.path()),
            vec!["long.csv".to_string(), "t.ron".to_string()]
        );
        let k = Command::new("kill")
            .args([format!("-{signal}"), child.id().to_string()])
            .status()
            .unwrap();
        assert!(k.success());
        let o = child.wait_with_output().unwrap();
        assert_eq!(
            o.status.code(),
            Some(code),
            "SIG{signal}: {:?} {}",
            o.status,
            stderr(&o)
        );
        assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));
        assert_eq!(
            entries(d.path()),
            vec!["long.csv".to_string(), "t.ron".to_string()],
            "SIG{signal} left files behind"
        );
    }
}

#[test]
fn a_failing_later_output_leaves_no_earlier_output() {
    // /dev/full accepts the open and refuses every write (ENOSPC).
    if fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .is_err()
    {
        eprintln!("skipped: no writable /dev/full");
        return;
    }
    let d = with_topology();
    fs::write(d.path().join("old.csv"), "old").unwrap();
    let o = evdevs_in(
        d.path(),
        &[
            "run",
            "t.ron",
            "--cycle",
            "udds",
            "--until",
            "20",
            "--out",
            "old.csv",
            "--plot",
            "p.svg",
            "--trace-json",
            "trace.jsonl",
            "--summary",
            "/dev/full",
        ],
    );
    assert!(!o.status.success(), "exit 0 writing to /dev/full");
    assert!(stderr(&o).contains("/dev/full"), "{}", stderr(&o));
    assert_eq!(fs::read_to_string(d.path().join("old.csv")).unwrap(), "old");
    assert_eq!(
        entries(d.path()),
        vec!["old.csv".to_string(), "t.ron".to_string()]
    );
    use std::os::unix::fs::FileTypeExt;
    assert!(fs::metadata("/dev/full")
        .unwrap()
        .file_type()
        .is_char_device());
}

#[test]
fn streamed_series_is_the_in_memory_series_byte_for_byte() {
    // The CLI streams the CSV (and converts the fuel column at the end); the library's
    // in-memory series must give the same bytes, also for a model that burns fuel.
    for model in ["models/bev_bolt.ron", "models/hev_prius.ron"] {
        let d = tempfile::tempdir().unwrap();
        let o = evdevs_in(
            d.path(),
            &[
                "run",
                repo(model).to_str().unwrap(),
                "--cycle",
                "udds",
                "--until",
                "300",
                "--out",
                "s.csv",
                "--summary",
                "s.json",
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let mut m = evdevs::topology::load(
            &repo(model),
            &evdevs::topology::LoadOptions {
                cycle: Some(evdevs::cycle::DriveCycle::bundled("udds").unwrap()),
                ..Default::default()
            },
        )
        .unwrap();
        let r = evdevs::run::run(
            &mut m,
            &evdevs::run::RunOptions {
                until_s: Some(300.0),
                ..Default::default()
            },
        )
        .unwrap();
        let mut expected = Vec::new();
        r.series.to_csv(&mut expected).unwrap();
        let streamed = fs::read(d.path().join("s.csv")).unwrap();
        assert!(streamed == expected, "{model}: the streamed CSV differs");
        if model.contains("prius") {
            let fuel = r.series.column("fuel_l").unwrap();
            assert!(*fuel.last().unwrap() > 0.0, "no fuel burnt: nothing tested");
        }
    }
}

#[test]
fn out_to_dev_stdout_writes_the_pipe_and_keeps_the_link() {
    let stdout = Path::new("/dev/stdout");
    if !fs::symlink_metadata(stdout).is_ok_and(|m| m.file_type().is_symlink()) {
        eprintln!("skipped: /dev/stdout is not a symlink here");
        return;
    }
    let d = with_topology();
    let o = evdevs_in(
        d.path(),
        &[
            "run",
            "t.ron",
            "--cycle",
            "udds",
            "--until",
            "3",
            "--out",
            "/dev/stdout",
            "--summary",
            "s.json",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.starts_with("time_s,"), "{text}");
    assert_eq!(text.lines().count(), 5, "header and 0..=3 s");
    assert!(fs::symlink_metadata(stdout)
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(temp_files(Path::new("/dev")).is_empty());
}

#[test]
fn concurrent_runs_commit_their_outputs_one_run_at_a_time() {
    // A run renames its outputs while it holds a lock on their directory: hold it here, and
    // the run must wait with every output staged and none visible, then commit both.
    use rustix::fs::{flock, FlockOperation};
    let d = with_topology();
    let lock = fs::File::open(d.path()).unwrap();
    flock(&lock, FlockOperation::LockExclusive).unwrap();
    let mut child = Command::new(BIN)
        .current_dir(d.path())
        .args([
            "run",
            "t.ron",
            "--cycle",
            "udds",
            "--until",
            "50",
            "--out",
            "s.csv",
            "--summary",
            "s.json",
        ])
        .env_remove("RUST_LOG")
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while temp_files(d.path()).len() < 2 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended without waiting for the lock"
        );
        assert!(
            start.elapsed().as_secs() < 120,
            "the outputs were never staged"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(200));
    assert!(
        child.try_wait().unwrap().is_none(),
        "did not wait for the lock"
    );
    assert!(!d.path().join("s.csv").exists() && !d.path().join("s.json").exists());
    drop(lock);
    assert!(child.wait().unwrap().success());
    assert_eq!(
        entries(d.path()),
        vec![
            "s.csv".to_string(),
            "s.json".to_string(),
            "t.ron".to_string()
        ]
    );
    let csv = fs::read_to_string(d.path().join("s.csv")).unwrap();
    assert_eq!(csv.lines().count(), 52, "header and 0..=50 s");
}

#[test]
fn sigterm_while_waiting_for_the_output_lock_leaves_no_temp_file() {
    use rustix::fs::{flock, FlockOperation};
    let d = with_topology();
    let lock = fs::File::open(d.path()).unwrap();
    flock(&lock, FlockOperation::LockExclusive).unwrap();
    let child = Command::new(BIN)
        .current_dir(d.path())
        .args([
            "run",
            "t.ron",
            "--cycle",
            "udds",
            "--until",
            "50",
            "--out",
            "s.csv",
            "--summary",
            "s.json",
        ])
        .env_remove("RUST_LOG")
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while temp_files(d.path()).len() < 2 {
        assert!(
            start.elapsed().as_secs() < 120,
            "the outputs were never staged"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(100));
    let k = Command::new("kill")
        .args(["-TERM".to_string(), child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(143), "{:?} {}", o.status, stderr(&o));
    drop(lock);
    assert_eq!(entries(d.path()), vec!["t.ron".to_string()]);
}
