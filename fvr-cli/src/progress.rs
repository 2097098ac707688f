//! Progress bars (indicatif) for the stages that can take a while.
//!
//! A bar stays hidden for its first half second, so quick stages print nothing, and indicatif
//! keeps it hidden when stderr is not a terminal (pipes, files, CI logs). `--quiet` turns them
//! all off. Stages that fvr-core runs in one call (load, prepare) get a spinner with the time
//! elapsed; the turntable gets a bar over its frames.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::thread::JoinHandle;
use std::time::Duration;

/// How long a stage runs before its bar appears.
const DELAY: Duration = Duration::from_millis(500);

/// Makes the bars of one command.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    enabled: bool,
}

impl Progress {
    pub fn new(enabled: bool) -> Self {
        Progress { enabled }
    }

    /// A spinner for a stage with no measurable progress.
    pub fn spinner(&self, message: &str) -> Stage {
        let style = ProgressStyle::with_template("{spinner} {msg} {elapsed}")
            .expect("static template")
            .tick_chars("|/-\\ ");
        Stage::start(self.enabled, None, style, message)
    }

    /// A bar over `len` steps.
    pub fn bar(&self, len: u64, message: &str) -> Stage {
        let style =
            ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} {elapsed} (eta {eta})")
                .expect("static template")
                .progress_chars("=> ");
        Stage::start(self.enabled, Some(len), style, message)
    }
}

/// A running stage: its bar appears after [`DELAY`] unless the stage is done by then.
pub struct Stage {
    bar: ProgressBar,
    stop: Option<mpsc::Sender<()>>,
    shower: Option<JoinHandle<()>>,
}

impl Stage {
    fn start(enabled: bool, len: Option<u64>, style: ProgressStyle, message: &str) -> Stage {
        let bar = ProgressBar::with_draw_target(len, ProgressDrawTarget::hidden());
        bar.set_style(style);
        bar.set_message(message.to_string());
        if !enabled {
            return Stage {
                bar,
                stop: None,
                shower: None,
            };
        }
        let (tx, rx) = mpsc::channel::<()>();
        let shown = bar.clone();
        let shower = std::thread::spawn(move || {
            if let Err(RecvTimeoutError::Timeout) = rx.recv_timeout(DELAY) {
                shown.set_draw_target(ProgressDrawTarget::stderr());
                shown.enable_steady_tick(Duration::from_millis(120));
                // Wait for the end of the stage.
                let _ = rx.recv();
            }
        });
        Stage {
            bar,
            stop: Some(tx),
            shower: Some(shower),
        }
    }

    /// One step done (bars only).
    pub fn inc(&self) {
        self.bar.inc(1);
    }

    /// Ends the stage and removes its bar.
    pub fn finish(mut self) {
        self.end();
    }

    fn end(&mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
        if let Some(h) = self.shower.take() {
            let _ = h.join();
        }
        self.bar.finish_and_clear();
    }
}

impl Drop for Stage {
    fn drop(&mut self) {
        // An error path drops the stage early: the bar must not outlive it.
        self.end();
    }
}
