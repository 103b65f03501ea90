//! TrajOpt-Rew, the paper's trajectory-optimisation baseline: the cross-entropy method over one
//! open-loop sequence of Cartesian end-effector actions, with covariance clamping (every action
//! dimension's standard deviation is kept at least `min_std`) and the gripper–object contact
//! reward next to the goal flow.
//!
//! The sequence has `episode_steps` rows of the Cartesian action (6-D delta and the gripper, each
//! in [−1, 1] and scaled to the step limits as the policies' actions are). Each iteration draws
//! `population` sequences from a diagonal Gaussian around the current mean (member 0 is the mean
//! itself), runs each for one episode from the same initial state (one seed per iteration, so the
//! members are ranked on equal terms, and a new one every iteration, so the mean is fitted to the
//! randomisation over the run), and refits the Gaussian to the `elites` with the highest
//! returns. Every [`Stopping::eval_every`](crate::learn::train::Stopping::eval_every) iterations the mean sequence is run open loop from the
//! evaluation seeds, and the run stops by the same rule as PPO's ([`crate::learn::run_loop`]:
//! by default the last [`EVAL_WINDOW`] of those episodes pass the task's success threshold and
//! a confirmation on fresh seeds passes too), at the time limit, or after `iterations`.
//!
//! What the run learns is the sequence: `checkpoint/cem.json` holds it with the Gaussian, the
//! generator and the counters, written atomically; as with PPO, iterations start from freshly
//! reset envs, so a resumed run repeats the next iteration exactly. The sequence executes open
//! loop: it cannot react to where the object actually is, which is why its success plateaus
//! (the paper's Fig. 6).

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};
use zerobot_plan::CemConfig;

use crate::env::Action;
use crate::error::{BuildError, EnvError};
use crate::learn::episodes::{EpisodeObserver, Learner, Unobserved};
use crate::learn::eval::{
    EVAL_SEED_BASE, EvalHooks, EvalResult, eval_seeds, result_of, round_outcomes,
};
use crate::learn::run_loop::{Iterate, StopRecord, fresh_learner, run_loop};
use crate::learn::train::{
    EVAL_WINDOW, IterationMetrics, ProgressDetail, SUCCESS_WINDOW, TrainError, TrainOptions,
    TrainOutcome, checkpoint_dir, io, push_outcomes, success_share, write_atomic,
};
use crate::math::SplitMix64;
use crate::world::EnvConfig;

/// The sampling distribution's initial standard deviation, per action dimension (of [−1, 1]).
pub const INITIAL_STD: f32 = 0.5;
/// The checkpoint's file in `checkpoint/`.
pub const CHECKPOINT_FILE: &str = "cem.json";

/// Everything a CEM run is between two iterations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CemState {
    pub seed: u64,
    pub iteration: u64,
    pub env_steps: u64,
    pub episodes: u64,
    pub wall_s: f64,
    /// The sampling generator's state.
    pub rng: u64,
    /// Rows of the open-loop sequence: `steps` × `action_size`, row-major, in [−1, 1].
    pub steps: usize,
    pub action_size: usize,
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
    /// Outcomes of the most recent population episodes, at most [`SUCCESS_WINDOW`].
    pub recent: VecDeque<bool>,
    /// Outcomes of the last open-loop evaluations of the mean, at most [`EVAL_WINDOW`].
    pub greedy: VecDeque<bool>,
    /// What the stopping rule's evaluations found.
    #[serde(flatten)]
    pub stop: StopRecord,
}

impl CemState {
    pub fn greedy_success_rate(&self) -> Option<f64> {
        success_share(&self.greedy)
    }

    fn window_success_rate(&self) -> f64 {
        success_share(&self.recent).unwrap_or(0.0)
    }
}

/// One sequence's episode.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SequenceOutcome {
    pub episode_return: f64,
    pub success: bool,
    pub steps: usize,
    pub nan_reset: bool,
    pub workspace_reset: bool,
}

/// Runs one episode per env, env `i` from `seeds[i]`, executing `sequences[i]` open loop (one
/// row per control step) until the episode ends or the sequence does.
pub fn run_sequences(
    learner: &mut Learner,
    seeds: &[u64],
    sequences: &[&[f32]],
) -> Result<Vec<SequenceOutcome>, EnvError> {
    run_sequences_observed(learner, seeds, sequences, &mut Unobserved)
}

