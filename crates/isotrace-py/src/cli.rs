//! `isotrace._isotrace.run_cli`: the command-line interface of `isotrace_cli`, for the `isotrace`
//! command that the wheel installs (`python/isotrace/_cli.py` calls it with `sys.argv`).

use pyo3::prelude::*;
use std::ffi::OsString;

/// Runs the `isotrace` command line `argv` (the program's name first, as in `sys.argv`) without
/// the GIL and returns its exit status (0 success, 1 failure, 2 a bad command line).
#[pyfunction]
pub fn run_cli(py: Python<'_>, argv: Vec<OsString>) -> u8 {
    py.detach(|| isotrace_cli::run(argv))
}
