//! The training loop: one episode per env per iteration (the envs are reset from seeds that are
//! a function of the run's seed and the iteration), PPO on the recorded episodes, metrics,
//! checkpoints and resume.
//!
//! Iterations start from freshly reset envs, so the whole state of a run between two iterations
//! is the networks, the optimiser, the normalisers, the action generator and a few counters:
//! exactly what a checkpoint holds, which is why a resumed run repeats the next update bit for
//! bit (on the same machine and thread count) without serialising any physics.

use std::collections::VecDeque;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::module::Module;
use burn::optim::{AdamConfig, ModuleOptimizer};
use burn::store::ModuleRecord;
use burn::tensor::{Bytes, Device};
use serde::{Deserialize, Serialize};

use crate::error::{BuildError, EnvError};
use crate::learn::episodes::{Acting, Learner, Rollout, Sampling, Streams, run_episodes};
use crate::learn::net::{ActorCritic, host, matrix};
use crate::learn::normalize::{RewardScaler, RunningMeanStd};
use crate::learn::ppo::{Batch, Hyper, UpdateStats, gae, update};
use crate::learn::run_loop::{Iterate, StopRecord, run_loop};
use crate::math::SplitMix64;
use crate::world::EnvConfig;
use zerobot_plan::{ActionKind, Algorithm, PpoConfig};

/// The policy's initial log standard deviation (σ ≈ 0.37 of the step limit).
pub const INITIAL_LOG_STD: f32 = -1.0;
/// The columns of `metrics.csv`, in order.
pub const METRICS_COLUMNS: &str = "iteration,wall_s,env_steps,episodes,success_rate,window_success_rate,eval_success_rate,mean_return,policy_loss,value_loss,entropy,approx_kl,clip_fraction,grad_norm,candidates_sampled,candidates_valid,no_valid_contact,nan_resets,workspace_resets,uniform_k,rollout_s,update_s,stopping_rule,stopping_episodes,confirm_success_rate,selection_top_p,anchor_loss";

#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error(transparent)]
    Build(#[from] BuildError),
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error("cannot {action} `{path}`: {reason}")]
    Io {
        action: &'static str,
        path: PathBuf,
        reason: String,
    },
    #[error("the checkpoint in `{path}` is unusable: {reason}")]
    Checkpoint { path: PathBuf, reason: String },
    #[error("variant `{variant}` uses {what}, which `zerobot train` does not run yet")]
    Unsupported { variant: String, what: String },
}

pub(crate) fn io<'a>(
    action: &'static str,
    path: &'a Path,
) -> impl FnOnce(std::io::Error) -> TrainError + 'a {
    move |e| TrainError::Io {
        action,
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// What `zerobot train` was asked for, beyond the plan.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainOptions {
    pub seed: u64,
    pub time_limit_s: f64,
    /// Stop after this many iterations (tests); `None` = until success or the time limit.
    pub max_iterations: Option<u64>,
    /// Envs instead of the plan's `train.envs` (tests).
    pub envs: Option<usize>,
    pub threads: Option<usize>,
    /// Where each iteration's figures go (the library prints nothing itself).
    pub progress: ProgressSink,
    pub stopping: Stopping,
    pub episode_end: EpisodeEnd,
}

/// One training iteration's figures, for whoever shows progress: the binary draws a bar on a
/// terminal and writes plain lines into a log.
#[derive(Debug, Clone, PartialEq)]
pub struct IterationProgress {
    pub iteration: u64,
    /// Training seconds so far (checkpoint evaluations not counted).
    pub wall_s: f64,
    pub time_limit_s: f64,
    pub env_steps: u64,
    /// The training window's success: PPO's sampling policy, CEM's population.
    pub success_rate: f64,
    /// The stopping rule's success (PPO greedy, CEM open-loop), once it has been evaluated.
    pub stopping_rate: Option<f64>,
    pub threshold: f64,
    pub detail: ProgressDetail,
}

/// What else an iteration reports, by algorithm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ProgressDetail {
    Ppo {
        mean_return: f64,
        /// Share of the sampled contact candidates that were valid.
        valid_contacts: f64,
    },
    Cem {
        /// Mean standard deviation of the sequence distribution.
        mean_std: f64,
    },
}

/// A callback that receives each iteration's figures.
pub type ProgressCallback = std::sync::Arc<dyn Fn(&IterationProgress) + Send + Sync>;

/// Where a trainer reports its iterations: nowhere, or a callback.
#[derive(Clone, Default)]
pub struct ProgressSink(Option<ProgressCallback>);

impl ProgressSink {
    pub fn new(report: impl Fn(&IterationProgress) + Send + Sync + 'static) -> Self {
        ProgressSink(Some(std::sync::Arc::new(report)))
    }

    pub fn none() -> Self {
        ProgressSink(None)
    }

    pub fn report(&self, progress: &IterationProgress) {
        if let Some(report) = &self.0 {
            report(progress);
        }
    }
}

