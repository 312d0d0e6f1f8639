//! A progress bar on stderr for runs that take over a second, only on a terminal.

use std::io::IsTerminal;
use std::ops::ControlFlow;
use std::time::{Duration, Instant};

use frw_core::channels::Sample;
use frw_core::channels::Sink;
use frw_core::simulate::Simulation;
use frw_io::scenario_file::ScenarioFile;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Watches a run's samples; shows a bar once the run has taken a second.
#[derive(Debug)]
pub struct Progress {
    total: u64,
    done: u64,
    start: Instant,
    bar: Option<ProgressBar>,
    label: String,
}

impl Progress {
    /// `total` samples expected.
    pub fn new(total: u64, label: &str) -> Self {
        Progress {
            total,
            done: 0,
            start: Instant::now(),
            bar: None,
            label: label.to_string(),
        }
    }

    /// The bar of a prepared run of `sf`.
    pub fn of(sf: &ScenarioFile, sim: &Simulation) -> Self {
        Progress::new(
            sim.steps / sim.decimation + 1,
            &sf.path.display().to_string(),
        )
    }
}

/// The bar is cleared once its run is over.
impl Drop for Progress {
    fn drop(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
    }
}

impl Sink for Progress {
    fn record(&mut self, _: &Sample) -> ControlFlow<()> {
        self.done += 1;
        if self.done.is_multiple_of(512) {
            if self.bar.is_none()
                && self.start.elapsed() > Duration::from_secs(1)
                && std::io::stderr().is_terminal()
            {
                let b =
                    ProgressBar::with_draw_target(Some(self.total), ProgressDrawTarget::stderr());
                b.set_style(
                    ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} samples, eta {eta}")
                        .unwrap_or_else(|_| ProgressStyle::default_bar()),
                );
                b.set_message(self.label.clone());
                self.bar = Some(b);
            }
            if let Some(b) = &self.bar {
                b.set_position(self.done);
            }
        }
        ControlFlow::Continue(())
    }
}

/// A spinner on stderr for work without a sample count (only on a terminal).
pub fn spinner(label: &str) -> Option<ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let b = ProgressBar::new_spinner();
    b.set_message(label.to_string());
    b.enable_steady_tick(Duration::from_millis(120));
    Some(b)
}
