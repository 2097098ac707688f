//! One module per subcommand; each only parses, loads, calls fvr-core, writes and reports.

mod bench;
mod demo;
mod info;
mod render;
mod turntable;

use crate::cli::{Cli, Command};
use crate::failure::Failure;
use crate::progress::Progress;

/// The options every subcommand sees.
#[derive(Clone, Copy, Debug)]
pub struct Global {
    pub quiet: bool,
    pub json: bool,
}

impl Global {
    pub fn progress(&self) -> Progress {
        Progress::new(!self.quiet)
    }
}

/// Runs a parsed command line.
pub fn dispatch(cli: &Cli) -> Result<(), Failure> {
    let g = Global {
        quiet: cli.quiet,
        json: cli.json,
    };
    match &cli.command {
        Command::Render(c) => render::run(c, g),
        Command::Info(c) => info::run(c, g),
        Command::Turntable(c) => turntable::run(c, g),
        Command::Demo(c) => demo::run(c, g),
        Command::Bench(c) => bench::run(c, g),
    }
}

/// Checks `--size`: both sides at least 1 and within the largest FFT fvr-core supports.
pub(crate) fn check_size(size: Option<[usize; 2]>) -> Result<Option<[usize; 2]>, Failure> {
    let Some([w, h]) = size else {
        return Ok(None);
    };
    if w == 0 || h == 0 {
        return Err(Failure::usage(format!(
            "--size {w}x{h}: both sides must be at least 1 pixel"
        )));
    }
    let max = fvr_core::fft::MAX_LEN;
    if w > max || h > max {
        return Err(Failure::usage(format!(
            "--size {w}x{h}: sides above {max} pixels are not supported"
        )));
    }
    Ok(Some([w, h]))
}