impl std::fmt::Debug for ProgressSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "ProgressSink(callback)"
        } else {
            "ProgressSink(none)"
        })
    }
}

impl PartialEq for ProgressSink {
    fn eq(&self, other: &Self) -> bool {
        match (&self.0, &other.0) {
            (None, None) => true,
            (Some(a), Some(b)) => std::sync::Arc::ptr_eq(a, b),
            _ => false,
        }
    }
}

/// When a training episode ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EpisodeEnd {
    /// At the first step that meets the task's criteria (or the horizon): the policy is never
    /// asked to stay in the goal.
    AtSuccess,
    /// Always at the horizon, success judged at its last step (no settle): the policy learns to
    /// reach the goal and stay there, which is what the evaluations judge. The default (`train`'s
    /// and the sweeps' too).
    #[default]
    AtHorizon,
    /// Always at the horizon, then the evaluations' settle ([`crate::transfer::FINAL_SETTLE_S`]
    /// with the gripper held still) before the last step's reward and success: training judges
    /// exactly as every evaluation does, and the last reward tells the policy where the object
    /// came to rest (a can still rolling at the last step, a mug slipping out of the grasp).
    AtHorizonSettled,
}

impl EpisodeEnd {
    /// From a run's or a sweep cell's `to_horizon` and `settle` flags (`settle` only counts
    /// with `to_horizon`).
    pub fn of(to_horizon: bool, settle: bool) -> EpisodeEnd {
        match (to_horizon, settle) {
            (true, true) => EpisodeEnd::AtHorizonSettled,
            (true, false) => EpisodeEnd::AtHorizon,
            (false, _) => EpisodeEnd::AtSuccess,
        }
    }

    /// Whether episodes always run to the horizon (the first flag `of` reads).
    pub fn to_horizon(self) -> bool {
        self != EpisodeEnd::AtSuccess
    }

    /// Whether the last step settles before it is judged (the second flag `of` reads).
    pub fn settles(self) -> bool {
        self == EpisodeEnd::AtHorizonSettled
    }

    /// The success rule of a training env of `config`.
    pub fn judge(self, config: &EnvConfig) -> crate::transfer::Judge {
        match self {
            EpisodeEnd::AtSuccess => crate::transfer::Judge::AnyStep,
            EpisodeEnd::AtHorizon | EpisodeEnd::AtHorizonSettled => crate::transfer::Judge::AtEnd {
                horizon: crate::learn::episodes::episode_horizon(config),
                settle: self.settles(),
            },
        }
    }
}

/// What success rate the stopping rule reads, every [`Stopping::eval_every`] iterations (the rules
/// are applied in [`crate::learn::run_loop`]). As `run.json` keeps it:
/// `{"rule": "confirmed", "episodes": 512}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "rule", rename_all = "snake_case", deny_unknown_fields)]
pub enum Stopping {
    /// One greedy episode per training env, the last [`EVAL_WINDOW`] episodes pooled (the
    /// evaluation's time counts in `wall_s`). Lenient: a run stops on a noisy high.
    GreedyWindow,
    /// zerobot's default: the greedy window passes, then a confirmation of at least `episodes`
    /// greedy episodes on fresh seeds, judged at the episode's end, passes too (both count in
    /// `wall_s`).
    Confirmed { episodes: usize },
    /// The paper's: the checkpoint evaluated on `envs` envs × `episodes` episodes, success
    /// judged at the episode's end. Its time is not counted in `wall_s` (the paper's
    /// wall-clock is training time; its evaluations ran on the side).
    CheckpointEval { envs: usize, episodes: usize },
}

/// Episodes of the default rule's confirmation.
pub const CONFIRM_EPISODES: usize = 512;

impl Default for Stopping {
    fn default() -> Self {
        Stopping::Confirmed {
            episodes: CONFIRM_EPISODES,
        }
    }
}

impl Stopping {
    /// Every how many iterations the rule's evaluation runs.
    pub const fn eval_every(self) -> u64 {
        match self {
            Stopping::GreedyWindow | Stopping::Confirmed { .. } => WINDOW_EVAL_EVERY,
            Stopping::CheckpointEval { .. } => CHECKPOINT_EVAL_EVERY,
        }
    }

    /// The rule's name in `metrics.csv`, `run.json` and sweep files.
    pub const fn name(self) -> &'static str {
        match self {
            Stopping::GreedyWindow => "greedy_window",
            Stopping::Confirmed { .. } => "confirmed",
            Stopping::CheckpointEval { .. } => "checkpoint_eval",
        }
    }

    /// How the greedy window's episodes are judged: at the episode's end, after the settle, as
    /// the confirmation and the final evaluation judge (`Confirmed`), so that a window that
    /// passes predicts a confirmation that passes; at every step like training's episodes
    /// (`GreedyWindow`, the lenient rule, kept as it was for the sweeps that used it).
    /// `horizon`: the episode's control steps.
    pub fn window_judge(self, horizon: u32) -> crate::transfer::Judge {
        match self {
            Stopping::Confirmed { .. } => crate::transfer::Judge::at_end(horizon),
            Stopping::GreedyWindow | Stopping::CheckpointEval { .. } => {
                crate::transfer::Judge::AnyStep
            }
        }
    }
}

