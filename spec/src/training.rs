//! `randomize:`, `sim:` and `training:` — resets, physics rates and the learning budget.

use schemars::JsonSchema;
use serde::Deserialize;

use crate::span::Sp;

/// Randomisation of the initial pose at every reset (for generalisation tasks).
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RandomizeSpec {
    /// Full extent `[x, y]` in metres of the square the initial position is drawn from, centred
    /// on the observed position (NovelPoses: `[0.2, 0.2]`).
    #[serde(default)]
    pub position_xy: Option<Sp<[f64; 2]>>,
    /// Range `[low, high]` in degrees added to the observed yaw (`[-180, 180]` for any yaw).
    #[serde(default)]
    pub yaw_deg: Option<Sp<[f64; 2]>>,
}

/// Physics and control rates.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SimSpec {
    /// Physics time step, seconds. Default 0.005 (200 Hz).
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub physics_dt: Option<Sp<f64>>,
    /// Control period, seconds; a whole multiple of `physics_dt`. Default 0.05 (20 Hz).
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub control_dt: Option<Sp<f64>>,
    /// Constraint solver iterations per physics step. Default 4.
    #[serde(default)]
    #[schemars(range(min = 1))]
    pub solver_iterations: Option<Sp<u32>>,
    /// Continuous collision detection (rapier's CCD: a dynamic body that moves more than half its
    /// thinnest extent in one step is swept against the fixed bodies). For objects that move
    /// fast, e.g. thrown or falling far; at a palm's speeds speculative contacts suffice and the
    /// sweeps cost about a quarter of a contact-rich step. Default false.
    #[serde(default)]
    pub ccd: Option<Sp<bool>>,
    /// The object is dropped from this height above its resting pose at reset, metres, and
    /// settles before the episode starts (avoids interpenetration). Default 0.005.
    #[serde(default)]
    #[schemars(range(min = 0))]
    pub drop_height: Option<Sp<f64>>,
}

/// The most parallel envs one process runs: a bound on `training.envs` and on every `--envs`
/// (memory is checked against the machine besides).
pub const MAX_ENVS: u32 = 65_536;

/// The learning budget and its hyperparameters. Every key has a documented default.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TrainingSpec {
    /// Parallel simulated environments, 1 to 65536. Default 64.
    #[serde(default)]
    #[schemars(range(min = 1, max = 65536))]
    pub envs: Option<Sp<u32>>,
    /// Wall-clock budget in seconds; training stops at it. Default 400.
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub time_limit_s: Option<Sp<f64>>,
    /// Training stops when the simulated success rate reaches this fraction. Default 0.8.
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0), range(max = 1))]
    pub success_threshold: Option<Sp<f64>>,
    /// Seeds to train with, one run each. Default `[0]`.
    #[serde(default)]
    pub seeds: Option<Sp<Vec<Sp<u64>>>>,
    /// Control steps before an episode times out, 1 to 100000. Default: the sum of the stages'
    /// policy steps.
    #[serde(default)]
    #[schemars(range(min = 1, max = 100000))]
    pub episode_steps: Option<Sp<u32>>,
    /// Surface points of the goal-flow reward, 1 to 100000. Default 400.
    #[serde(default)]
    #[schemars(range(min = 1, max = 100000))]
    pub flow_points: Option<Sp<u32>>,
    /// Residual actions are added to the goal-flow vector scaled by this. Default 0.3.
    #[serde(default)]
    #[schemars(range(min = 0))]
    pub flow_action_scale: Option<Sp<f64>>,
    /// While a grasp's fingers close, the goal-flow base waits: only the residuals move the
    /// gripper until the fingers squeeze the object or close on nothing (at most the motors'
    /// closing ramp, 0.25 s for the Franka hand). Default false: the base moves the gripper from
    /// the grasp's first step.
    #[serde(default)]
    pub grasp_base_waits: Option<Sp<bool>>,
    /// Largest end-effector translation per control step, metres. Default 0.02.
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub max_step_translation: Option<Sp<f64>>,
    /// Largest end-effector rotation per control step, degrees. Default 10.
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub max_step_rotation_deg: Option<Sp<f64>>,
    /// Save a checkpoint every this many PPO iterations. Default 10.
    #[serde(default)]
    #[schemars(range(min = 1))]
    pub checkpoint_every: Option<Sp<u32>>,
    /// PPO hyperparameters.
    #[serde(default)]
    pub ppo: Option<PpoSpec>,
    /// The contact action space's sampler.
    #[serde(default)]
    pub contact_sampler: Option<ContactSamplerSpec>,
}

