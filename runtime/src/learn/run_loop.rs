//! The one training loop, for every trainer (PPO, and CEM for TrajOpt-Rew): iterate until the
//! stopping rule passes the success threshold, the time limit or the iteration cap; append each
//! iteration's typed row to `metrics.csv`; report progress to the caller; checkpoint every
//! `checkpoint_every` iterations, on reaching the threshold, and at the end.
//!
//! The stopping rules ([`Stopping`]) live here, the same for every trainer. Every
//! [`Stopping::eval_every`] iterations (5 under the window rules, 10 under the paper's) the
//! rule's evaluation runs:
//! - `GreedyWindow`: one greedy episode per training env; the run stops when the last
//!   [`EVAL_WINDOW`](crate::learn::train::EVAL_WINDOW) such episodes pass the threshold;
//! - `Confirmed` (the default): the same window, and when it passes, a confirmation of at least
//!   `episodes` greedy episodes on fresh evaluation seeds, judged at the episode's end as the
//!   final evaluation judges; the run stops only when the confirmation passes too. Both count in
//!   the wall clock, so a noisy high costs time instead of ending the run;
//! - `CheckpointEval` (the paper's): the checkpoint evaluated on `envs` × `episodes` fresh
//!   episodes, not counted in the wall clock.

use std::io::Write;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::learn::eval::EvalResult;
use crate::learn::train::{
    IterationMetrics, IterationProgress, ProgressDetail, Stopping, TrainError, TrainOptions,
    TrainOutcome, io, open_metrics,
};
use crate::world::EnvConfig;

/// What the stopping rules have found so far, kept in the checkpoint (a resumed run that had
/// passed stays passed).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct StopRecord {
    /// The last checkpoint evaluation's success rate (`Stopping::CheckpointEval`).
    #[serde(default)]
    pub checkpoint_eval: Option<f64>,
    /// The last confirmation's success rate (`Stopping::Confirmed`), and the episodes it ran.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confirmed: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confirmed_episodes: Option<usize>,
}

/// What the loop needs of a trainer.
pub(crate) trait Iterate {
    /// Iterations done so far, the training seconds they took and their env steps.
    fn progress_so_far(&self) -> (u64, f64, u64);
    /// One iteration, without the stopping rule's evaluations.
    fn iterate_once(&mut self, options: &TrainOptions) -> Result<IterationMetrics, TrainError>;
    /// One greedy episode per training env from evaluation seeds, judged by `judge` (the rule's
    /// [`Stopping::window_judge`]); the outcomes join the window of the last
    /// [`EVAL_WINDOW`](crate::learn::train::EVAL_WINDOW), whose success rate it returns.
    /// Counted in `wall_s`.
    fn window_evaluation(&mut self, judge: crate::transfer::Judge) -> Result<f64, TrainError>;
    /// The window's success rate and its episodes; `None` before the first evaluation.
    fn window(&self) -> Option<(f64, usize)>;
    /// `rounds` greedy episodes on each of `envs` fresh envs (the training's count when `None`)
    /// from the evaluation seeds of `seed`, success judged at the episode's end (as the final
    /// evaluation judges); with `sequential` (a threshold), it stops after the round that
    /// decides the rate against it ([`crate::learn::eval::decided`]). Not counted in `wall_s`.
    fn fresh_evaluation(
        &mut self,
        envs: Option<usize>,
        rounds: usize,
        seed: u64,
        sequential: Option<f64>,
    ) -> Result<EvalResult, TrainError>;
    /// Adds `seconds` to the training's wall clock.
    fn add_wall_s(&mut self, seconds: f64);
    /// Training envs.
    fn num_envs(&self) -> usize;
    fn stop_record(&self) -> StopRecord;
    fn set_stop_record(&mut self, record: StopRecord);
    /// No iteration beyond this one.
    fn iteration_cap(&self, options: &TrainOptions) -> u64;
    /// The trainer's own figures for the progress line.
    fn detail(&self, metrics: &IterationMetrics) -> ProgressDetail;
    fn checkpoint(&self) -> Result<(), TrainError>;
    fn run_dir(&self) -> &std::path::Path;
    /// The variant it trains (its success threshold, how often to checkpoint).
    fn config(&self) -> &EnvConfig;
    /// Control steps of an episode (where an at-the-end judgement judges).
    fn horizon(&self) -> u32 {
        crate::learn::episodes::episode_horizon(self.config())
    }
    /// The success rate the rule must reach, and the iterations between checkpoints.
    fn schedule(&self) -> (f64, u64) {
        let train = &self.config().train;
        (
            train.success_threshold,
            u64::from(train.checkpoint_every.max(1)),
        )
    }
}