/// The PPO hyperparameters the trainer uses when the plan gives none: the lowering's defaults.
pub use zerobot_plan::defaults::default_ppo;

/// The counters and statistics a checkpoint stores next to the networks and the optimiser.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    pub seed: u64,
    /// Iterations done.
    pub iteration: u64,
    pub env_steps: u64,
    pub episodes: u64,
    pub wall_s: f64,
    /// The action-noise and minibatch generator's state.
    pub rng: u64,
    pub observations: RunningMeanStd,
    pub rewards: RewardScaler,
    pub last_success_rate: f64,
    /// Outcomes of the most recent episodes (success = true), oldest first, at most
    /// [`SUCCESS_WINDOW`]: the success rate the stopping rule reads.
    #[serde(default)]
    pub recent: VecDeque<bool>,
    /// Outcomes of the last greedy evaluations (argmax contacts, mean actions), at most
    /// [`EVAL_WINDOW`] episodes: the success rate the stopping rule reads.
    #[serde(default)]
    pub greedy: VecDeque<bool>,
    /// What the stopping rule's evaluations found (the checkpoint evaluation's and the
    /// confirmation's rates).
    #[serde(flatten)]
    pub stop: StopRecord,
}

/// Under the window rules (`greedy-window`, `confirmed`) a greedy evaluation (one episode per
/// env, evaluation seeds) runs every this many iterations: at 10 a policy that got there waited
/// 5 iterations on average to be seen (slide_bowl, ten seeds: median 47.4 s at 10, 41.1 s at 5;
/// docs/benchmarks.md).
pub const WINDOW_EVAL_EVERY: u64 = 5;
/// Under the paper's `checkpoint-eval` rule every this many iterations' checkpoint is evaluated
/// (the paper's checkpoints).
pub const CHECKPOINT_EVAL_EVERY: u64 = 10;
/// The stopping rule reads the last this many greedy episodes (two evaluations of 64 envs).
pub const EVAL_WINDOW: usize = 128;

/// The stopping rule's success rate is over the last this many training episodes (or all of
/// them while there are fewer), so that a small iteration's luck does not end a run.
pub const SUCCESS_WINDOW: usize = 256;

impl TrainState {
    /// The greedy success rate over the last [`EVAL_WINDOW`] evaluation episodes; `None` before
    /// the first evaluation.
    pub fn greedy_success_rate(&self) -> Option<f64> {
        success_share(&self.greedy)
    }

    pub fn window_success_rate(&self) -> f64 {
        success_share(&self.recent).unwrap_or(0.0)
    }
}

/// The share of successes in a window of episode outcomes; `None` when it is empty.
pub(crate) fn success_share(window: &VecDeque<bool>) -> Option<f64> {
    (!window.is_empty()).then(|| window.iter().filter(|&&s| s).count() as f64 / window.len() as f64)
}

/// Appends `outcomes` to a window and keeps its newest `cap` entries, or all of `outcomes` when
/// there are more of them.
pub(crate) fn push_outcomes(window: &mut VecDeque<bool>, outcomes: &[bool], cap: usize) {
    window.extend(outcomes);
    while window.len() > cap.max(outcomes.len()) {
        window.pop_front();
    }
}

/// One row of `metrics.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IterationMetrics {
    pub iteration: u64,
    pub wall_s: f64,
    pub env_steps: u64,
    pub episodes: u64,
    /// Over this iteration's episodes.
    pub success_rate: f64,
    /// Over the last [`SUCCESS_WINDOW`] episodes: what the stopping rule reads.
    pub window_success_rate: f64,
    /// The greedy success rate over the last evaluation episodes, when this iteration ran an
    /// evaluation: what the stopping rule reads.
    pub eval_success_rate: Option<f64>,
    pub mean_return: f64,
    /// The PPO update's figures; `None` for a trainer without one (CEM): its columns stay empty.
    pub update: Option<UpdateStats>,
    pub candidates_sampled: usize,
    pub candidates_valid: usize,
    pub no_valid_contact: usize,
    pub nan_resets: usize,
    pub workspace_resets: usize,
    /// The contact selection's uniform share K; `None` without contact selection (CEM).
    pub uniform_k: Option<f64>,
    /// Wall time of the iteration's episodes and of its update (PPO's, or CEM's refit).
    pub rollout_s: f64,
    pub update_s: f64,
    /// On an evaluation iteration: the stopping rule's name, the episodes its rate is over (the
    /// window's, the confirmation's or the checkpoint evaluation's) and the confirmation's
    /// success rate when one ran.
    pub stopping_rule: Option<&'static str>,
    pub stopping_episodes: Option<usize>,
    pub confirm_success_rate: Option<f64>,
    /// The mean probability of the most likely candidate in the iteration's contact draws (1:
    /// the argmax every time; 1/N: uniform over N valid candidates); `None` without sampled
    /// contacts.
    pub selection_top_p: Option<f64>,
}

