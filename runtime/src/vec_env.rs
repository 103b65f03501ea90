//! The vector env: N independent envs of one scene, stepped in parallel with rayon.
//!
//! An env whose episode ends (success, `episode_steps` reached, NaN/inf state, object out of the
//! workspace) is reset at once from its own seeded stream, and the state returned for it is the
//! first state of its next episode (the gymnasium "autoreset" convention); `dones` and the infos
//! say why. A learner that runs one episode per env and resets them all itself turns the autoreset
//! off ([`VecEnv::set_auto_reset`]): a finished env then stays as it ended until the next
//! [`VecEnv::reset`], which saves a world build per episode and lets an observer (the video
//! recorder) see the last step.

use rapier3d::math::Pose;
use rayon::prelude::*;

use crate::env::{Action, Env, EnvContext, Snapshot, StepOutcome};
use crate::error::{BuildError, EnvError};
use crate::state::State;
use crate::world::EnvConfig;

/// Per-env facts about one step, beyond the reward.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepInfo {
    pub successes: Vec<bool>,
    /// The episode ended by reaching `episode_steps` (a time limit, not a terminal state).
    pub truncations: Vec<bool>,
    /// Envs reset because their state turned NaN or infinite.
    pub nan_resets: Vec<bool>,
    /// Envs reset because the object left the workspace.
    pub workspace_resets: Vec<bool>,
    /// The last state of each episode that ended this step (before the autoreset), for
    /// bootstrapping a truncated episode; `None` for envs that go on.
    pub final_states: Vec<Option<State>>,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepResult {
    pub states: Vec<State>,
    pub rewards: Vec<f32>,
    pub dones: Vec<bool>,
    pub infos: StepInfo,
}

pub struct VecEnv {
    context: EnvContext,
    envs: Vec<Env>,
    pool: Option<rayon::ThreadPool>,
    auto_reset: bool,
}

impl VecEnv {
    /// `num_envs` envs of `config`, each started from seed `i`; `threads` = `None` uses rayon's
    /// global pool, `Some(n)` a pool of its own with `n` threads.
    pub fn new(
        config: &EnvConfig,
        num_envs: usize,
        threads: Option<usize>,
    ) -> Result<VecEnv, BuildError> {
        VecEnv::with_context(EnvContext::new(config)?, num_envs, threads)
    }