/// [`run_sequences`], with `observer` told of the start and every step.
pub fn run_sequences_observed(
    learner: &mut Learner,
    seeds: &[u64],
    sequences: &[&[f32]],
    observer: &mut dyn EpisodeObserver,
) -> Result<Vec<SequenceOutcome>, EnvError> {
    let n = learner.num_envs();
    learner.vec_env.reset(seeds)?;
    observer.started(&learner.vec_env);
    let a = learner.action_size;
    let mut outcomes = vec![SequenceOutcome::default(); n];
    let mut active = vec![true; n];
    for t in 0..learner.episode_steps as usize {
        let actions: Vec<Option<Action>> = (0..n)
            .map(|i| {
                let row = sequences.get(i)?.get(t * a..(t + 1) * a)?;
                active[i].then(|| learner.action(i, row, None))
            })
            .collect();
        if actions.iter().all(Option::is_none) {
            break;
        }
        let result = learner.vec_env.step_masked(&actions)?;
        let live: Vec<usize> = (0..n).filter(|&i| actions[i].is_some()).collect();
        observer.stepped(&learner.vec_env, &live, &result);
        for i in (0..n).filter(|&i| actions[i].is_some()) {
            let outcome = &mut outcomes[i];
            outcome.episode_return += f64::from(result.rewards[i]);
            outcome.steps += 1;
            if result.dones[i] {
                active[i] = false;
                outcome.success = result.infos.successes[i];
                outcome.nan_reset = result.infos.nan_resets[i];
                outcome.workspace_reset = result.infos.workspace_resets[i];
            }
        }
    }
    Ok(outcomes)
}

/// The indices of the `elites` highest returns, best first (ties: the lower index first).
pub fn elite_indices(returns: &[f64], elites: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..returns.len()).collect();
    order.sort_by(|&x, &y| returns[y].total_cmp(&returns[x]).then(x.cmp(&y)));
    order.truncate(elites.clamp(1, returns.len().max(1)));
    order
}

/// The diagonal Gaussian fitted to `members` (rows of equal length): the mean, and the standard
/// deviation clamped from below at `min_std`.
pub fn refit(members: &[&[f32]], min_std: f32) -> (Vec<f32>, Vec<f32>) {
    let len = members.first().map_or(0, |m| m.len());
    let n = members.len().max(1) as f64;
    let mut mean = vec![0f32; len];
    let mut std = vec![min_std; len];
    for j in 0..len {
        let m = members.iter().map(|x| f64::from(x[j])).sum::<f64>() / n;
        let var = members
            .iter()
            .map(|x| (f64::from(x[j]) - m).powi(2))
            .sum::<f64>()
            / n;
        mean[j] = m as f32;
        std[j] = (var.sqrt() as f32).max(min_std);
    }
    (mean, std)
}

/// A CEM run of one plan variant, writing into a run directory.
pub struct CemTrainer {
    pub learner: Learner,
    pub state: CemState,
    cem: CemConfig,
    config: EnvConfig,
    run_dir: PathBuf,
}

impl CemTrainer {
    /// A fresh run: the population is the plan's `cem.population` (or `options.envs`), one env
    /// per member.
    pub fn new(
        config: &EnvConfig,
        variant: &str,
        run_dir: &Path,
        options: &TrainOptions,
    ) -> Result<CemTrainer, TrainError> {
        let cem = config
            .train
            .cem
            .clone()
            .ok_or_else(|| TrainError::Unsupported {
                variant: variant.into(),
                what: "the CEM trajectory optimiser without its `cem` settings in the plan".into(),
            })?;
        let learner = cem_learner(
            config,
            options.envs,
            options.threads,
            &cem,
            options.episode_end,
        )?;
        let steps = learner.episode_steps as usize;
        let action_size = learner.action_size;
        let state = CemState {
            seed: options.seed,
            iteration: 0,
            env_steps: 0,
            episodes: 0,
            wall_s: 0.0,
            rng: SplitMix64::for_stream(options.seed, 0xCE4).state(),
            steps,
            action_size,
            mean: vec![0.0; steps * action_size],
            std: vec![INITIAL_STD.max(cem.min_std as f32); steps * action_size],
            recent: VecDeque::new(),
            greedy: VecDeque::new(),
            stop: StopRecord::default(),
        };
        Ok(CemTrainer {
            learner,
            state,
            cem,
            config: config.clone(),
            run_dir: run_dir.to_path_buf(),
        })
    }

