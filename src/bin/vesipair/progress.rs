//! Progress bars with an ETA for the long commands, and the observers that drive them.

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use vesipair::log::writer::Recorder;
use vesipair::sim::{Observer, ObserverError, RelaxWindow, State, StepReport};

pub(crate) fn bar(quiet: bool, len: u64, template: &str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template(template)
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb
}

/// The relaxation's bar: the share of the way from the first window's distance to steady
/// tank-treading to the tolerances, on a log scale (`RelaxWindow::progress`).
pub(crate) struct RelaxProgress {
    pub(crate) bar: ProgressBar,
}

impl Observer for RelaxProgress {
    fn observe(&mut self, _state: &State, report: &StepReport) -> Result<(), ObserverError> {
        if report.step % 20 == 0 {
            self.bar.set_message(format!(
                "step {} | {:.1} ms/step",
                report.step,
                report.timings.total() * 1e3
            ));
        }
        Ok(())
    }

    fn relax_window(&mut self, window: &RelaxWindow) {
        self.bar.set_position((window.progress * 100.0) as u64);
        self.bar.set_message(format!(
            "strain {:.1} | {:.1}× the tolerances",
            window.strain, window.excess
        ));
    }
}

pub(crate) struct RunProgress {
    pub(crate) bar: ProgressBar,
    pub(crate) x0: f64,
}

impl Observer for RunProgress {
    fn observe(&mut self, state: &State, report: &StepReport) -> Result<(), ObserverError> {
        if report.step % 10 == 0 {
            let r = state.r12();
            self.bar
                .set_position(((r.x - self.x0) * 100.0).max(0.0) as u64);
            self.bar.set_message(format!(
                "R12 = ({:.3}, {:.4}, {:.4}) gap {:.3} | {:.1} ms/step",
                r.x,
                r.y,
                r.z,
                report.min_gap,
                report.timings.total() * 1e3
            ));
        }
        Ok(())
    }
}

/// Progress bar and recorder together.
pub(crate) struct RunObservers<'a> {
    pub(crate) progress: RunProgress,
    pub(crate) recorder: &'a mut Recorder,
}

impl Observer for RunObservers<'_> {
    fn observe(&mut self, state: &State, report: &StepReport) -> Result<(), ObserverError> {
        self.progress.observe(state, report)?;
        self.recorder.observe(state, report)
    }
}