impl IterationMetrics {
    /// The row of `metrics.csv`, as wide as [`METRICS_COLUMNS`] whatever the trainer.
    pub fn csv(&self) -> String {
        let or_blank = |value: Option<String>| value.unwrap_or_default();
        let update = match &self.update {
            Some(u) => format!(
                "{:.6},{:.6},{:.5},{:.6},{:.4},{:.5}",
                u.policy_loss, u.value_loss, u.entropy, u.approx_kl, u.clip_fraction, u.grad_norm
            ),
            None => ",,,,,".to_owned(),
        };
        format!(
            "{},{:.3},{},{},{:.4},{:.4},{},{:.5},{update},{},{},{},{},{},{},{:.3},{:.3},{},{},{},{},{}",
            self.iteration,
            self.wall_s,
            self.env_steps,
            self.episodes,
            self.success_rate,
            self.window_success_rate,
            or_blank(self.eval_success_rate.map(|r| format!("{r:.4}"))),
            self.mean_return,
            self.candidates_sampled,
            self.candidates_valid,
            self.no_valid_contact,
            self.nan_resets,
            self.workspace_resets,
            or_blank(self.uniform_k.map(|k| format!("{k:.3}"))),
            self.rollout_s,
            self.update_s,
            self.stopping_rule.unwrap_or_default(),
            or_blank(self.stopping_episodes.map(|n| n.to_string())),
            or_blank(self.confirm_success_rate.map(|r| format!("{r:.4}"))),
            or_blank(self.selection_top_p.map(|p| format!("{p:.4}"))),
            or_blank(
                self.update
                    .and_then(|u| u.anchor_loss)
                    .map(|a| format!("{a:.6}"))
            ),
        )
    }
}

/// The device the networks live on: burn's Flex CPU backend (measured faster than NdArray for
/// these sizes; see docs/benchmarks.md), with autodiff for the updates.
pub fn training_device() -> Device {
    Device::flex().autodiff()
}

/// A trainer over one plan variant, writing into a run directory.
pub struct Trainer {
    pub learner: Learner,
    pub model: ActorCritic,
    optimizer: ModuleOptimizer,
    pub state: TrainState,
    ppo: PpoConfig,
    config: EnvConfig,
    run_dir: PathBuf,
    device: Device,
}

/// How a training run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainOutcome {
    pub iterations: u64,
    pub env_steps: u64,
    pub wall_s: f64,
    /// The stopping rule's success rate at the end (see [`crate::learn::run_loop`]).
    pub success_rate: f64,
    pub reached_threshold: bool,
    pub stopping: Stopping,
    /// The greedy window's last rate, and what the rule's evaluations found.
    pub window_success_rate: Option<f64>,
    pub stop: StopRecord,
}

fn check_supported(config: &EnvConfig, variant: &str) -> Result<(), TrainError> {
    if config.train.algorithm == Algorithm::Cem {
        return Err(TrainError::Unsupported {
            variant: variant.into(),
            what: "the CEM trajectory optimiser (TrajOpt-Rew) in the PPO trainer (`AnyTrainer` runs it)"
                .into(),
        });
    }
    Ok(())
}

impl Trainer {
    /// A fresh run of `config` (variant `variant`) into `run_dir`.
    pub fn new(
        config: &EnvConfig,
        variant: &str,
        run_dir: &Path,
        options: &TrainOptions,
    ) -> Result<Trainer, TrainError> {
        check_supported(config, variant)?;
        let envs = options.envs.unwrap_or(config.train.envs as usize).max(1);
        let context =
            crate::env::EnvContext::new(config)?.with_judge(options.episode_end.judge(config));
        let learner = Learner::with_context(config, context, envs, options.threads)?;
        let ppo = config.train.ppo.clone().unwrap_or_else(default_ppo);
        let device = training_device();
        let hidden: Vec<usize> = ppo.hidden.iter().map(|&h| h.max(1) as usize).collect();
        let model = ActorCritic::new(
            learner.observation_size,
            learner.action_size,
            &hidden,
            INITIAL_LOG_STD,
            options.seed,
            &device,
        )
        .with_selection_critic(has_selection_critic(config));
        let state = TrainState {
            seed: options.seed,
            iteration: 0,
            env_steps: 0,
            episodes: 0,
            wall_s: 0.0,
            rng: SplitMix64::for_stream(options.seed, 0x7EA1).state(),
            observations: RunningMeanStd::new(learner.observation_size),
            rewards: RewardScaler::new(ppo.gamma),
            last_success_rate: 0.0,
            recent: VecDeque::new(),
            greedy: VecDeque::new(),
            stop: StopRecord::default(),
        };
        Ok(Trainer {
            learner,
            model,
            optimizer: AdamConfig::new().with_epsilon(1e-5).init(),
            state,
            ppo,
            config: config.clone(),
            run_dir: run_dir.to_path_buf(),
            device,
        })
    }

