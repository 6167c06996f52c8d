//! End-to-end tests of the `evdevs devstone` command: the real binary, its stdout, stderr and
//! exit status.

use std::process::{Command, Output};

use evdevs::devstone::{self, Kind};

fn evdevs(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_evdevs"))
        .args(args)
        .env_remove("RUST_LOG")
        .output()
        .expect("the evdevs binary runs")
}

fn stderr_of(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The command failed cleanly: non-zero status, a message on stderr naming `about`, no panic.
fn assert_clean_failure(out: &Output, about: &[&str]) {
    let err = stderr_of(out);
    assert!(!out.status.success(), "should fail; stderr: {err}");
    assert!(
        out.status.code().is_some(),
        "exited, not killed by a signal"
    );
    assert!(!err.contains("panicked"), "no panic: {err}");
    for a in about {
        assert!(err.contains(a), "stderr should mention {a:?}: {err}");
    }
}

#[test]
fn devstone_json_reports_the_closed_form_counts() {
    let out = evdevs(&[
        "devstone", "--kind", "ho", "--depth", "5", "--width", "4", "--json",
    ]);
    assert!(out.status.success(), "stderr: {}", stderr_of(&out));
    let stdout = String::from_utf8(out.stdout).expect("utf-8 stdout");
    let last = stdout.lines().last().expect("some output");
    let v: serde_json::Value = serde_json::from_str(last).expect("last line is JSON");
    let obj = v.as_object().expect("a JSON object");
    for key in [
        "atomics",
        "internal_transitions",
        "external_transitions",
        "events",
        "build_seconds",
        "seconds",
    ] {
        assert!(obj.contains_key(key), "missing {key} in {last}");
    }
    let want = devstone::expected(Kind::Ho, 4, 5);
    let int = |k: &str| {
        obj[k]
            .as_u64()
            .unwrap_or_else(|| panic!("{k} is an integer"))
    };
    assert_eq!(int("atomics"), want.atomics);
    assert_eq!(int("internal_transitions"), want.internal_transitions);
    assert_eq!(int("external_transitions"), want.external_transitions);
    assert_eq!(int("events"), want.events);
    // Closed forms for HO, w = 4, d = 5: (w−1)(d−1)+1 atomics, w(w−1)/2·(d−1)+1 transitions.
    assert_eq!((want.atomics, want.internal_transitions), (13, 25));
    for k in ["build_seconds", "seconds"] {
        let s = obj[k].as_f64().unwrap_or_else(|| panic!("{k} is a number"));
        assert!(s >= 0.0 && s.is_finite(), "{k} = {s}");
    }
}

#[test]
fn devstone_without_json_prints_key_value_lines() {
    let out = evdevs(&["devstone", "--kind", "li", "--depth", "3", "--width", "3"]);
    assert!(out.status.success(), "stderr: {}", stderr_of(&out));
    let stdout = String::from_utf8(out.stdout).unwrap();
    let want = devstone::expected(Kind::Li, 3, 3);
    assert!(
        stdout.contains(&format!("atomics={}\n", want.atomics)),
        "{stdout}"
    );
    assert!(!stdout.trim_start().starts_with('{'));
}

#[test]
fn unknown_kind_is_rejected_with_a_message() {
    let out = evdevs(&["devstone", "--kind", "hx", "--depth", "3", "--width", "3"]);
    assert_clean_failure(&out, &["hx", "li, hi, ho or homod"]);
}

#[test]
fn width_one_is_rejected_with_a_message() {
    let out = evdevs(&["devstone", "--kind", "ho", "--depth", "3", "--width", "1"]);
    assert_clean_failure(&out, &["width"]);
    assert!(out.stdout.is_empty(), "no partial report on stdout");
}

#[test]
fn depth_zero_is_rejected_with_a_message() {
    let out = evdevs(&["devstone", "--kind", "li", "--depth", "0", "--width", "3"]);
    assert_clean_failure(&out, &["depth"]);
    assert!(out.stdout.is_empty(), "no partial report on stdout");
}

#[test]
fn missing_and_malformed_arguments_are_rejected() {
    assert_clean_failure(&evdevs(&["devstone", "--kind", "li"]), &["--depth"]);
    assert_clean_failure(
        &evdevs(&["devstone", "--kind", "li", "--depth", "-2", "--width", "3"]),
        &["--depth"],
    );
}
