//! The one training loop, for every trainer (PPO, and CEM for TrajOpt-Rew): iterate until the
//! stopping rule passes the success threshold, the time limit or the iteration cap; append each
//! iteration's typed row to `metrics.csv`; report progress to the caller; checkpoint every
//! `checkpoint_every` iterations, on reaching the threshold, and at the end.

use std::io::Write;

use crate::learn::train::{
    IterationMetrics, IterationProgress, ProgressDetail, TrainError, TrainOptions, TrainOutcome,
    io, open_metrics,
};
use crate::world::EnvConfig;

/// What the loop needs of a trainer.
pub(crate) trait Iterate {
    /// Iterations done so far, the training seconds they took and their env steps.
    fn progress_so_far(&self) -> (u64, f64, u64);
    /// One iteration, with the stopping rule's evaluation when one is due
    /// (`eval_success_rate` is then set).
    fn iterate_once(&mut self, options: &TrainOptions) -> Result<IterationMetrics, TrainError>;
    /// The stopping rule's current success rate.
    fn stopping_rate(&self, options: &TrainOptions) -> Option<f64>;
    /// No iteration beyond this one.
    fn iteration_cap(&self, options: &TrainOptions) -> u64;
    /// The trainer's own figures for the progress line.
    fn detail(&self, metrics: &IterationMetrics) -> ProgressDetail;
    fn checkpoint(&self) -> Result<(), TrainError>;
    fn run_dir(&self) -> &std::path::Path;
    /// The variant it trains (its success threshold, how often to checkpoint).
    fn config(&self) -> &EnvConfig;
    /// The success rate a finished run reports.
    fn final_success_rate(&self) -> f64;
}

/// Runs `trainer` as the module says.
pub(crate) fn run_loop(
    trainer: &mut impl Iterate,
    options: &TrainOptions,
) -> Result<TrainOutcome, TrainError> {
    let metrics_path = trainer.run_dir().join("metrics.csv");
    let (iteration, _, _) = trainer.progress_so_far();
    let mut metrics = open_metrics(&metrics_path, iteration)?;
    let train = &trainer.config().train;
    let (threshold, every) = (
        train.success_threshold,
        u64::from(train.checkpoint_every.max(1)),
    );
    let cap = trainer.iteration_cap(options);
    let mut reached = trainer
        .stopping_rate(options)
        .is_some_and(|r| r >= threshold);
    loop {
        let (iteration, wall_s, _) = trainer.progress_so_far();
        if reached || wall_s >= options.time_limit_s || iteration >= cap {
            break;
        }
        let m = trainer.iterate_once(options)?;
        writeln!(metrics, "{}", m.csv()).map_err(io("write", &metrics_path))?;
        metrics.flush().map_err(io("write", &metrics_path))?;
        reached = m.eval_success_rate.is_some_and(|r| r >= threshold);
        options.progress.report(&IterationProgress {
            iteration: m.iteration,
            wall_s: m.wall_s,
            time_limit_s: options.time_limit_s,
            env_steps: m.env_steps,
            success_rate: m.window_success_rate,
            stopping_rate: trainer.stopping_rate(options),
            threshold,
            detail: trainer.detail(&m),
        });
        if m.iteration.is_multiple_of(every) || reached {
            trainer.checkpoint()?;
        }
    }
    trainer.checkpoint()?;
    let (iterations, wall_s, env_steps) = trainer.progress_so_far();
    Ok(TrainOutcome {
        iterations,
        env_steps,
        wall_s,
        success_rate: trainer.final_success_rate(),
        reached_threshold: reached,
    })
}