    /// A run continued from the checkpoint in `run_dir` (the config is the run's own plan).
    pub fn resume(
        config: &EnvConfig,
        variant: &str,
        run_dir: &Path,
        options: &TrainOptions,
    ) -> Result<Trainer, TrainError> {
        let mut trainer = Trainer::new(config, variant, run_dir, options)?;
        let (model, optimizer, state) = load_checkpoint(
            &checkpoint_dir(run_dir),
            trainer.model.clone(),
            trainer.optimizer,
        )?;
        trainer.model = model;
        trainer.optimizer = optimizer;
        trainer.state = state;
        Ok(trainer)
    }

    /// The seeds of the iteration's episodes: a function of the run's seed and the iteration.
    fn episode_seeds(&self, iteration: u64) -> Vec<u64> {
        let mut rng = SplitMix64::for_stream(self.state.seed ^ 0xE915_0DE5, iteration);
        (0..self.learner.num_envs())
            .map(|_| rng.next_u64())
            .collect()
    }

    fn uniform_k(&self) -> f64 {
        let sampler = &self.config.train.action_space.sampler;
        let warmup = u64::from(sampler.warmup_episodes) * self.learner.num_envs() as u64;
        if self.state.episodes < warmup {
            sampler.warmup_k
        } else {
            sampler.uniform_k
        }
    }

    /// One iteration: the episodes, then the PPO update. Returns its metrics.
    pub fn iterate(&mut self) -> Result<IterationMetrics, TrainError> {
        let started = Instant::now();
        let seeds = self.episode_seeds(self.state.iteration);
        let mut rng = SplitMix64::new(self.state.rng);
        let uniform_k = self.uniform_k();
        let inference = self.model.valid();
        let rollout = {
            let acting = Acting {
                model: &inference,
                observations: &self.state.observations,
                sampling: Sampling::TRAINING,
                uniform_k,
                temperature: self.config.train.action_space.sampler.temperature,
                streams: Streams::Shared,
            };
            let mut all = Rollout::default();
            let episodes_per_env =
                (self.ppo.rollout_steps.max(1)).div_ceil(self.learner.episode_steps);
            for e in 0..episodes_per_env {
                let seeds: Vec<u64> = seeds.iter().map(|s| s.wrapping_add(u64::from(e))).collect();
                all.absorb(run_episodes(&mut self.learner, &seeds, &acting, &mut rng)?);
            }
            all
        };
        let rollout_s = started.elapsed().as_secs_f64();
        let batch = self.batch(&rollout);
        let hyper = Hyper {
            learning_rate: self.ppo.learning_rate,
            clip: self.ppo.clip as f32,
            epochs: self.ppo.epochs as usize,
            minibatches: self.ppo.minibatches as usize,
            value_coef: self.ppo.value_coef as f32,
            entropy_coef: self.ppo.entropy_coef as f32,
            max_grad_norm: self.ppo.max_grad_norm as f32,
            target_kl: self.ppo.target_kl.map(|t| t as f32),
            anchor_coef: self.config.train.action_space.sampler.value_anchor as f32,
        };
        let model = self.model.clone();
        let (model, stats) = update(
            model,
            &mut self.optimizer,
            &batch,
            &hyper,
            &mut rng,
            &self.device,
        );
        self.model = model;
        self.model
            .follow_value(self.config.train.action_space.sampler.selection_ema);
        let update_s = started.elapsed().as_secs_f64() - rollout_s;
        // The statistics move after the update, so that the rollout and its update saw the same.
        if self.ppo.normalize_observations {
            let rows: Vec<Vec<f32>> = rollout
                .trajectories
                .iter()
                .flat_map(|t| t.raw_observations.iter().cloned())
                .collect();
            self.state.observations.update(&rows);
        }
        if self.ppo.normalize_rewards {
            let episodes: Vec<Vec<f32>> = rollout
                .trajectories
                .iter()
                .map(|t| t.rewards.clone())
                .collect();
            self.state.rewards.update(&episodes);
        }
        let episodes = rollout.trajectories.len();
        self.state.rng = rng.state();
        self.state.iteration += 1;
        self.state.env_steps += rollout.env_steps as u64;
        self.state.episodes += episodes as u64;
        self.state.wall_s += started.elapsed().as_secs_f64();
        let success_rate = rollout.successes() as f64 / episodes.max(1) as f64;
        let outcomes: Vec<bool> = rollout.trajectories.iter().map(|t| t.success).collect();
        push_outcomes(&mut self.state.recent, &outcomes, SUCCESS_WINDOW);
        self.state.last_success_rate = self.state.window_success_rate();
        Ok(IterationMetrics {
            iteration: self.state.iteration,
            wall_s: self.state.wall_s,
            env_steps: self.state.env_steps,
            episodes: self.state.episodes,
            success_rate,
            window_success_rate: self.state.last_success_rate,
            eval_success_rate: None,
            mean_return: rollout.mean_return(),
            update: Some(stats),
            candidates_sampled: rollout.candidates_drawn,
            candidates_valid: rollout.candidates_valid,
            no_valid_contact: rollout.no_valid_contact,
            nan_resets: rollout.nan_resets,
            workspace_resets: rollout.workspace_resets,
            uniform_k: Some(uniform_k),
            selection_top_p: rollout.selection_top_p(),
            rollout_s,
            update_s,
            ..IterationMetrics::default()
        })
    }