/// PPO hyperparameters (defaults after CleanRL's continuous-control PPO, sized for a CPU).
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PpoSpec {
    /// Adam learning rate. Default 0.001.
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub learning_rate: Option<Sp<f64>>,
    /// Discount factor γ. Default 0.99.
    #[serde(default)]
    #[schemars(range(min = 0, max = 1))]
    pub gamma: Option<Sp<f64>>,
    /// GAE λ. Default 0.95.
    #[serde(default)]
    #[schemars(range(min = 0, max = 1))]
    pub gae_lambda: Option<Sp<f64>>,
    /// Clipping ε of the surrogate objective. Default 0.2.
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub clip: Option<Sp<f64>>,
    /// Control steps per env per rollout, 1 to 100000. Default 16.
    #[serde(default)]
    #[schemars(range(min = 1, max = 100000))]
    pub rollout_steps: Option<Sp<u32>>,
    /// Passes over each rollout, 1 to 1000. Default 5.
    #[serde(default)]
    #[schemars(range(min = 1, max = 1000))]
    pub epochs: Option<Sp<u32>>,
    /// Minibatches per epoch, 1 to 65536. Default 4.
    #[serde(default)]
    #[schemars(range(min = 1, max = 65536))]
    pub minibatches: Option<Sp<u32>>,
    /// Value-loss coefficient. Default 0.5.
    #[serde(default)]
    #[schemars(range(min = 0))]
    pub value_coef: Option<Sp<f64>>,
    /// Entropy-bonus coefficient. Default 0.
    #[serde(default)]
    #[schemars(range(min = 0))]
    pub entropy_coef: Option<Sp<f64>>,
    /// Global gradient-norm clip. Default 0.5.
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub max_grad_norm: Option<Sp<f64>>,
    /// An update stops after the first epoch whose mean approximate KL divergence between the
    /// rollout's policy and the updated one exceeds this (CleanRL's and Stable-Baselines3's
    /// `target_kl`). Default: none, every epoch runs.
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub target_kl: Option<Sp<f64>>,
    /// Hidden layer widths of the policy and value MLPs: 1 to 8 layers, each 1 to 4096 wide.
    /// Default `[64, 64]`.
    #[serde(default)]
    #[schemars(length(min = 1, max = 8), inner(range(min = 1, max = 4096)))]
    pub hidden: Option<Sp<Vec<Sp<u32>>>>,
}

/// The contact action space: N candidates, p = (1−K)·softmax(V/T) + K/N, value warm-up.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ContactSamplerSpec {
    /// Candidates N sampled per decision, 1 to 4096. Default 512.
    #[serde(default)]
    #[schemars(range(min = 1, max = 4096))]
    pub candidates: Option<Sp<u32>>,
    /// Uniform-mixing probability K after warm-up, 0 to 1. Default 0.1.
    #[serde(default)]
    #[schemars(range(min = 0, max = 1))]
    pub uniform_k: Option<Sp<f64>>,
    /// Softmax temperature T over values. Default 0.1.
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub temperature: Option<Sp<f64>>,
    /// Value warm-up: episodes per env sampled with `warmup_k`, at most 10000. Default 20.
    #[serde(default)]
    #[schemars(range(max = 10000))]
    pub warmup_episodes: Option<Sp<u32>>,
    /// K during warm-up (mostly uniform). Default 0.9.
    #[serde(default)]
    #[schemars(range(min = 0, max = 1))]
    pub warmup_k: Option<Sp<f64>>,
    /// Extra standoff between the gripper and the object's surface at a push contact pose (added
    /// to the fingertip's own clearance), metres. Default 0.005.
    #[serde(default)]
    #[schemars(range(min = 0))]
    pub contact_margin: Option<Sp<f64>>,
    /// Decay per PPO update of the selection critic: candidates are scored by an exponential
    /// moving average of V's parameters (θ̄ ← d·θ̄ + (1 − d)·θ after every update), in training
    /// and at test time, instead of by V itself; 0 to below 1. Default 0 (V itself, the paper's).
    #[serde(default)]
    #[schemars(range(min = 0))]
    #[schemars(extend("exclusiveMaximum" = 1))]
    pub selection_ema: Option<Sp<f64>>,
    /// Weight of the value anchor: V's loss also holds V's values of candidates that the
    /// rollout's contact decisions did not take (16 per decision) at their values before the
    /// update, so that fitting V on the contacts training visits does not reorder the ones it
    /// stopped visiting. Default 0 (none, the paper's).
    #[serde(default)]
    #[schemars(range(min = 0))]
    pub value_anchor: Option<Sp<f64>>,
}
