#![forbid(unsafe_code)]
//! `fvr`: everything happens in the library, so that it can be tested.

fn main() -> std::process::ExitCode {
    fvr_cli::run(std::env::args_os())
}
