//! `sim:`, `randomize:` and `training:` with their defaults.

use zerobot_spec::training::{ContactSamplerSpec, PpoSpec, RandomizeSpec, SimSpec, TrainingSpec};
use zerobot_spec::{Diagnostic, Sp};

use super::Lowerer;
use crate::defaults as d;
use crate::plan::{CemConfig, PpoConfig, ResetConfig, SamplerConfig};

/// Physics rates and solver settings: `(physics_dt, control_dt, substeps, solver_iterations, ccd,
/// drop_height)`.
pub(crate) struct Rates {
    pub physics_dt: f64,
    pub control_dt: f64,
    pub substeps: u32,
    pub solver_iterations: u32,
    pub ccd: bool,
    pub drop_height: f64,
}

pub(crate) fn lower_rates(lowerer: &mut Lowerer, sim: Option<&SimSpec>) -> Rates {
    let physics_dt = sim.map_or(d::PHYSICS_DT, |s| Lowerer::or(&s.physics_dt, d::PHYSICS_DT));
    let control_dt = sim.map_or(d::CONTROL_DT, |s| Lowerer::or(&s.control_dt, d::CONTROL_DT));
    let ratio = control_dt / physics_dt;
    let substeps = ratio.round();
    if (ratio - substeps).abs() > 1e-6 * ratio.max(1.0) || !(1.0..=10_000.0).contains(&substeps) {
        let span = sim
            .and_then(|s| s.control_dt.as_ref().or(s.physics_dt.as_ref()))
            .map(|v| v.span)
            .unwrap_or_default();
        lowerer.report(
            Diagnostic::new(
                "compiler::control_rate",
                span,
                format!("`sim.control_dt` ({control_dt} s) is not a whole multiple of `sim.physics_dt` ({physics_dt} s)"),
            )
            .label("not a multiple of physics_dt")
            .help("each control step runs a whole number of physics steps (1 to 10000): e.g. physics_dt 0.005 with control_dt 0.05"),
        );
    }
    Rates {
        physics_dt,
        control_dt,
        substeps: substeps.clamp(1.0, 10_000.0) as u32,
        solver_iterations: sim.map_or(d::SOLVER_ITERATIONS, |s| {
            Lowerer::or(&s.solver_iterations, d::SOLVER_ITERATIONS)
        }),
        ccd: sim.map_or(d::CCD, |s| Lowerer::or(&s.ccd, d::CCD)),
        drop_height: sim.map_or(d::DROP_HEIGHT, |s| {
            Lowerer::or(&s.drop_height, d::DROP_HEIGHT)
        }),
    }
}

pub(crate) fn lower_reset(
    lowerer: &mut Lowerer,
    randomize: Option<&RandomizeSpec>,
    drop_height: f64,
) -> ResetConfig {
    let position_xy = randomize.and_then(|r| r.position_xy.as_ref());
    if let Some(extent) = position_xy
        && extent.value.iter().any(|v| *v < 0.0)
    {
        lowerer.report(
                Diagnostic::new(
                    "compiler::not_positive",
                    extent.span,
                    format!("`randomize.position_xy` {:?} has a negative extent", extent.value),
                )
                .label("negative extent")
                .help("give the full side lengths [x, y] in metres of the square the start is drawn from, e.g. [0.2, 0.2]"),
            );
    }
    let yaw = randomize.and_then(|r| r.yaw_deg.as_ref());
    if let Some(range) = yaw {
        check_range(lowerer, "randomize.yaw_deg", range);
    }
    ResetConfig {
        position_xy: position_xy.map_or([0.0, 0.0], |p| p.value),
        yaw: yaw.map_or([0.0, 0.0], |y| y.value.map(f64::to_radians)),
        drop_height,
    }
}

fn check_range(lowerer: &mut Lowerer, key: &str, range: &Sp<[f64; 2]>) {
    let [low, high] = range.value;
    if low > high {
        lowerer.report(
            Diagnostic::new(
                "compiler::range_inverted",
                range.span,
                format!("`{key}` [{low}, {high}]: the low end is above the high end"),
            )
            .label("low > high")
            .help(format!("write `[{high}, {low}]`")),
        );
    }
}

/// Training settings shared by all variants.
pub(crate) struct Training {
    pub envs: u32,
    pub time_limit_s: f64,
    pub success_threshold: f64,
    pub seeds: Vec<u64>,
    pub episode_steps: Option<u32>,
    pub flow_points: u32,
    pub flow_action_scale: f64,
    pub grasp_base_waits: bool,
    pub max_step_translation: f64,
    pub max_step_rotation: f64,
    pub checkpoint_every: u32,
    pub ppo: PpoConfig,
    pub sampler: SamplerConfig,
    pub cem: CemConfig,
}

