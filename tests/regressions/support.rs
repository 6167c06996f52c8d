//! What the CLI end-to-end tests share: the binary, the repository's files, stderr.

#![allow(dead_code)] // each test binary that includes this uses part of it

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `evdevs` binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_evdevs");

/// A path in the repository.
pub fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// Runs `evdevs args…` (without `RUST_LOG`).
pub fn evdevs(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .env_remove("RUST_LOG")
        .output()
        .expect("binary runs")
}

/// Runs `evdevs args…` in `dir`.
pub fn evdevs_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(BIN)
        .current_dir(dir)
        .args(args)
        .env_remove("RUST_LOG")
        .output()
        .expect("binary runs")
}

/// The output's stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Writes `text` as `dir/name`.
pub fn file(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}
