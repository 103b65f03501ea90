//! Simulation throughput: random actions (`zerobot bench sim`), and the scripted push recorded for
//! a side-by-side run in MuJoCo (`zerobot bench mujoco`).

use std::time::Instant;

use rapier3d::math::Pose;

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

/// One physics step of a recorded motion: where the kinematic palm is put, and the finger
/// motors' target.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MotionStep {
    pub palm_position: [f32; 3],
    pub palm_quat_wxyz: [f32; 4],
    pub finger_target: f32,
}

/// A pose as the motion file writes it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WirePose {
    pub position: [f32; 3],
    pub quat_wxyz: [f32; 4],
}

impl WirePose {
    pub fn of(pose: &Pose) -> WirePose {
        WirePose {
            position: pose.translation.to_array(),
            quat_wxyz: crate::math::quat_wxyz(pose.rotation.normalize()),
        }
    }
}

/// How the scripted push of [`bench_push`] pushes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PushStyle {
    /// Metres forward per control step at most (`None`: the plan's step limit).
    pub step: Option<f32>,
    /// Fingers open (two contacts: a stable push) instead of closed.
    pub open_fingers: bool,
}

/// The scripted push of `zerobot sim` from one start in every env, timed, with env 0's motion
/// recorded for another engine to replay (`zerobot bench mujoco`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PushRecording {
    pub envs: usize,
    pub threads: usize,
    pub control_steps: usize,
    pub substeps: u32,
    pub physics_dt: f64,
    /// Physics steps of all envs together per wall-clock second (the stepping alone: the
    /// scripted policy's own time is left out, as the replaying engine has none).
    pub physics_steps_per_s: f64,
    /// Env 0 (every env starts the same): the object and the palm after the scripted
    /// placement, the fingers' joint values, then the motion, one entry per physics step.
    pub object_start: WirePose,
    pub palm_start: WirePose,
    pub fingers_start: [f32; 2],
    pub motion: Vec<MotionStep>,
    /// Where env 0's object was after each control step.
    #[serde(default)]
    pub object_path: Vec<[f32; 3]>,
    /// Where env 0's object ended.
    pub object_end: WirePose,
    /// The envs' objects' end positions spread (the largest distance from env 0's), metres:
    /// zero when the same start gives the same physics in every env.
    pub end_spread_m: f32,
    /// Whether the scripted policy could place the gripper behind the object (else the motion
    /// is random actions, which touch little).
    pub pushed: bool,
}

/// Runs `zerobot sim`'s scripted push for `control_steps` control steps in `envs` envs of
/// `config` (all reset from seed 0, so all start alike; episodes run on past the task's
/// horizon, no resets) on a pool of `threads` threads, pushing as `push` says.
pub fn bench_push(
    config: &EnvConfig,
    envs: usize,
    threads: usize,
    control_steps: usize,
    push: PushStyle,
) -> Result<PushRecording, BenchError> {
    let mut vec_env = VecEnv::new(config, envs, Some(threads))?;
    vec_env.set_auto_reset(false);
    vec_env.reset(&vec![0; envs])?;
    let mut policy = crate::scripted::PushPolicy::new(&vec_env, true, 0);
    if let Some(step) = push.step {
        policy = policy.with_push_step(step);
    }
    policy = policy.with_open_fingers(push.open_fingers);
    // The first call places every env's gripper (a teleport), before anything is timed.
    let mut actions = policy.actions(&mut vec_env)?;
    let env0 = vec_env.env(0)?;
    let context = vec_env.context().clone();
    let palm = |env: &crate::env::Env| {
        env.world
            .physics
            .bodies
            .get(env.world.gripper.palm)
            .map_or(Pose::IDENTITY, |b| *b.position())
    };
    let object_start = WirePose::of(&vec_env.object_pose(0)?);
    let palm_start = WirePose::of(&palm(env0));
    let fingers_start = context
        .scene
        .gripper
        .finger_values(&env0.world.physics, &env0.world.gripper);
    let dt = config.sim.physics_dt as f32;
    let mut motion = Vec::with_capacity(control_steps * config.sim.substeps.max(1) as usize);
    let mut object_path = Vec::with_capacity(control_steps);
    let mut seconds = 0.0;
    for step in 0..control_steps {
        if step > 0 {
            actions = policy.actions(&mut vec_env)?;
        }
        let env0 = vec_env.env(0)?;
        let mut command = env0.episode.command;
        command.closed = actions[0].close;
        for world_from_palm in env0.palm_path(&context, &actions[0]) {
            command.finger_target = context.scene.gripper.next_finger_target(&command, dt);
            let pose = WirePose::of(&world_from_palm);
            motion.push(MotionStep {
                palm_position: pose.position,
                palm_quat_wxyz: pose.quat_wxyz,
                finger_target: command.finger_target,
            });
        }
        let started = Instant::now();
        vec_env.step(&actions)?;
        seconds += started.elapsed().as_secs_f64();
        object_path.push(vec_env.object_pose(0)?.translation.to_array());
    }
    let end = vec_env.object_pose(0)?;
    let mut end_spread_m = 0.0f32;
    for i in 1..envs {
        end_spread_m =
            end_spread_m.max((vec_env.object_pose(i)?.translation - end.translation).length());
    }
    let physics = (envs * control_steps) as f64 * f64::from(config.sim.substeps.max(1));
    Ok(PushRecording {
        envs,
        threads,
        control_steps,
        substeps: config.sim.substeps.max(1),
        physics_dt: config.sim.physics_dt,
        physics_steps_per_s: physics / seconds.max(1e-9),
        object_start,
        palm_start,
        fingers_start,
        motion,
        object_path,
        object_end: WirePose::of(&end),
        end_spread_m,
        pushed: policy.stats.pushes > 0,
    })
}
