//! Progress of a long command, drawn where it runs: a live bar on a terminal (indicatif), one
//! plain line every few seconds on a pipe or into a file (a log, a Slurm output), or nothing
//! with `--quiet`. The library reports its iterations as values
//! ([`IterationProgress`]); only the binary draws.

use std::io::{IsTerminal, Write};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use zerobot_runtime::learn::train::{IterationProgress, ProgressDetail, ProgressSink};

/// Seconds between two plain lines.
pub const LINE_EVERY: Duration = Duration::from_secs(5);

/// How progress is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Bar,
    Lines(Duration),
    Quiet,
}

impl Mode {
    /// A bar when stderr is a terminal, else lines every [`LINE_EVERY`]; nothing when `quiet`.
    pub fn for_stderr(quiet: bool) -> Mode {
        if quiet {
            Mode::Quiet
        } else if std::io::stderr().is_terminal() {
            Mode::Bar
        } else {
            Mode::Lines(LINE_EVERY)
        }
    }
}

/// A training run's progress display.
pub struct TrainProgress {
    bar: Option<ProgressBar>,
    lines: Option<Mutex<Lines>>,
}

struct Lines {
    every: Duration,
    last: Option<Instant>,
    pending: Option<IterationProgress>,
}

impl TrainProgress {
    pub fn new(mode: Mode) -> std::sync::Arc<TrainProgress> {
        let (bar, lines) = match mode {
            Mode::Bar => {
                let bar = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::stderr());
                bar.set_style(
                    ProgressStyle::with_template("{bar:24.cyan/blue} {msg}")
                        .unwrap_or_else(|_| ProgressStyle::default_bar())
                        .progress_chars("█▉·"),
                );
                (Some(bar), None)
            }
            Mode::Lines(every) => (
                None,
                Some(Mutex::new(Lines {
                    every,
                    last: None,
                    pending: None,
                })),
            ),
            Mode::Quiet => (None, None),
        };
        std::sync::Arc::new(TrainProgress { bar, lines })
    }

    /// The sink a trainer reports into.
    pub fn sink(self: &std::sync::Arc<Self>) -> ProgressSink {
        if self.bar.is_none() && self.lines.is_none() {
            return ProgressSink::none();
        }
        let me = std::sync::Arc::clone(self);
        ProgressSink::new(move |p| me.report(p))
    }

    fn report(&self, p: &IterationProgress) {
        if let Some(bar) = &self.bar {
            let fraction = (p.wall_s / p.time_limit_s.max(1e-9)).clamp(0.0, 1.0);
            bar.set_position((fraction * 1000.0) as u64);
            bar.set_message(line(p));
        }
        if let Some(lines) = &self.lines {
            let Ok(mut lines) = lines.lock() else { return };
            let due = lines.last.is_none_or(|t| t.elapsed() >= lines.every);
            if due {
                lines.last = Some(Instant::now());
                lines.pending = None;
                let mut err = std::io::stderr().lock();
                let _ = writeln!(err, "{}", line(p));
            } else {
                lines.pending = Some(p.clone());
            }
        }
    }

    /// Ends the display: the bar is cleared; a log gets the last iteration if its line is
    /// still pending.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
        if let Some(lines) = &self.lines
            && let Ok(mut lines) = lines.lock()
            && let Some(p) = lines.pending.take()
        {
            let _ = writeln!(std::io::stderr().lock(), "{}", line(&p));
        }
    }
}

/// Progress of a count of known size (an evaluation's rounds, a simulation's steps): a bar on a
/// terminal, one line every few seconds elsewhere (and the last one at the end), nothing quiet.
pub struct CountProgress {
    bar: Option<ProgressBar>,
    every: Option<Duration>,
    last: Option<Instant>,
    pending: Option<String>,
    started: Instant,
    label: String,
    total: u64,
}

