//! Progress bars with an ETA for the long commands, and the observers that drive them.

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use vesipair::log::writer::Recorder;
use vesipair::sim::{Observer, ObserverError, State, StepReport};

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

pub(crate) struct RelaxProgress {
    pub(crate) bar: ProgressBar,
    pub(crate) strain_per_step: f64,
}

impl Observer for RelaxProgress {
    fn observe(&mut self, _state: &State, report: &StepReport) -> Result<(), ObserverError> {
        if report.step % 20 == 0 {
            self.bar
                .set_position((report.step as f64 * self.strain_per_step * 10.0) as u64);
            self.bar.set_message(format!(
                "step {} | {} tension its | {:.1} ms/step",
                report.step,
                report.tension_iterations,
                report.timings.total() * 1e3
            ));
        }
        Ok(())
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