    /// A run continued from `checkpoint/cem.json` in `run_dir`.
    pub fn resume(
        config: &EnvConfig,
        variant: &str,
        run_dir: &Path,
        options: &TrainOptions,
    ) -> Result<CemTrainer, TrainError> {
        let mut trainer = CemTrainer::new(config, variant, run_dir, options)?;
        let state = load_cem_state(run_dir)?;
        if state.steps != trainer.state.steps || state.action_size != trainer.state.action_size {
            return Err(TrainError::Checkpoint {
                path: checkpoint_dir(run_dir),
                reason: format!(
                    "{CHECKPOINT_FILE} holds a {}×{} sequence, the plan needs {}×{}",
                    state.steps, state.action_size, trainer.state.steps, trainer.state.action_size
                ),
            });
        }
        trainer.state = state;
        Ok(trainer)
    }

    /// The iteration's one initial-state seed, a function of the run's seed and the iteration.
    fn iteration_seed(&self) -> u64 {
        SplitMix64::for_stream(self.state.seed ^ 0xCE11_5EED, self.state.iteration).next_u64()
    }

    /// One iteration: sample, run, refit. Returns its `metrics.csv` row.
    pub fn iterate(&mut self) -> Result<IterationMetrics, TrainError> {
        let started = Instant::now();
        let n = self.learner.num_envs();
        let mut rng = SplitMix64::new(self.state.rng);
        let mut members: Vec<Vec<f32>> = Vec::with_capacity(n);
        members.push(self.state.mean.clone());
        for _ in 1..n {
            members.push(
                self.state
                    .mean
                    .iter()
                    .zip(&self.state.std)
                    .map(|(m, s)| (m + s * rng.normal() as f32).clamp(-1.0, 1.0))
                    .collect(),
            );
        }
        let seeds = vec![self.iteration_seed(); n];
        let rows: Vec<&[f32]> = members.iter().map(Vec::as_slice).collect();
        let outcomes = run_sequences(&mut self.learner, &seeds, &rows)?;
        let rollout_s = started.elapsed().as_secs_f64();
        let refit_started = Instant::now();
        let returns: Vec<f64> = outcomes.iter().map(|o| o.episode_return).collect();
        let elites = elite_indices(&returns, self.cem.elites as usize);
        let elite_rows: Vec<&[f32]> = elites.iter().map(|&i| rows[i]).collect();
        let (mean, std) = refit(&elite_rows, self.cem.min_std as f32);
        let update_s = refit_started.elapsed().as_secs_f64();

        let s = &mut self.state;
        s.mean = mean;
        s.std = std;
        s.rng = rng.state();
        s.iteration += 1;
        s.episodes += n as u64;
        s.env_steps += outcomes.iter().map(|o| o.steps as u64).sum::<u64>();
        let won: Vec<bool> = outcomes.iter().map(|o| o.success).collect();
        push_outcomes(&mut s.recent, &won, SUCCESS_WINDOW);
        s.wall_s += started.elapsed().as_secs_f64();
        let successes = outcomes.iter().filter(|o| o.success).count();
        let mean_return = returns.iter().sum::<f64>() / n.max(1) as f64;
        Ok(IterationMetrics {
            iteration: s.iteration,
            wall_s: s.wall_s,
            env_steps: s.env_steps,
            episodes: s.episodes,
            success_rate: successes as f64 / n.max(1) as f64,
            window_success_rate: s.window_success_rate(),
            eval_success_rate: None,
            mean_return,
            // No PPO update, no contact candidates, no K.
            update: None,
            candidates_sampled: 0,
            candidates_valid: 0,
            no_valid_contact: 0,
            nan_resets: outcomes.iter().filter(|o| o.nan_reset).count(),
            workspace_resets: outcomes.iter().filter(|o| o.workspace_reset).count(),
            uniform_k: None,
            rollout_s,
            update_s,
            ..IterationMetrics::default()
        })
    }