    /// The rollout as PPO samples, rewards scaled, advantages by GAE per episode.
    fn batch(&self, rollout: &Rollout) -> Batch {
        let scale = if self.ppo.normalize_rewards {
            self.state.rewards.scale()
        } else {
            1.0
        };
        let mut batch = Batch {
            observation_size: self.learner.observation_size,
            action_size: self.learner.action_size,
            ..Batch::default()
        };
        for t in &rollout.trajectories {
            if t.rewards.is_empty() {
                continue;
            }
            let rewards: Vec<f32> = t.rewards.iter().map(|r| r * scale).collect();
            let bootstrap = if t.terminal { 0.0 } else { t.bootstrap };
            let (advantages, returns) = gae(
                &rewards,
                &t.values,
                bootstrap,
                self.ppo.gamma as f32,
                self.ppo.gae_lambda as f32,
            );
            batch.observations.extend(t.observations.iter().flatten());
            batch.actions.extend(t.actions.iter().flatten());
            batch.log_probs.extend(&t.log_probs);
            batch.advantages.extend(advantages);
            batch.returns.extend(returns);
        }
        // The value anchor's targets: V's values of the untaken candidates now, before the
        // update. Computed here, not taken from the rollout's scores: with a selection critic
        // those are the moving average's, and the anchor holds V itself.
        let anchors = rollout.anchor_observations.len() / self.learner.observation_size.max(1);
        if anchors > 0 {
            let model = self.model.valid();
            let device = model.log_std.val().device();
            let obs = matrix(
                rollout.anchor_observations.clone(),
                anchors,
                self.learner.observation_size,
                &device,
            );
            batch.anchor_values = host(model.values(obs));
            batch.anchor_observations = rollout.anchor_observations.clone();
        }
        batch
    }

    /// One greedy episode per env from evaluation seeds (argmax contacts, mean actions), judged
    /// by `judge`; its outcomes join the evaluation window, whose success rate it returns.
    /// Counted in `wall_s`.
    pub fn greedy_evaluation(&mut self, judge: crate::transfer::Judge) -> Result<f64, TrainError> {
        let started = Instant::now();
        let model = self.model.valid();
        let seed = 0x6EED_u64 ^ self.state.iteration;
        let seeds: Vec<u64> = (0..self.learner.num_envs() as u64)
            .map(|i| crate::learn::eval::EVAL_SEED_BASE / 2 + seed * 4096 + i)
            .collect();
        let acting = Acting {
            model: &model,
            observations: &self.state.observations,
            sampling: Sampling::GREEDY,
            uniform_k: 0.0,
            temperature: 1.0,
            streams: Streams::Shared,
        };
        let mut rng = SplitMix64::new(seed);
        let training_judge = self.learner.vec_env.set_judge(judge);
        let rollout = run_episodes(&mut self.learner, &seeds, &acting, &mut rng);
        self.learner.vec_env.set_judge(training_judge);
        let outcomes: Vec<bool> = rollout?.trajectories.iter().map(|t| t.success).collect();
        push_outcomes(&mut self.state.greedy, &outcomes, EVAL_WINDOW);
        self.state.wall_s += started.elapsed().as_secs_f64();
        Ok(self.state.greedy_success_rate().unwrap_or(0.0))
    }

    /// `rounds` greedy episodes on each of `envs` fresh envs (the training's count when `None`)
    /// from the evaluation seeds of `seed`: argmax contacts and mean actions, success judged at
    /// the episode's end; with `sequential` (a threshold), it stops once the rate is decided
    /// against it ([`crate::learn::eval::decided`]). Not
    /// counted in `wall_s` (the paper's checkpoint evaluation, and the default rule's
    /// confirmation, whose time the loop adds).
    pub fn fresh_evaluation(
        &mut self,
        envs: Option<usize>,
        rounds: usize,
        seed: u64,
        sequential: Option<f64>,
    ) -> Result<crate::learn::eval::EvalResult, TrainError> {
        let envs = envs.unwrap_or(self.learner.num_envs());
        let threads = self.learner.vec_env.threads();
        let mut learner = crate::learn::run_loop::fresh_learner(&self.config, envs, threads)?;
        let model = self.model.valid();
        Ok(crate::learn::eval::evaluate_observed(
            &mut learner,
            &model,
            &self.state.observations,
            rounds.max(1),
            seed,
            Sampling::GREEDY,
            &mut crate::learn::eval::EvalHooks::quiet(sequential),
        )?)
    }

