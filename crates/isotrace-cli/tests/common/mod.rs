//! Helpers shared by the CLI's end-to-end tests: running the binary, a fresh scratch folder per
//! test, and output as text.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the `isotrace` binary with `args` in `dir`.
pub fn isotrace(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_isotrace")).args(args).current_dir(dir).output().expect("the binary runs")
}

/// A fresh scratch folder for test `name` of the test file `suite`.
pub fn scratch(suite: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("isotrace-{suite}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Bytes of output as text.
pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}