    /// The mean sequence open loop, one episode per env from evaluation seeds, judged by
    /// `judge`; the outcomes join the evaluation window, whose success rate it returns. Counted
    /// in `wall_s`.
    pub fn greedy_evaluation(&mut self, judge: crate::transfer::Judge) -> Result<f64, TrainError> {
        let started = Instant::now();
        let n = self.learner.num_envs();
        let seed = 0x6EED_u64 ^ self.state.iteration;
        let seeds: Vec<u64> = (0..n as u64)
            .map(|i| EVAL_SEED_BASE / 2 + seed * 4096 + i)
            .collect();
        let rows = vec![self.state.mean.as_slice(); n];
        let training_judge = self.learner.vec_env.set_judge(judge);
        let outcomes = run_sequences(&mut self.learner, &seeds, &rows);
        self.learner.vec_env.set_judge(training_judge);
        let outcomes = outcomes?;
        let s = &mut self.state;
        let won: Vec<bool> = outcomes.iter().map(|o| o.success).collect();
        push_outcomes(&mut s.greedy, &won, EVAL_WINDOW);
        s.wall_s += started.elapsed().as_secs_f64();
        Ok(s.greedy_success_rate().unwrap_or(0.0))
    }

    /// Writes `checkpoint/cem.json` atomically.
    pub fn checkpoint(&self) -> Result<(), TrainError> {
        let dir = checkpoint_dir(&self.run_dir);
        std::fs::create_dir_all(&dir).map_err(io("create", &dir))?;
        let json = serde_json::to_vec(&self.state).map_err(|e| TrainError::Checkpoint {
            path: dir.clone(),
            reason: e.to_string(),
        })?;
        write_atomic(&dir.join(CHECKPOINT_FILE), &json)
    }

    /// Iterates until the evaluation window passes the threshold, the time limit, the plan's
    /// `cem.iterations` or `max_iterations` (the one loop of [`crate::learn::run_loop`]).
    pub fn run(&mut self, options: &TrainOptions) -> Result<TrainOutcome, TrainError> {
        run_loop(self, options)
    }
}

impl Iterate for CemTrainer {
    fn progress_so_far(&self) -> (u64, f64, u64) {
        (
            self.state.iteration,
            self.state.wall_s,
            self.state.env_steps,
        )
    }

    fn iterate_once(&mut self, _options: &TrainOptions) -> Result<IterationMetrics, TrainError> {
        self.iterate()
    }

    fn window_evaluation(&mut self, judge: crate::transfer::Judge) -> Result<f64, TrainError> {
        self.greedy_evaluation(judge)
    }

    fn window(&self) -> Option<(f64, usize)> {
        Some((self.state.greedy_success_rate()?, self.state.greedy.len()))
    }

    /// The mean sequence open loop on `envs` fresh envs (the population's count when `None`),
    /// `rounds` episodes each from the evaluation seeds of `seed`, judged at the episode's end.
    fn fresh_evaluation(
        &mut self,
        envs: Option<usize>,
        rounds: usize,
        seed: u64,
        sequential: Option<f64>,
    ) -> Result<EvalResult, TrainError> {
        let envs = envs.unwrap_or(self.learner.num_envs());
        let mut learner = fresh_learner(&self.config, envs, self.learner.vec_env.threads())?;
        Ok(evaluate_sequence_observed(
            &mut learner,
            &self.state.mean,
            rounds.max(1),
            seed,
            &mut EvalHooks::quiet(sequential),
        )?)
    }

    fn add_wall_s(&mut self, seconds: f64) {
        self.state.wall_s += seconds;
    }

    fn num_envs(&self) -> usize {
        self.learner.num_envs()
    }

    fn stop_record(&self) -> StopRecord {
        self.state.stop
    }

    fn set_stop_record(&mut self, record: StopRecord) {
        self.state.stop = record;
    }

    fn iteration_cap(&self, options: &TrainOptions) -> u64 {
        options
            .max_iterations
            .unwrap_or(u64::MAX)
            .min(u64::from(self.cem.iterations))
    }

    fn detail(&self, _metrics: &IterationMetrics) -> ProgressDetail {
        let std = &self.state.std;
        ProgressDetail::Cem {
            mean_std: std.iter().map(|&x| f64::from(x)).sum::<f64>() / std.len().max(1) as f64,
        }
    }

    fn checkpoint(&self) -> Result<(), TrainError> {
        CemTrainer::checkpoint(self)
    }

    fn run_dir(&self) -> &Path {
        &self.run_dir
    }

    fn config(&self) -> &EnvConfig {
        &self.config
    }
}

