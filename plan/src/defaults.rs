//! Every default the compiler's lowering resolves, in one place (docs/task-format.md lists them;
//! the schema's descriptions quote them, `compiler/tests/schema_defaults.rs` checks that). The
//! runtime's own fallbacks (PPO hyperparameters for a plan without them, the built-in gripper)
//! are these too.

pub const DEPTH_SCALE: f64 = 0.001;
pub const OBJECT_MASS: f64 = 0.2;
pub const FRICTION: f64 = 0.8;
pub const RESTITUTION: f64 = 0.0;
pub const MAX_CONVEX_HULLS: u32 = 16;
pub const GRIP_FORCE: f64 = 70.0;
pub const BUILTIN_GRIPPER: &str = "builtin:franka_hand";
pub const WORKSPACE_MIN: [f64; 3] = [-0.5, -1.0, -0.3];
pub const WORKSPACE_MAX: [f64; 3] = [1.5, 1.0, 1.5];
/// The table of a scene without `scene.background`.
pub const TABLE_SIZE: [f64; 3] = [1.2, 1.0, 0.04];
pub const TABLE_CENTRE: [f64; 3] = [0.5, 0.0, -0.02];

pub const PHYSICS_DT: f64 = 0.005;
pub const CONTROL_DT: f64 = 0.05;
pub const SOLVER_ITERATIONS: u32 = 4;
/// rapier's continuous collision detection (CCD) is off by default: at these tasks' speeds
/// (the palm moves at most 2 mm per 5 ms step) speculative contacts catch every approach, and
/// the sweeps were about a quarter of a contact-rich step (docs/benchmarks.md, "The allocator and
/// CCD"). `sim.ccd: true` turns it on for fast objects.
pub const CCD: bool = false;
pub const DROP_HEIGHT: f64 = 0.005;
pub const GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

pub const POLICY_STEPS: u32 = 10;
pub const ENVS: u32 = 64;
pub const TIME_LIMIT_S: f64 = 400.0;
pub const SUCCESS_THRESHOLD: f64 = 0.8;
pub const SEED: u64 = 0;
pub const FLOW_POINTS: u32 = 400;
pub const FLOW_ACTION_SCALE: f64 = 0.3;
/// A grasp's goal-flow base moves the gripper from its first step (what every run before the
/// key did); `true` makes it wait while the fingers close.
pub const GRASP_BASE_WAITS: bool = false;
pub const MAX_STEP_TRANSLATION: f64 = 0.02;
pub const MAX_STEP_ROTATION_DEG: f64 = 10.0;
pub const CHECKPOINT_EVERY: u32 = 10;
/// NoContAct-Rew and TrajOpt-Rew: weight of the gripper–object contact reward.
pub const CONTACT_REWARD_SCALE: f64 = 0.1;

pub const LEARNING_RATE: f64 = 1e-3;
pub const GAMMA: f64 = 0.99;
pub const GAE_LAMBDA: f64 = 0.95;
pub const CLIP: f64 = 0.2;
pub const ROLLOUT_STEPS: u32 = 16;
pub const EPOCHS: u32 = 5;
pub const MINIBATCHES: u32 = 4;
pub const VALUE_COEF: f64 = 0.5;
pub const ENTROPY_COEF: f64 = 0.0;
pub const MAX_GRAD_NORM: f64 = 0.5;
pub const HIDDEN: [u32; 2] = [64, 64];

/// 512, not 64: with ~20 % of a push's candidates valid (slide_bowl), 64 leave the argmax ~12 to
/// choose from; the same trained policy judged with 512 scores 91-95 % against 67-77 % with 64, and
/// slide_bowl's five seeds confirm 80 % in a median of 51.3 s with 512, 87.3 s with 256, and not
/// within 400 s with 64, at ~1.1 s per iteration either way (docs/benchmarks.md, "How many contact
/// candidates").
pub const CANDIDATES: u32 = 512;
pub const UNIFORM_K: f64 = 0.1;
pub const TEMPERATURE: f64 = 0.1;
/// 20, not 2: the first 20 episodes per env sample contacts mostly uniformly (K = `WARMUP_K`), so
/// the value network sees the whole range of contacts before its softmax (T = 0.1) narrows them.
/// Measured (docs/benchmarks.md, "A 20-episode value warm-up by default"): confirmed 80 % after a
/// median of 5 iterations against 15 on slide_bowl, 75 against 110 on novel_poses, 120 against
/// 220 on pull_from_shelf (5 seeds each); open_microwave as fast or faster; multistage_book and
/// push_up_ramp unchanged; grasp_handle worse on two of three seeds, so its task file keeps 2.
pub const WARMUP_EPISODES: u32 = 20;
pub const WARMUP_K: f64 = 0.9;
pub const CONTACT_MARGIN: f64 = 0.005;
/// 0: candidates are scored by V itself, as the paper does (`contact_sampler.selection_ema`).
pub const SELECTION_EMA: f64 = 0.0;
/// 0: V's loss is the paper's, no anchor on the untaken candidates (`contact_sampler.value_anchor`).
pub const VALUE_ANCHOR: f64 = 0.0;

pub const CEM_POPULATION: u32 = 64;
pub const CEM_ELITES: u32 = 8;
pub const CEM_ITERATIONS: u32 = 1000;
pub const CEM_MIN_STD: f64 = 0.05;

/// The default mesh library of the ACDC-NN baseline, relative to the task file.
pub const ACDC_LIBRARY: &str = "assets/library";

/// The PPO hyperparameters of a plan that gives none (the lowering's defaults).
pub fn default_ppo() -> crate::PpoConfig {
    crate::PpoConfig {
        learning_rate: LEARNING_RATE,
        gamma: GAMMA,
        gae_lambda: GAE_LAMBDA,
        clip: CLIP,
        rollout_steps: ROLLOUT_STEPS,
        epochs: EPOCHS,
        minibatches: MINIBATCHES,
        value_coef: VALUE_COEF,
        entropy_coef: ENTROPY_COEF,
        max_grad_norm: MAX_GRAD_NORM,
        hidden: HIDDEN.to_vec(),
        normalize_observations: true,
        normalize_rewards: true,
        target_kl: None,
    }
}
