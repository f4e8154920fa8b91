//! The `isotrace` binary: the command-line interface of [`isotrace_cli::run`], with the process's
//! arguments and exit status.

use std::process::ExitCode;

fn main() -> ExitCode {
    ExitCode::from(isotrace_cli::run(std::env::args_os()))
}