/// The seeds of the confirmation after iteration `iteration` (the evaluation seeds of
/// `CONFIRM_SEED + iteration`): fresh for every confirmation, and apart from the final
/// evaluation's (seed 0) and the checkpoint evaluations'.
pub const CONFIRM_SEED: u64 = 0xC0_0000;

/// The learner of a fresh evaluation of `config`'s variant: `envs` envs of their own, success
/// judged at the episode's end (as the final evaluation judges), on `threads` threads.
pub(crate) fn fresh_learner(
    config: &EnvConfig,
    envs: usize,
    threads: Option<usize>,
) -> Result<crate::learn::episodes::Learner, crate::error::BuildError> {
    let judge = crate::transfer::Judge::at_end(crate::learn::episodes::episode_horizon(config));
    let context = crate::env::EnvContext::new(config)?.with_judge(judge);
    crate::learn::episodes::Learner::with_context(config, context, envs.max(1), threads)
}

/// The rounds of `envs` envs that make at least `episodes` episodes.
pub fn rounds_for(episodes: usize, envs: usize) -> usize {
    episodes.max(1).div_ceil(envs.max(1))
}

/// Whether the rule has passed `threshold` by what `record` and the window hold.
fn passed(trainer: &impl Iterate, stopping: Stopping, threshold: f64) -> bool {
    let record = trainer.stop_record();
    match stopping {
        Stopping::GreedyWindow => trainer.window().is_some_and(|(r, _)| r >= threshold),
        Stopping::Confirmed { .. } => record.confirmed.is_some_and(|r| r >= threshold),
        Stopping::CheckpointEval { .. } => record.checkpoint_eval.is_some_and(|r| r >= threshold),
    }
}

/// The success rate the rule reads now: the window's, or once a confirmation has passed, the
/// confirmation's; the last checkpoint evaluation's.
fn stopping_rate(trainer: &impl Iterate, stopping: Stopping, threshold: f64) -> Option<f64> {
    let record = trainer.stop_record();
    match stopping {
        Stopping::GreedyWindow => trainer.window().map(|(r, _)| r),
        Stopping::Confirmed { .. } if passed(trainer, stopping, threshold) => record.confirmed,
        Stopping::Confirmed { .. } => trainer.window().map(|(r, _)| r),
        Stopping::CheckpointEval { .. } => record.checkpoint_eval,
    }
}

/// The rule's evaluation after iteration `m.iteration`, written into `m`.
fn evaluate_rule(
    trainer: &mut impl Iterate,
    stopping: Stopping,
    threshold: f64,
    m: &mut IterationMetrics,
) -> Result<(), TrainError> {
    m.stopping_rule = Some(stopping.name());
    let mut record = trainer.stop_record();
    match stopping {
        Stopping::GreedyWindow | Stopping::Confirmed { .. } => {
            let rate = trainer.window_evaluation(stopping.window_judge(trainer.horizon()))?;
            m.eval_success_rate = Some(rate);
            m.stopping_episodes = trainer.window().map(|(_, n)| n);
            if let Stopping::Confirmed { episodes } = stopping
                && rate >= threshold
            {
                let started = Instant::now();
                let rounds = rounds_for(episodes, trainer.num_envs());
                let seed = CONFIRM_SEED + m.iteration;
                let result = trainer.fresh_evaluation(None, rounds, seed, Some(threshold))?;
                trainer.add_wall_s(started.elapsed().as_secs_f64());
                m.confirm_success_rate = Some(result.success_rate);
                m.stopping_episodes = Some(result.episodes);
                record.confirmed = Some(result.success_rate);
                record.confirmed_episodes = Some(result.episodes);
            }
        }
        Stopping::CheckpointEval { envs, episodes } => {
            let seed = 0xC4EC ^ m.iteration;
            let result = trainer.fresh_evaluation(Some(envs), episodes, seed, None)?;
            m.eval_success_rate = Some(result.success_rate);
            m.stopping_episodes = Some(result.episodes);
            record.checkpoint_eval = Some(result.success_rate);
        }
    }
    trainer.set_stop_record(record);
    m.wall_s = trainer.progress_so_far().1;
    Ok(())
}

