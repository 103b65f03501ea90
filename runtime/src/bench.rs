//! Simulation throughput with random actions: what `zerobot bench sim` reports.

use std::time::Instant;

use crate::env::Action;
use crate::error::{BuildError, EnvError};
use crate::math::SplitMix64;
use crate::vec_env::VecEnv;
use crate::world::EnvConfig;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchResult {
    pub envs: usize,
    pub threads: usize,
    /// Physics steps of all envs together per wall-clock second.
    pub physics_steps_per_s: f64,
    /// Control steps of all envs together per wall-clock second.
    pub control_steps_per_s: f64,
    /// Wall-clock time of one physics step of one world, on one thread (`threads` × wall time
    /// ÷ physics steps).
    pub us_per_world_step: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error(transparent)]
    Build(#[from] BuildError),
    #[error(transparent)]
    Env(#[from] EnvError),
}

/// Steps `envs` envs of `config` for `control_steps` control steps with uniformly random
/// end-effector deltas (within the plan's step limits) and a random gripper command, on a pool of
/// `threads` threads. Resets (episode ends, NaN, workspace) are part of the timing, as in training.
pub fn bench_sim(
    config: &EnvConfig,
    envs: usize,
    threads: usize,
    control_steps: usize,
) -> Result<BenchResult, BenchError> {
    let mut vec_env = VecEnv::new(config, envs, Some(threads))?;
    let limits = &config.train.action_space;
    let (max_t, max_r) = (
        limits.max_step_translation as f32,
        limits.max_step_rotation as f32,
    );
    let mut rng = SplitMix64::new(0xBE7C);
    let mut uniform = |scale: f32| (rng.next_f64() as f32 * 2.0 - 1.0) * scale;
    let mut batches = Vec::with_capacity(control_steps);
    for _ in 0..control_steps {
        let actions: Vec<Action> = (0..envs)
            .map(|_| Action {
                translation: [uniform(max_t), uniform(max_t), uniform(max_t)],
                rotation: [uniform(max_r), uniform(max_r), uniform(max_r)],
                close: uniform(1.0) > 0.0,
            })
            .collect();
        batches.push(actions);
    }
    let start = Instant::now();
    for actions in &batches {
        vec_env.step(actions)?;
    }
    let seconds = start.elapsed().as_secs_f64().max(1e-9);
    let control = (envs * control_steps) as f64;
    let physics = control * f64::from(config.sim.substeps.max(1));
    Ok(BenchResult {
        envs,
        threads,
        physics_steps_per_s: physics / seconds,
        control_steps_per_s: control / seconds,
        us_per_world_step: seconds * 1e6 * threads as f64 / physics,
    })
}