    /// Writes the checkpoint (networks, optimiser, normalisers, generator, counters) atomically.
    pub fn checkpoint(&self) -> Result<(), TrainError> {
        save_checkpoint(&self.run_dir, &self.model, &self.optimizer, &self.state)
    }

    /// Trains until the success rate reaches the plan's threshold, the time limit, or
    /// `max_iterations`; appends to `metrics.csv` and checkpoints every `checkpoint_every`
    /// iterations and at the end.
    /// Iterates until the stopping rule passes the threshold, the time limit or
    /// `max_iterations` (the one loop of [`crate::learn::run_loop`]).
    pub fn run(&mut self, options: &TrainOptions) -> Result<TrainOutcome, TrainError> {
        run_loop(self, options)
    }
}

impl Iterate for Trainer {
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

    fn fresh_evaluation(
        &mut self,
        envs: Option<usize>,
        rounds: usize,
        seed: u64,
        sequential: Option<f64>,
    ) -> Result<crate::learn::eval::EvalResult, TrainError> {
        Trainer::fresh_evaluation(self, envs, rounds, seed, sequential)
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
        options.max_iterations.unwrap_or(u64::MAX)
    }

    fn detail(&self, m: &IterationMetrics) -> ProgressDetail {
        ProgressDetail::Ppo {
            mean_return: m.mean_return,
            valid_contacts: m.candidates_valid as f64 / m.candidates_sampled.max(1) as f64,
        }
    }

    fn checkpoint(&self) -> Result<(), TrainError> {
        Trainer::checkpoint(self)
    }

    fn run_dir(&self) -> &Path {
        &self.run_dir
    }

    fn config(&self) -> &EnvConfig {
        &self.config
    }
}

/// The trainer a plan variant's algorithm needs: PPO, or CEM for TrajOpt-Rew.
pub enum AnyTrainer {
    Ppo(Box<Trainer>),
    Cem(Box<crate::learn::cem::CemTrainer>),
}

impl AnyTrainer {
    /// A fresh run (`resume` false) or one continued from the checkpoint in `run_dir`.
    pub fn start(
        config: &EnvConfig,
        variant: &str,
        run_dir: &Path,
        options: &TrainOptions,
        resume: bool,
    ) -> Result<AnyTrainer, TrainError> {
        use crate::learn::cem::CemTrainer;
        Ok(match (config.train.algorithm, resume) {
            (Algorithm::Cem, false) => AnyTrainer::Cem(Box::new(CemTrainer::new(
                config, variant, run_dir, options,
            )?)),
            (Algorithm::Cem, true) => AnyTrainer::Cem(Box::new(CemTrainer::resume(
                config, variant, run_dir, options,
            )?)),
            (Algorithm::Ppo, false) => {
                AnyTrainer::Ppo(Box::new(Trainer::new(config, variant, run_dir, options)?))
            }
            (Algorithm::Ppo, true) => AnyTrainer::Ppo(Box::new(Trainer::resume(
                config, variant, run_dir, options,
            )?)),
        })
    }

    pub fn num_envs(&self) -> usize {
        match self {
            AnyTrainer::Ppo(t) => t.learner.num_envs(),
            AnyTrainer::Cem(t) => t.learner.num_envs(),
        }
    }

    pub fn run(&mut self, options: &TrainOptions) -> Result<TrainOutcome, TrainError> {
        match self {
            AnyTrainer::Ppo(t) => t.run(options),
            AnyTrainer::Cem(t) => t.run(options),
        }
    }
}

/// Opens `metrics.csv` for appending after keeping its header and the rows of iterations up to
/// `iteration` (what a resumed run has not redone).
pub(crate) fn open_metrics(path: &Path, iteration: u64) -> Result<fs::File, TrainError> {
    let mut kept = vec![METRICS_COLUMNS.to_string()];
    let width = METRICS_COLUMNS.split(',').count();
    if iteration > 0
        && let Ok(text) = fs::read_to_string(path)
    {
        kept.extend(
            text.lines()
                .skip(1)
                .filter(|line| {
                    line.split(',')
                        .next()
                        .and_then(|v| v.parse::<u64>().ok())
                        .is_some_and(|i| i <= iteration)
                })
                // A run begun by an older zerobot has fewer columns: its rows are padded
                // with blanks to the header's width.
                .map(|line| {
                    let missing = width.saturating_sub(line.split(',').count());
                    format!("{line}{}", ",".repeat(missing))
                }),
        );
    }
    write_atomic(path, (kept.join("\n") + "\n").as_bytes())?;
    fs::OpenOptions::new()
        .append(true)
        .open(path)
        .map_err(io("open", path))
}

