#![forbid(unsafe_code)]
//! fvr-cli: the `fvr` command line around fvr-core.
//!
//! The binary (`main.rs`) only calls [`run`]. The command line "only parses, loads, calls,
//! writes and reports" (DESIGN.md section 6), one module per step:
//!
//! - [`cli`]: the clap structures (`render`, `info`, `turntable`, `demo`; shared render
//!   options);
//! - [`look`]: depth cue, extinction, normalisation and light, resolved and checked;
//! - [`colour`]: emission volumes (grey, transfer function, scenes) and their spectra;
//! - [`pipeline`]: load ([`io`]), physical proportions ([`spacing`]), plan, prepare, render;
//! - [`geometry`]: the up-hint rule, default sizes, turntable orbits;
//! - [`output`]: output checks, tone map, APNG and GIF;
//! - [`report`]: text on stderr or JSON on stdout; [`progress`]: bars on stderr;
//! - [`failure`]: one-line errors and their exit status (2 usage or input, 1 internal).

pub mod cli;
pub mod colour;
pub mod commands;
pub mod failure;
pub mod geometry;
pub mod io;
pub mod look;
pub mod output;
pub mod pipeline;
pub mod progress;
pub mod report;
pub mod spacing;

use clap::error::ErrorKind;
use clap::Parser;
use failure::{Failure, EXIT_INTERNAL};
use std::ffi::OsString;
use std::process::ExitCode;

/// Runs `fvr` with `args` (the program name first) and returns its exit status. Errors are
/// printed as one line on stderr, `fvr: <problem>`.
pub fn run<I, T>(args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let args: Vec<OsString> = args.into_iter().map(Into::into).collect();
    let cli = match cli::Cli::try_parse_from(&args) {
        Ok(c) => c,
        Err(e) => return clap_error(e, subcommand(&args)),
    };
    // A panic is a bug: report it on one line as an internal failure, not a backtrace.
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "panic".into());
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        eprintln!(
            "fvr: internal error: {}{at}",
            msg.replace(['\n', '\r'], " ")
        );
    }));
    let result = std::panic::catch_unwind(|| commands::dispatch(&cli));
    match result {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(f)) => fail(&f),
        Err(_) => ExitCode::from(EXIT_INTERNAL),
    }
}

fn fail(f: &Failure) -> ExitCode {
    eprintln!("fvr: {}", f.message());
    ExitCode::from(f.code)
}

/// The subcommand named on the command line, if any (for pointing at its help).
fn subcommand(args: &[OsString]) -> Option<&'static str> {
    let first = args
        .iter()
        .skip(1)
        .find(|a| !a.to_string_lossy().starts_with('-'))?;
    ["render", "info", "turntable", "demo", "bench"]
        .into_iter()
        .find(|&s| first.to_str() == Some(s))
}

/// Help and version go to stdout with status 0; a usage error becomes one line, status 2.
fn clap_error(e: clap::Error, sub: Option<&str>) -> ExitCode {
    match e.kind() {
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => {
            let _ = e.print();
            ExitCode::SUCCESS
        }
        _ => fail(&Failure::usage(one_line(&e, sub))),
    }
}

/// clap's message folded onto one line: the error and its useful tips, then where to look for
/// help.
fn one_line(e: &clap::Error, sub: Option<&str>) -> String {
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand | ErrorKind::MissingSubcommand
    ) {
        return "a subcommand is required: render, info, turntable, demo or bench; see 'fvr --help'"
            .into();
    }
    let text = e.render().to_string();
    let mut parts = Vec::new();
    for l in text.lines() {
        let l = l.trim();
        if l.is_empty() || l.starts_with("Usage: ") || l.starts_with("For more information") {
            continue;
        }
        match l.strip_prefix("tip: ") {
            // "to pass '--x' as a value, use '-- --x'" only confuses here.
            Some(tip) if tip.starts_with("to pass") => {}
            Some(tip) => parts.push(format!("({tip})")),
            None => parts.push(l.strip_prefix("error: ").unwrap_or(l).to_string()),
        }
    }
    let help = match sub {
        Some(s) => format!("fvr {s} --help"),
        None => "fvr --help".into(),
    };
    format!("{}; see '{help}'", parts.join(" "))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(args: &[&str]) -> String {
        let os: Vec<OsString> = args.iter().map(OsString::from).collect();
        match cli::Cli::try_parse_from(args) {
            Ok(_) => panic!("{args:?} parsed"),
            Err(e) => one_line(&e, subcommand(&os)),
        }
    }

    #[test]
    fn clap_errors_fold_to_one_line() {
        let e = err(&["fvr", "render", "--phantom", "blobs", "--veiw", "1,0,0"]);
        assert!(!e.contains('\n'), "{e}");
        assert!(
            e.contains("--veiw") && e.ends_with("see 'fvr render --help'"),
            "{e}"
        );
        let e = err(&["fvr", "render", "--phantom", "blobs", "--out", "a.png"]);
        assert!(e.contains("--view"), "{e}");
        let e = err(&["fvr"]);
        assert!(e.contains("subcommand"), "{e}");
        let e = err(&[
            "fvr", "-q", "render", "x.npy", "--view", "1,0", "--out", "a.png",
        ]);
        assert!(e.contains("three numbers"), "{e}");
        assert!(e.ends_with("see 'fvr render --help'"), "{e}");
        let e = err(&[
            "fvr",
            "render",
            "--phantom=blobs",
            "--view=1,0,0",
            "--out=a",
            "--x",
        ]);
        assert!(!e.contains("to pass"), "{e}");
    }
}