impl CountProgress {
    pub fn new(mode: Mode, label: &str, total: u64) -> CountProgress {
        let bar = (mode == Mode::Bar).then(|| {
            let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
            bar.set_style(
                ProgressStyle::with_template(
                    "{prefix} {bar:24.cyan/blue} {pos}/{len} {msg} (ETA {eta})",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("█▉·"),
            );
            bar.set_prefix(label.to_owned());
            bar
        });
        CountProgress {
            bar,
            every: match mode {
                Mode::Lines(every) => Some(every),
                _ => None,
            },
            last: None,
            pending: None,
            started: Instant::now(),
            label: label.to_owned(),
            total,
        }
    }

    /// `done` of the total are done; `message` says how it goes.
    pub fn report(&mut self, done: u64, message: &str) {
        if let Some(bar) = &self.bar {
            bar.set_position(done);
            bar.set_message(message.to_owned());
        }
        let Some(every) = self.every else { return };
        let text = self.line(done, message);
        if self.last.is_none_or(|t| t.elapsed() >= every) {
            self.last = Some(Instant::now());
            self.pending = None;
            let _ = writeln!(std::io::stderr().lock(), "{text}");
        } else {
            self.pending = Some(text);
        }
    }

    fn line(&self, done: u64, message: &str) -> String {
        let elapsed = self.started.elapsed().as_secs_f64();
        let eta = if done > 0 && done < self.total {
            format!(
                ", ETA {:.0} s",
                elapsed / done as f64 * (self.total - done) as f64
            )
        } else {
            String::new()
        };
        format!(
            "{} {done}/{}  {message}  ({elapsed:.1} s{eta})",
            self.label, self.total
        )
    }

    /// Ends the display: the bar is cleared; a log gets the last report if it is pending.
    pub fn finish(&mut self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
        if let Some(text) = self.pending.take() {
            let _ = writeln!(std::io::stderr().lock(), "{text}");
        }
    }
}

/// One iteration as a line: time, iteration, steps, success, the stopping rule's figure, and
/// the algorithm's own.
pub fn line(p: &IterationProgress) -> String {
    let stopping = p
        .stopping_rate
        .map_or("  –  ".to_owned(), |g| format!("{:>5.1}%", g * 100.0));
    let left = (p.time_limit_s - p.wall_s).max(0.0);
    let head = format!(
        "{:>6.1}/{:.0} s  it {:>4}  {:>9} steps  success {:>5.1}%",
        p.wall_s,
        p.time_limit_s,
        p.iteration,
        p.env_steps,
        p.success_rate * 100.0
    );
    let tail = match p.detail {
        ProgressDetail::Ppo {
            mean_return,
            valid_contacts,
        } => format!(
            "greedy {stopping} (goal {:.0}%)  return {mean_return:>8.3}  valid {:>5.1}%",
            p.threshold * 100.0,
            valid_contacts * 100.0
        ),
        ProgressDetail::Cem { mean_std } => format!(
            "open-loop {stopping} (goal {:.0}%)  σ {mean_std:.3}",
            p.threshold * 100.0
        ),
    };
    format!("{head}  {tail}  ≤{left:.0} s left")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(iteration: u64, wall_s: f64) -> IterationProgress {
        IterationProgress {
            iteration,
            wall_s,
            time_limit_s: 400.0,
            env_steps: iteration * 1000,
            success_rate: 0.5,
            stopping_rate: (iteration >= 10).then_some(0.625),
            threshold: 0.8,
            detail: ProgressDetail::Ppo {
                mean_return: -1.5,
                valid_contacts: 0.25,
            },
        }
    }

    #[test]
    fn a_line_says_time_iteration_success_and_what_is_left() {
        assert_eq!(
            line(&at(10, 12.5)),
            "  12.5/400 s  it   10      10000 steps  success  50.0%  greedy  62.5% (goal 80%)  return   -1.500  valid  25.0%  ≤388 s left"
        );
        assert!(line(&at(3, 1.0)).contains("greedy   –   (goal 80%)"));
    }
}
