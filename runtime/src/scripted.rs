//! A scripted pushing policy, for smoke runs of the env (`zerobot sim`), not for learning: at
//! the start of each episode the gripper is teleported, fingers closed, behind the object with
//! respect to the goal direction, and then pushes the object along the goal direction, steering
//! to stay behind it. Where the goal is not a horizontal displacement (a lift, a turn, a door),
//! or every teleport candidate is refused, the env gets uniformly random actions instead.

use rapier3d::math::{Pose, Rotation, Vector};

use crate::env::Action;
use crate::error::EnvError;
use crate::math::SplitMix64;
use crate::vec_env::VecEnv;

/// Goals displaced horizontally by less than this are not pushes, metres.
const MIN_PUSH_DISTANCE: f32 = 0.01;
/// Clearance between the gripper's lowest point and the object's bottom (the table), metres.
const FLOOR_CLEARANCE: f32 = 0.006;
/// Distances from the object's back face to the tool centre point, tried in order, metres.
const BACK_OFFS: [f32; 4] = [0.02, 0.035, 0.05, 0.08];
/// Gain on the sideways and height errors of the tool centre point, per control step.
const STEER_GAIN: f32 = 0.5;

/// What the policy does in one env this episode.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// The episode just started: the next call places the gripper.
    Start,
    /// Pushing along the goal direction, the tool centre point at `height`.
    Push {
        direction: Vector,
        height: f32,
    },
    Random,
}

/// Counters of what the policy did, for the report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PolicyStats {
    /// Episodes started with a teleport behind the object.
    pub pushes: usize,
    /// Episodes whose goal is not a horizontal displacement.
    pub not_a_push: usize,
    /// Episodes where every teleport candidate was refused.
    pub refused: usize,
}

pub struct PushPolicy {
    phases: Vec<Phase>,
    scripted: bool,
    rng: SplitMix64,
    max_translation: f32,
    max_rotation: f32,
    /// The push's forward step per control step, at most `max_translation`, metres.
    push_step: f32,
    /// Push with the fingers open (two contacts, a stable push) instead of closed (one).
    open_fingers: bool,
    pub stats: PolicyStats,
}

impl PushPolicy {
    /// A policy for every env of `vec_env`; `scripted = false` gives random actions only.
    pub fn new(vec_env: &VecEnv, scripted: bool, seed: u64) -> PushPolicy {
        let limits = &vec_env.context().scene.config.train.action_space;
        PushPolicy {
            phases: vec![
                if scripted {
                    Phase::Start
                } else {
                    Phase::Random
                };
                vec_env.num_envs()
            ],
            scripted,
            rng: SplitMix64::new(seed ^ 0x5C21_97ED),
            max_translation: limits.max_step_translation as f32,
            max_rotation: limits.max_step_rotation as f32,
            push_step: limits.max_step_translation as f32,
            open_fingers: false,
            stats: PolicyStats::default(),
        }
    }

    /// Pushes at most `step` metres forward per control step (the plan's step limit still
    /// bounds it): a slow push keeps the object against the fingers, where a fast one knocks it
    /// ahead (the physics of the knock is what engines disagree on most).
    pub fn with_push_step(mut self, step: f32) -> PushPolicy {
        self.push_step = step.clamp(0.0, self.max_translation);
        self
    }

    /// Pushes with the fingers open: two contacts straddle the object's back, a push that
    /// stays stable where a single closed-finger contact lets the object slide off to one side
    /// (which side is decided by the smallest difference: two engines cannot agree on it).
    pub fn with_open_fingers(mut self, open: bool) -> PushPolicy {
        self.open_fingers = open;
        self
    }

    /// Envs whose episode ended start over (the vector env has already reset them).
    pub fn episodes_ended(&mut self, dones: &[bool]) {
        if !self.scripted {
            return;
        }
        for (phase, _) in self.phases.iter_mut().zip(dones).filter(|(_, d)| **d) {
            *phase = Phase::Start;
        }
    }

    /// This control step's actions; teleports the gripper of envs that start an episode.
    pub fn actions(&mut self, vec_env: &mut VecEnv) -> Result<Vec<Action>, EnvError> {
        let mut actions = Vec::with_capacity(self.phases.len());
        for env in 0..self.phases.len() {
            if self.phases[env] == Phase::Start {
                self.phases[env] = self.place(vec_env, env)?;
            }
            let action = match self.phases[env] {
                Phase::Push { direction, height } => push_action(
                    vec_env,
                    env,
                    direction,
                    height,
                    self.push_step,
                    !self.open_fingers,
                )?,
                Phase::Start | Phase::Random => self.random_action(),
            };
            actions.push(action);
        }
        Ok(actions)
    }