/// Runs `trainer` as the module says.
pub(crate) fn run_loop(
    trainer: &mut impl Iterate,
    options: &TrainOptions,
) -> Result<TrainOutcome, TrainError> {
    let metrics_path = trainer.run_dir().join("metrics.csv");
    let (iteration, _, _) = trainer.progress_so_far();
    let mut metrics = open_metrics(&metrics_path, iteration)?;
    let (threshold, every) = trainer.schedule();
    let cap = trainer.iteration_cap(options);
    let stopping = options.stopping;
    let mut reached = passed(trainer, stopping, threshold);
    loop {
        let (iteration, wall_s, _) = trainer.progress_so_far();
        if reached || wall_s >= options.time_limit_s || iteration >= cap {
            break;
        }
        let mut m = trainer.iterate_once(options)?;
        if m.iteration.is_multiple_of(stopping.eval_every()) {
            evaluate_rule(trainer, stopping, threshold, &mut m)?;
            reached = passed(trainer, stopping, threshold);
        }
        writeln!(metrics, "{}", m.csv()).map_err(io("write", &metrics_path))?;
        metrics.flush().map_err(io("write", &metrics_path))?;
        options.progress.report(&IterationProgress {
            iteration: m.iteration,
            wall_s: m.wall_s,
            time_limit_s: options.time_limit_s,
            env_steps: m.env_steps,
            success_rate: m.window_success_rate,
            stopping_rate: stopping_rate(trainer, stopping, threshold),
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
        success_rate: stopping_rate(trainer, stopping, threshold).unwrap_or(0.0),
        reached_threshold: reached,
        stopping,
        window_success_rate: trainer.window().map(|(r, _)| r),
        stop: trainer.stop_record(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::eval::{decided, result_of};
    use crate::learn::train::EVAL_WINDOW;
    use crate::transfer::Judge;

    /// A trainer whose window evaluations and fresh evaluations return scripted rates: the
    /// rules' logic without physics.
    struct Scripted {
        dir: tempfile::TempDir,
        iteration: u64,
        wall_s: f64,
        /// The window's rate after each window evaluation, in turn (the last repeats).
        windows: Vec<f64>,
        window: Option<f64>,
        /// Every fresh evaluation's rate.
        fresh: f64,
        fresh_calls: Vec<(Option<usize>, usize, u64)>,
        /// How each window evaluation was asked to judge.
        window_judges: Vec<Judge>,
        record: StopRecord,
    }

    impl Scripted {
        fn new(windows: &[f64], fresh: f64) -> Self {
            Scripted {
                dir: tempfile::tempdir().expect("tempdir"),
                iteration: 0,
                wall_s: 0.0,
                windows: windows.to_vec(),
                window: None,
                fresh,
                fresh_calls: Vec::new(),
                window_judges: Vec::new(),
                record: StopRecord::default(),
            }
        }
    }

    impl Iterate for Scripted {
        fn progress_so_far(&self) -> (u64, f64, u64) {
            (self.iteration, self.wall_s, self.iteration * 100)
        }
        fn iterate_once(&mut self, _: &TrainOptions) -> Result<IterationMetrics, TrainError> {
            self.iteration += 1;
            self.wall_s += 1.0;
            Ok(IterationMetrics {
                iteration: self.iteration,
                wall_s: self.wall_s,
                ..IterationMetrics::default()
            })
        }
        fn window_evaluation(&mut self, judge: Judge) -> Result<f64, TrainError> {
            self.window_judges.push(judge);
            // The n-th window evaluation reads the n-th scripted rate.
            let at = self.window_judges.len() - 1;
            let rate = self.windows[at.min(self.windows.len() - 1)];
            self.window = Some(rate);
            Ok(rate)
        }
        fn window(&self) -> Option<(f64, usize)> {
            self.window.map(|r| (r, EVAL_WINDOW))
        }
        fn fresh_evaluation(
            &mut self,
            envs: Option<usize>,
            rounds: usize,
            seed: u64,
            sequential: Option<f64>,
        ) -> Result<EvalResult, TrainError> {
            self.fresh_calls.push((envs, rounds, seed));
            // Round by round, as the evaluation runs: a sequential one stops once it is decided.
            let per_round = envs.unwrap_or(64);
            let mut result = result_of(0, 0, 0.0);
            for round in 1..=rounds {
                let n = round * per_round;
                let successes = (self.fresh * n as f64).round() as usize;
                result = result_of(successes, n, 0.0);
                if sequential.is_some_and(|t| decided(successes, n, t)) {
                    break;
                }
            }
            Ok(result)
        }
        fn add_wall_s(&mut self, seconds: f64) {
            self.wall_s += seconds;
        }
        fn num_envs(&self) -> usize {
            64
        }
        fn stop_record(&self) -> StopRecord {
            self.record
        }
        fn set_stop_record(&mut self, record: StopRecord) {
            self.record = record;
        }
        fn iteration_cap(&self, options: &TrainOptions) -> u64 {
            options.max_iterations.unwrap_or(u64::MAX)
        }
        fn detail(&self, _: &IterationMetrics) -> ProgressDetail {
            ProgressDetail::Cem { mean_std: 0.0 }
        }
        fn checkpoint(&self) -> Result<(), TrainError> {
            Ok(())
        }
        fn run_dir(&self) -> &std::path::Path {
            self.dir.path()
        }
        fn config(&self) -> &EnvConfig {
            unreachable!("the schedule is scripted")
        }
        fn schedule(&self) -> (f64, u64) {
            (0.8, 1000)
        }
        fn horizon(&self) -> u32 {
            20
        }
    }

    fn options(stopping: Stopping, max_iterations: u64) -> TrainOptions {
        TrainOptions {
            seed: 0,
            time_limit_s: 1e9,
            max_iterations: Some(max_iterations),
            envs: None,
            threads: None,
            progress: Default::default(),
            stopping,
            episode_end: Default::default(),
        }
    }

    fn metrics_rows(trainer: &Scripted) -> Vec<Vec<String>> {
        let text = std::fs::read_to_string(trainer.dir.path().join("metrics.csv")).unwrap();
        text.lines()
            .map(|l| l.split(',').map(str::to_owned).collect())
            .collect()
    }

    #[test]
    fn the_greedy_window_stops_on_a_noisy_pass_that_the_confirmation_refuses() {
        // The window passes at its first evaluation (0.85), but the policy is a 62.5 % policy.
        let windows = [0.85, 0.7, 0.9, 0.75];
        let mut lenient = Scripted::new(&windows, 0.625);
        let outcome = run_loop(&mut lenient, &options(Stopping::GreedyWindow, 40)).unwrap();
        assert!(outcome.reached_threshold);
        assert_eq!(outcome.iterations, 5, "stops at the first window pass");
        assert!(lenient.fresh_calls.is_empty());
        assert_eq!(
            lenient.window_judges,
            vec![Judge::AnyStep],
            "judged like training"
        );

        let mut honest = Scripted::new(&windows, 0.625);
        let rule = Stopping::Confirmed { episodes: 512 };
        let outcome = run_loop(&mut honest, &options(rule, 40)).unwrap();
        assert!(!outcome.reached_threshold, "{outcome:?}");
        assert_eq!(outcome.iterations, 40);
        // A window evaluation every 5 iterations; one confirmation per window pass (iterations
        // 5 and 15), 8 rounds of 64 envs each, on seeds never used twice.
        assert_eq!(
            honest.fresh_calls,
            vec![(None, 8, CONFIRM_SEED + 5), (None, 8, CONFIRM_SEED + 15)]
        );
        // Judged as the confirmation judges: at the end, after the settle.
        assert!(
            honest.window_judges.len() == 8,
            "{:?}",
            honest.window_judges
        );
        assert!(
            honest
                .window_judges
                .iter()
                .all(|j| matches!(j, Judge::AtEnd { settle: true, .. })),
            "{:?}",
            honest.window_judges
        );
        // Sequential: 80 % is out of reach of 80 successes in 128 episodes, so each
        // confirmation stops after its second round.
        assert_eq!(honest.record.confirmed, Some(0.625));
        assert_eq!(honest.record.confirmed_episodes, Some(128));
        // The window's rate, not the refused confirmation's, is what the rule reads now.
        assert_eq!(outcome.success_rate, 0.75);

        let header = metrics_header();
        let rows = metrics_rows(&honest);
        let column = |name: &str| header.iter().position(|h| h == name).unwrap();
        let row5 = &rows[5];
        assert_eq!(row5[column("stopping_rule")], "confirmed");
        assert_eq!(row5[column("eval_success_rate")], "0.8500");
        assert_eq!(row5[column("confirm_success_rate")], "0.6250");
        assert_eq!(row5[column("stopping_episodes")], "128");
        assert_eq!(
            rows[6][column("stopping_rule")],
            "",
            "no evaluation between"
        );
        let row10 = &rows[10];
        assert_eq!(
            row10[column("confirm_success_rate")],
            "",
            "no pass, no confirmation"
        );
        assert_eq!(row10[column("stopping_episodes")], EVAL_WINDOW.to_string());
        assert!(rows.iter().all(|r| r.len() == header.len()));
    }

    /// A run whose window passes at its second evaluation (iteration 10) and whose
    /// confirmations score `fresh`, under the confirmed rule with `episodes`.
    fn confirmed_run(fresh: f64, episodes: usize) -> (Scripted, TrainOutcome) {
        let mut trainer = Scripted::new(&[0.5, 0.82], fresh);
        let rule = Stopping::Confirmed { episodes };
        let outcome = run_loop(&mut trainer, &options(rule, 100)).unwrap();
        assert!(outcome.reached_threshold);
        assert_eq!(outcome.iterations, 10);
        assert_eq!(outcome.success_rate, trainer.record.confirmed.unwrap());
        (trainer, outcome)
    }

    #[test]
    fn a_confirmed_pass_stops_the_run_and_counts_in_the_wall_clock() {
        let (mut trainer, outcome) = confirmed_run(0.81, 500);
        // 500 episodes on 64 envs: 8 rounds (512 episodes), all of them run: 81 % neither puts
        // 80 % out of reach nor assures it.
        assert_eq!(trainer.fresh_calls, vec![(None, 8, CONFIRM_SEED + 10)]);
        assert_eq!(trainer.record.confirmed_episodes, Some(512));
        assert!(outcome.wall_s >= 10.0);
        // A resumed run that had passed stays passed: no further iteration.
        let rule = Stopping::Confirmed { episodes: 500 };
        let again = run_loop(&mut trainer, &options(rule, 100)).unwrap();
        assert!(again.reached_threshold);
        assert_eq!(again.iterations, 10);
    }

    #[test]
    fn a_clearly_passing_confirmation_stops_once_its_pass_is_assured() {
        let (trainer, _) = confirmed_run(0.95, 512);
        // 122 of 128: the Wilson interval at 3 sigma, [0.857, 0.984], is above 80 %.
        assert_eq!(trainer.record.confirmed_episodes, Some(128));
    }

    #[test]
    fn the_checkpoint_rule_reads_its_own_evaluation_of_every_checkpoint() {
        let mut trainer = Scripted::new(&[0.99], 0.5);
        let rule = Stopping::CheckpointEval {
            envs: 256,
            episodes: 10,
        };
        let outcome = run_loop(&mut trainer, &options(rule, 20)).unwrap();
        assert!(
            !outcome.reached_threshold,
            "the window is not what it reads"
        );
        assert_eq!(
            trainer.fresh_calls,
            vec![(Some(256), 10, 0xC4EC ^ 10), (Some(256), 10, 0xC4EC ^ 20)]
        );
        assert_eq!(trainer.window, None, "no window evaluation under this rule");
    }

    fn metrics_header() -> Vec<String> {
        crate::learn::train::METRICS_COLUMNS
            .split(',')
            .map(str::to_owned)
            .collect()
    }
}