    /// [`VecEnv::new`] over a context built by the caller (the transfer evaluation's, or one
    /// with another success [`Judge`](crate::transfer::Judge)).
    pub fn with_context(
        context: EnvContext,
        num_envs: usize,
        threads: Option<usize>,
    ) -> Result<VecEnv, BuildError> {
        let pool = match threads {
            Some(n) => Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n.max(1))
                    .build()
                    .map_err(|e| {
                        BuildError::Invalid(format!("cannot start the thread pool: {e}"))
                    })?,
            ),
            None => None,
        };
        let mut vec_env = VecEnv {
            context,
            envs: Vec::new(),
            pool,
            auto_reset: true,
        };
        let seeds: Vec<u64> = (0..num_envs as u64).collect();
        let context = &vec_env.context;
        vec_env.envs = vec_env.run(|| seeds.par_iter().map(|&s| Env::new(context, s)).collect());
        Ok(vec_env)
    }

    fn run<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        match &self.pool {
            Some(pool) => pool.install(f),
            None => f(),
        }
    }

    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// The size of this vector env's own thread pool; `None` when it runs on rayon's global one.
    pub fn threads(&self) -> Option<usize> {
        self.pool
            .as_ref()
            .map(rayon::ThreadPool::current_num_threads)
    }

    pub fn context(&self) -> &EnvContext {
        &self.context
    }

    /// Judges the episodes started from now on by `judge`; returns the rule it replaces.
    pub fn set_judge(&mut self, judge: crate::transfer::Judge) -> crate::transfer::Judge {
        std::mem::replace(&mut self.context.judge, judge)
    }

    pub fn env(&self, env: usize) -> Result<&Env, EnvError> {
        self.envs.get(env).ok_or(EnvError::EnvIndex {
            env,
            envs: self.envs.len(),
        })
    }

    /// Env `env` to edit in place (the deployed controller writes observed poses into it).
    pub fn env_mut(&mut self, env: usize) -> Result<&mut Env, EnvError> {
        let envs = self.envs.len();
        self.envs
            .get_mut(env)
            .ok_or(EnvError::EnvIndex { env, envs })
    }

    /// Whether an env whose episode ends is reset at once (the default) or stays as it ended
    /// (its state returned is its last one) until the next [`VecEnv::reset`].
    pub fn set_auto_reset(&mut self, on: bool) {
        self.auto_reset = on;
    }

    /// Starts a new episode in every env, env `i` from `seeds[i]`.
    pub fn reset(&mut self, seeds: &[u64]) -> Result<Vec<State>, EnvError> {
        if seeds.len() != self.envs.len() {
            return Err(EnvError::SeedCount {
                got: seeds.len(),
                envs: self.envs.len(),
            });
        }
        let context = &self.context;
        let envs = std::mem::take(&mut self.envs);
        let envs: Vec<Env> = self.run(|| {
            envs.into_par_iter()
                .zip(seeds.par_iter())
                .map(|(_, &seed)| Env::new(context, seed))
                .collect()
        });
        self.envs = envs;
        Ok(self.states())
    }

    pub fn states(&self) -> Vec<State> {
        self.envs.iter().map(|e| e.state(&self.context)).collect()
    }

    /// One control step of every env. Refused as a whole (nothing steps) when an action is NaN
    /// or infinite or the count is wrong.
    pub fn step(&mut self, actions: &[Action]) -> Result<StepResult, EnvError> {
        let actions: Vec<Option<Action>> = actions.iter().copied().map(Some).collect();
        self.step_masked(&actions)
    }

    /// [`VecEnv::step`] for the envs whose action is `Some`; the others do not step (their state
    /// is returned as it is, with reward 0 and not done). What a learner uses for envs whose
    /// episode of the current rollout is already over.
    pub fn step_masked(&mut self, actions: &[Option<Action>]) -> Result<StepResult, EnvError> {
        if actions.len() != self.envs.len() {
            return Err(EnvError::ActionCount {
                got: actions.len(),
                envs: self.envs.len(),
            });
        }
        if let Some(env) = actions
            .iter()
            .position(|a| a.is_some_and(|a| !a.is_finite()))
        {
            return Err(EnvError::NonFiniteAction { env });
        }
        let context = &self.context;
        let auto_reset = self.auto_reset;
        let mut envs = std::mem::take(&mut self.envs);
        type Stepped = (Option<StepOutcome>, State, Option<State>);
        let outcomes: Vec<Stepped> = self.run(|| {
            envs.par_iter_mut()
                .zip(actions.par_iter())
                .map(|(env, action)| {
                    let Some(action) = action else {
                        return (None, env.state(context), None);
                    };
                    let outcome = env.step(context, action);
                    let mut last = None;
                    if outcome.done() {
                        last = Some(env.state(context));
                        if auto_reset {
                            let rng = env.episode.rng;
                            env.reset_with(context, rng);
                        }
                    }
                    (Some(outcome), env.state(context), last)
                })
                .collect()
        });
        self.envs = envs;
        let mut result = StepResult::default();
        for (outcome, state, last) in outcomes {
            let outcome = outcome.unwrap_or(StepOutcome {
                reward: 0.0,
                success: false,
                truncated: false,
                non_finite: false,
                left_workspace: false,
            });
            result.states.push(state);
            result.rewards.push(outcome.reward);
            result.dones.push(outcome.done());
            result.infos.successes.push(outcome.success);
            result.infos.truncations.push(outcome.truncated);
            result.infos.nan_resets.push(outcome.non_finite);
            result.infos.workspace_resets.push(outcome.left_workspace);
            result.infos.final_states.push(last);
        }
        Ok(result)
    }

    /// Runs `f` on every env in parallel (in this vector env's thread pool) and collects the
    /// results in env order.
    pub fn map_envs<R: Send>(&self, f: impl Fn(usize, &Env, &EnvContext) -> R + Sync) -> Vec<R> {
        let context = &self.context;
        let envs = &self.envs;
        self.run(|| {
            envs.par_iter()
                .enumerate()
                .map(|(i, env)| f(i, env, context))
                .collect()
        })
    }

    /// Moves env `env`'s gripper to `world_from_palm` (fingers open or closed), refused if it
    /// would touch the object or background there.
    pub fn teleport_gripper(
        &mut self,
        env: usize,
        world_from_palm: Pose,
        open: bool,
    ) -> Result<(), EnvError> {
        let envs = self.envs.len();
        let target = self
            .envs
            .get_mut(env)
            .ok_or(EnvError::EnvIndex { env, envs })?;
        target.teleport_gripper(&self.context, world_from_palm, open)
    }

    pub fn snapshot(&self, env: usize) -> Result<Snapshot, EnvError> {
        Ok(self.env(env)?.snapshot(&self.context))
    }

    pub fn restore(&mut self, env: usize, snapshot: &Snapshot) -> Result<(), EnvError> {
        let envs = self.envs.len();
        let target = self
            .envs
            .get_mut(env)
            .ok_or(EnvError::EnvIndex { env, envs })?;
        target.restore(&self.context, snapshot)
    }

    /// The object's pose in env `env` (the articulation's root when articulated).
    pub fn object_pose(&self, env: usize) -> Result<Pose, EnvError> {
        Ok(self.env(env)?.world.object_pose(&self.context.scene))
    }

    /// The tracked joint's value in env `env`; `None` without an articulation.
    pub fn joint_value(&self, env: usize) -> Result<Option<f32>, EnvError> {
        let env = self.env(env)?;
        let scene = &self.context.scene;
        Ok(match (&scene.articulation, &env.world.articulation) {
            (Some(model), Some(handles)) => Some(model.joint_value(&env.world.physics, handles)),
            _ => None,
        })
    }
}