    fn random_action(&mut self) -> Action {
        let (t, r) = (self.max_translation, self.max_rotation);
        let mut uniform = |scale: f32| (self.rng.next_f64() as f32 * 2.0 - 1.0) * scale;
        Action {
            translation: [uniform(t), uniform(t), uniform(t)],
            rotation: [uniform(r), uniform(r), uniform(r)],
            close: uniform(1.0) > 0.0,
        }
    }

    /// Teleports env `env`'s closed gripper behind the object, trying a few back-offs.
    fn place(&mut self, vec_env: &mut VecEnv, env: usize) -> Result<Phase, EnvError> {
        let world_from_object = vec_env.object_pose(env)?;
        let world_from_goal = vec_env.env(env)?.episode.world_from_goal;
        let mut to_goal = world_from_goal.translation - world_from_object.translation;
        to_goal.z = 0.0;
        let scene = vec_env.context().scene.clone();
        if to_goal.length() < MIN_PUSH_DISTANCE || scene.object_surface.vertices.is_empty() {
            self.stats.not_a_push += 1;
            return Ok(Phase::Random);
        }
        let direction = to_goal.normalize();
        let centre = world_from_object.translation;
        let (mut back, mut bottom, mut top) = (0.0f32, f32::INFINITY, f32::NEG_INFINITY);
        for &v in &scene.object_surface.vertices {
            let p = world_from_object.transform_point(v);
            back = back.max(-(p - centre).dot(direction));
            bottom = bottom.min(p.z);
            top = top.max(p.z);
        }
        let height = bottom + ((top - bottom) * 0.4).clamp(0.01, 0.04);
        let gripper = &scene.gripper;
        let rotation = (Rotation::from_rotation_z(direction.y.atan2(direction.x))
            * Rotation::from_rotation_x(std::f32::consts::PI))
        .normalize();
        let tcp_from_palm = gripper.palm_from_tcp.inverse();
        let q = if self.open_fingers {
            gripper.open_value()
        } else {
            gripper.closed_value()
        };
        for back_off in BACK_OFFS {
            let tcp = centre - direction * (back + back_off);
            let mut world_from_tcp = Pose::from_parts(Vector::new(tcp.x, tcp.y, height), rotation);
            // Lift the gripper until its lowest point clears the surface the object stands on.
            let lowest = gripper
                .world_shapes(&(world_from_tcp * tcp_from_palm), q)
                .iter()
                .map(|(pose, shape)| shape.compute_aabb(pose).mins.z)
                .fold(f32::INFINITY, f32::min);
            if lowest < bottom + FLOOR_CLEARANCE {
                world_from_tcp.translation.z += bottom + FLOOR_CLEARANCE - lowest;
            }
            let world_from_palm = world_from_tcp * tcp_from_palm;
            match vec_env.teleport_gripper(env, world_from_palm, self.open_fingers) {
                Ok(()) => {
                    self.stats.pushes += 1;
                    return Ok(Phase::Push {
                        direction,
                        height: world_from_tcp.translation.z,
                    });
                }
                Err(EnvError::TeleportCollides { .. }) => continue,
                Err(other) => return Err(other),
            }
        }
        self.stats.refused += 1;
        Ok(Phase::Random)
    }
}

/// Moves the tool centre point along the (current) goal direction by the remaining distance,
/// at most `push_step`, and steers it back behind the object and to its pushing height, the
/// fingers closed or open as `close` says.
fn push_action(
    vec_env: &VecEnv,
    env: usize,
    direction: Vector,
    height: f32,
    push_step: f32,
    close: bool,
) -> Result<Action, EnvError> {
    let scene = vec_env.context().scene.clone();
    let world_from_object = vec_env.object_pose(env)?;
    let state = vec_env.env(env)?;
    let world_from_palm = state
        .world
        .physics
        .bodies
        .get(state.world.gripper.palm)
        .map_or(Pose::IDENTITY, |b| *b.position());
    let world_from_tcp = world_from_palm * scene.gripper.palm_from_tcp;
    let mut to_goal = state.episode.world_from_goal.translation - world_from_object.translation;
    to_goal.z = 0.0;
    let remaining = to_goal.length();
    let direction = to_goal.try_normalize().unwrap_or(direction);
    let mut offset = world_from_object.translation - world_from_tcp.translation;
    offset.z = 0.0;
    let sideways = offset - direction * offset.dot(direction);
    let forward = if remaining > 0.004 {
        direction * remaining.min(push_step)
    } else {
        Vector::ZERO
    };
    let mut translation = forward + sideways * STEER_GAIN;
    translation.z = (height - world_from_tcp.translation.z) * STEER_GAIN;
    Ok(Action {
        translation: translation.to_array(),
        rotation: [0.0; 3],
        close,
    })
}