/// The learner a CEM run steps: one env per population member (or `envs`).
fn cem_learner(
    config: &EnvConfig,
    envs: Option<usize>,
    threads: Option<usize>,
    cem: &CemConfig,
    episode_end: crate::learn::train::EpisodeEnd,
) -> Result<Learner, BuildError> {
    let n = envs.unwrap_or(cem.population as usize).max(1);
    let context = crate::env::EnvContext::new(config)?.with_judge(episode_end.judge(config));
    Learner::with_context(config, context, n, threads)
}

/// Reads `checkpoint/cem.json` of a run.
pub fn load_cem_state(run_dir: &Path) -> Result<CemState, TrainError> {
    let dir = checkpoint_dir(run_dir);
    let bad = |reason: String| TrainError::Checkpoint {
        path: dir.clone(),
        reason,
    };
    let bytes = std::fs::read(dir.join(CHECKPOINT_FILE))
        .map_err(|e| bad(format!("{CHECKPOINT_FILE}: {e}")))?;
    let state: CemState =
        serde_json::from_slice(&bytes).map_err(|e| bad(format!("{CHECKPOINT_FILE}: {e}")))?;
    if state.mean.len() != state.steps * state.action_size
        || state.std.len() != state.mean.len()
        || state.mean.iter().any(|x| !x.is_finite())
    {
        return Err(bad(format!(
            "{CHECKPOINT_FILE}: the sequence does not have {}×{} finite values",
            state.steps, state.action_size
        )));
    }
    Ok(state)
}

/// The paper's evaluation of an open-loop sequence: `episodes` rounds of one episode per env of
/// `learner` from the evaluation seeds (those of [`crate::learn::eval::evaluate`]).
pub fn evaluate_sequence(
    learner: &mut Learner,
    sequence: &[f32],
    episodes: usize,
    seed: u64,
) -> Result<EvalResult, EnvError> {
    evaluate_sequence_observed(
        learner,
        sequence,
        episodes,
        seed,
        &mut EvalHooks::quiet(None),
    )
}

/// [`evaluate_sequence`], watched by `hooks`.
pub fn evaluate_sequence_observed(
    learner: &mut Learner,
    sequence: &[f32],
    episodes: usize,
    seed: u64,
    hooks: &mut EvalHooks,
) -> Result<EvalResult, EnvError> {
    let n = learner.num_envs();
    let rows = vec![sequence; n];
    let (mut successes, mut total, mut returns) = (0usize, 0usize, 0.0f64);
    for round in 0..episodes {
        let seeds = eval_seeds(seed, round, n);
        let outcomes = if round < hooks.observed_rounds {
            run_sequences_observed(learner, &seeds, &rows, hooks.observer)?
        } else {
            run_sequences(learner, &seeds, &rows)?
        };
        successes += outcomes.iter().filter(|o| o.success).count();
        total += outcomes.len();
        returns += outcomes.iter().map(|o| o.episode_return).sum::<f64>();
        if let Some(ends) = hooks.outcomes.as_deref_mut() {
            let success: Vec<bool> = outcomes.iter().map(|o| o.success).collect();
            ends.extend(round_outcomes(learner, round, &seeds, &success)?);
        }
        if hooks.round_done(round + 1, successes, total, returns) {
            break;
        }
    }
    Ok(result_of(successes, total, returns))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elites_are_the_highest_returns_best_first_and_ties_keep_order() {
        let returns = [-3.0, -1.0, -2.0, -1.0, f64::NEG_INFINITY];
        assert_eq!(elite_indices(&returns, 3), vec![1, 3, 2]);
        assert_eq!(elite_indices(&returns, 0), vec![1], "at least one elite");
        assert_eq!(elite_indices(&returns, 9).len(), 5, "at most all");
    }

    #[test]
    fn refit_gives_the_elites_mean_and_clamps_the_deviation() {
        let a = [0.0f32, 1.0, 0.5];
        let b = [1.0f32, 1.0, 0.5];
        let (mean, std) = refit(&[&a, &b], 0.05);
        assert_eq!(mean, vec![0.5, 1.0, 0.5]);
        // Population deviation of {0, 1} is 0.5; identical values are clamped to min_std.
        assert!((std[0] - 0.5).abs() < 1e-6, "{std:?}");
        assert_eq!(&std[1..], &[0.05, 0.05]);
    }
}