/// Writes `bytes` to `path` atomically (the plan crate's [`zerobot_plan::files::write_atomic`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), TrainError> {
    zerobot_plan::files::write_atomic(path, bytes).map_err(io("write", path))
}

pub fn checkpoint_dir(run_dir: &Path) -> PathBuf {
    run_dir.join("checkpoint")
}

fn save_checkpoint(
    run_dir: &Path,
    model: &ActorCritic,
    optimizer: &ModuleOptimizer,
    state: &TrainState,
) -> Result<(), TrainError> {
    let dir = checkpoint_dir(run_dir);
    let tmp = run_dir.join("checkpoint.tmp");
    let old = run_dir.join("checkpoint.old");
    let _ = fs::remove_dir_all(&tmp);
    fs::create_dir_all(&tmp).map_err(io("create", &tmp))?;
    let record = |e: burn::store::RecordError| TrainError::Checkpoint {
        path: tmp.clone(),
        reason: e.to_string(),
    };
    let model_bytes = model.clone().into_record().into_bytes().map_err(record)?;
    let optimizer_bytes = optimizer.into_bytes().map_err(record)?;
    let state_json = serde_json::to_vec_pretty(state).map_err(|e| TrainError::Checkpoint {
        path: tmp.clone(),
        reason: e.to_string(),
    })?;
    for (name, bytes) in [
        ("model.bpk", &model_bytes[..]),
        ("optimizer.bpk", &optimizer_bytes[..]),
        ("state.json", &state_json[..]),
    ] {
        let path = tmp.join(name);
        let mut file = fs::File::create(&path).map_err(io("create", &path))?;
        file.write_all(bytes).map_err(io("write", &path))?;
        file.sync_all().map_err(io("write", &path))?;
    }
    // checkpoint → checkpoint.old, checkpoint.tmp → checkpoint: a crash in between leaves
    // checkpoint.old, which `load` falls back to.
    let _ = fs::remove_dir_all(&old);
    if dir.exists() {
        fs::rename(&dir, &old).map_err(io("rename", &dir))?;
    }
    fs::rename(&tmp, &dir).map_err(io("rename", &tmp))?;
    let _ = fs::remove_dir_all(&old);
    Ok(())
}

/// Loads the checkpoint of `dir` (or the `.old` one a crash left) into `model` and `optimizer`.
pub fn load_checkpoint(
    dir: &Path,
    model: ActorCritic,
    optimizer: ModuleOptimizer,
) -> Result<(ActorCritic, ModuleOptimizer, TrainState), TrainError> {
    let dir = if dir.join("state.json").exists() {
        dir.to_path_buf()
    } else {
        dir.with_file_name("checkpoint.old")
    };
    let bad = |reason: String| TrainError::Checkpoint {
        path: dir.clone(),
        reason,
    };
    let read = |name: &str| fs::read(dir.join(name)).map_err(|e| bad(format!("{name}: {e}")));
    let state: TrainState = serde_json::from_slice(&read("state.json")?)
        .map_err(|e| bad(format!("state.json: {e}")))?;
    let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(read("model.bpk")?))
        .map_err(|e| bad(format!("model.bpk: {e}")))?;
    let model =
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| model.load_record(record)))
            .map_err(|_| bad("model.bpk does not fit this task's networks".into()))?;
    let optimizer = optimizer
        .from_bytes(Bytes::from_bytes_vec(read("optimizer.bpk")?))
        .map_err(|e| bad(format!("optimizer.bpk: {e}")))?;
    Ok((model, optimizer, state))
}

/// Whether `config`'s networks carry a selection critic: `contact_sampler.selection_ema` > 0 in
/// the contact action space, the one that scores candidates (a NoContAct variant of the same
/// task has nothing for it to score).
pub fn has_selection_critic(config: &EnvConfig) -> bool {
    config.train.action_space.kind == ActionKind::Contact
        && config.train.action_space.sampler.selection_ema > 0.0
}

/// Loads only the networks and the observation statistics (evaluation).
pub fn load_policy(
    run_dir: &Path,
    config: &EnvConfig,
    observation_size: usize,
    action_size: usize,
) -> Result<(ActorCritic, TrainState), TrainError> {
    let ppo = config.train.ppo.clone().unwrap_or_else(default_ppo);
    let hidden: Vec<usize> = ppo.hidden.iter().map(|&h| h.max(1) as usize).collect();
    let device = training_device();
    let model = ActorCritic::new(
        observation_size,
        action_size,
        &hidden,
        INITIAL_LOG_STD,
        0,
        &device,
    )
    .with_selection_critic(has_selection_critic(config));
    let (model, _, state) =
        load_checkpoint(&checkpoint_dir(run_dir), model, AdamConfig::new().init())?;
    Ok((model, state))
}