pub(crate) fn lower_training(lowerer: &mut Lowerer, training: Option<&TrainingSpec>) -> Training {
    let get_u32 = |f: fn(&TrainingSpec) -> &Option<Sp<u32>>, default| {
        training.map_or(default, |t| Lowerer::or(f(t), default))
    };
    let get_f64 = |f: fn(&TrainingSpec) -> &Option<Sp<f64>>, default| {
        training.map_or(default, |t| Lowerer::or(f(t), default))
    };
    let seeds = match training.and_then(|t| t.seeds.as_ref()) {
        None => vec![d::SEED],
        Some(seeds) => {
            if seeds.value.is_empty() {
                lowerer.report(
                    Diagnostic::new("compiler::no_seeds", seeds.span, "`training.seeds` is empty")
                        .label("no seed")
                        .help("give at least one seed, e.g. `[0, 1, 2, 3, 4]`, or leave the key out for `[0]`"),
                );
            }
            let mut unique: Vec<u64> = Vec::new();
            for seed in &seeds.value {
                if unique.contains(&seed.value) {
                    lowerer.report(
                        Diagnostic::new(
                            "compiler::duplicate_seed",
                            seed.span,
                            format!("seed {} is listed twice", seed.value),
                        )
                        .label("listed again")
                        .help("each seed trains one run; list each once"),
                    );
                } else {
                    unique.push(seed.value);
                }
            }
            unique
        }
    };
    Training {
        envs: get_u32(|t| &t.envs, d::ENVS),
        time_limit_s: get_f64(|t| &t.time_limit_s, d::TIME_LIMIT_S),
        success_threshold: get_f64(|t| &t.success_threshold, d::SUCCESS_THRESHOLD),
        seeds,
        episode_steps: training
            .and_then(|t| t.episode_steps.as_ref())
            .map(|v| v.value),
        flow_points: get_u32(|t| &t.flow_points, d::FLOW_POINTS),
        flow_action_scale: get_f64(|t| &t.flow_action_scale, d::FLOW_ACTION_SCALE),
        grasp_base_waits: training.map_or(d::GRASP_BASE_WAITS, |t| {
            Lowerer::or(&t.grasp_base_waits, d::GRASP_BASE_WAITS)
        }),
        max_step_translation: get_f64(|t| &t.max_step_translation, d::MAX_STEP_TRANSLATION),
        max_step_rotation: get_f64(|t| &t.max_step_rotation_deg, d::MAX_STEP_ROTATION_DEG)
            .to_radians(),
        checkpoint_every: get_u32(|t| &t.checkpoint_every, d::CHECKPOINT_EVERY),
        ppo: lower_ppo(lowerer, training.and_then(|t| t.ppo.as_ref())),
        sampler: lower_sampler(training.and_then(|t| t.contact_sampler.as_ref())),
        cem: CemConfig {
            population: d::CEM_POPULATION,
            elites: d::CEM_ELITES,
            iterations: d::CEM_ITERATIONS,
            min_std: d::CEM_MIN_STD,
        },
    }
}

fn lower_ppo(lowerer: &mut Lowerer, ppo: Option<&PpoSpec>) -> PpoConfig {
    let f = |get: fn(&PpoSpec) -> &Option<Sp<f64>>, default| {
        ppo.map_or(default, |p| Lowerer::or(get(p), default))
    };
    let u = |get: fn(&PpoSpec) -> &Option<Sp<u32>>, default| {
        ppo.map_or(default, |p| Lowerer::or(get(p), default))
    };
    let hidden = match ppo.and_then(|p| p.hidden.as_ref()) {
        None => d::HIDDEN.to_vec(),
        Some(hidden) => {
            if hidden.value.is_empty() || hidden.value.iter().any(|w| w.value == 0) {
                lowerer.report(
                    Diagnostic::new(
                        "compiler::not_positive",
                        hidden.span,
                        "`training.ppo.hidden` needs at least one layer, each at least 1 wide",
                    )
                    .label("empty layer list or zero width")
                    .help("e.g. `hidden: [64, 64]`"),
                );
            }
            hidden.value.iter().map(|w| w.value).collect()
        }
    };
    PpoConfig {
        learning_rate: f(|p| &p.learning_rate, d::LEARNING_RATE),
        gamma: f(|p| &p.gamma, d::GAMMA),
        gae_lambda: f(|p| &p.gae_lambda, d::GAE_LAMBDA),
        clip: f(|p| &p.clip, d::CLIP),
        rollout_steps: u(|p| &p.rollout_steps, d::ROLLOUT_STEPS),
        epochs: u(|p| &p.epochs, d::EPOCHS),
        minibatches: u(|p| &p.minibatches, d::MINIBATCHES),
        value_coef: f(|p| &p.value_coef, d::VALUE_COEF),
        entropy_coef: f(|p| &p.entropy_coef, d::ENTROPY_COEF),
        max_grad_norm: f(|p| &p.max_grad_norm, d::MAX_GRAD_NORM),
        hidden,
        normalize_observations: true,
        normalize_rewards: true,
        target_kl: ppo.and_then(|p| p.target_kl.as_ref()).map(|t| t.value),
    }
}

fn lower_sampler(sampler: Option<&ContactSamplerSpec>) -> SamplerConfig {
    let f = |get: fn(&ContactSamplerSpec) -> &Option<Sp<f64>>, default| {
        sampler.map_or(default, |s| Lowerer::or(get(s), default))
    };
    let u = |get: fn(&ContactSamplerSpec) -> &Option<Sp<u32>>, default| {
        sampler.map_or(default, |s| Lowerer::or(get(s), default))
    };
    SamplerConfig {
        candidates: u(|s| &s.candidates, d::CANDIDATES),
        uniform_k: f(|s| &s.uniform_k, d::UNIFORM_K),
        temperature: f(|s| &s.temperature, d::TEMPERATURE),
        warmup_episodes: u(|s| &s.warmup_episodes, d::WARMUP_EPISODES),
        warmup_k: f(|s| &s.warmup_k, d::WARMUP_K),
        contact_margin: f(|s| &s.contact_margin, d::CONTACT_MARGIN),
        selection_ema: f(|s| &s.selection_ema, d::SELECTION_EMA),
        value_anchor: f(|s| &s.value_anchor, d::VALUE_ANCHOR),
    }
}
