//! The deployed controller: the trained policy between a robot's pose tracker and its arm, as
//! `zerobot act` runs it.
//!
//! It keeps one env of the trained world as its picture of the scene: every observation (the
//! tracked pose of the trained mesh, the palm, the fingers) is written into that env, and the
//! decisions are made exactly as the evaluation makes them: contacts sampled on the trained mesh
//! at its tracked pose, filtered against it and the background, chosen by argmax V(s′) with the
//! episode's own decision streams, then the policy's mean residual actions. Driven through the
//! same episodes, it gives the same commands as `zerobot eval` (a test checks it).
//!
//! One episode goes: [`Controller::reset`] with the first observation → for each control step,
//! a [`Command::Contact`] when a stage segment starts (answered by [`Controller::observe`] with
//! whether the robot reached it), then a [`Command::Move`] (answered by the observation after
//! the move) → [`Command::Done`] after the horizon.

use crate::contact::ContactKind;
use crate::env::{EnvContext, Observed};
use crate::error::{BuildError, EnvError};
use crate::learn::episodes::{
    Acting, DecisionKeys, Learner, Rollout, Sampling, Streams, choose_contacts, policy_outputs,
};
use crate::learn::net::ActorCritic;
use crate::learn::normalize::RunningMeanStd;
use crate::math::SplitMix64;
use crate::world::EnvConfig;
use rapier3d::math::Pose;

/// What the controller asks the robot to do next.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// Go to a contact: the palm at `world_from_palm` (the tool centre point at
    /// `world_from_tcp`), fingers open or closed, approaching along the palm's +z. Answer with
    /// the observation there and whether the contact was reached.
    Contact {
        kind: ContactKind,
        world_from_palm: Pose,
        world_from_tcp: Pose,
        open: bool,
        /// V(s′) of the chosen contact.
        value: f32,
        /// The chosen surface point and its outward normal (world frame).
        point: [f32; 3],
        normal: [f32; 3],
    },
    /// One control step: move the tool centre point by `translation` (metres, world frame) and
    /// rotate it by the rotation vector `rotation` (radians, world frame, about the TCP), with
    /// the gripper closed or open.
    Move {
        step: u32,
        translation: [f32; 3],
        rotation: [f32; 3],
        close: bool,
    },
    /// The episode's horizon is reached.
    Done,
}

/// Why the controller cannot go on.
#[derive(Debug, thiserror::Error)]
pub enum DeployError {
    #[error("{0}")]
    Env(#[from] EnvError),
    #[error("{0}")]
    Build(#[from] BuildError),
    #[error("no episode has started: send a reset first")]
    NotStarted,
    #[error("the episode is over (its horizon of {0} steps is reached): send a reset")]
    Finished(u32),
    #[error("a contact was sent: the answer must say whether it was reached (`contact_reached`)")]
    ContactAnswerMissing,
    #[error("no contact is pending: `contact_reached` answers a contact command only")]
    NoContactPending,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Idle,
    /// Deciding step `step` (no decision made yet in it).
    Step,
    /// A contact was sent in this step; its answer is awaited.
    ContactSent(ContactKind),
    /// A move was sent; the observation after it is awaited.
    MoveSent,
    Finished,
}

/// The trained policy as a controller of one robot.
pub struct Controller {
    learner: Learner,
    model: ActorCritic,
    observations: RunningMeanStd,
    seed: u64,
    step: u32,
    stage: usize,
    segment_step: u32,
    decisions: u32,
    contact: Option<ContactKind>,
    phase: Phase,
}

impl Controller {
    /// The controller of a policy (`model` on the plain device, its observation statistics)
    /// trained on `config`'s variant.
    pub fn new(
        config: &EnvConfig,
        model: ActorCritic,
        observations: RunningMeanStd,
    ) -> Result<Controller, BuildError> {
        let context = EnvContext::new(config)?;
        let learner = Learner::with_context(config, context, 1, Some(1))?;
        Ok(Controller {
            learner,
            model,
            observations,
            seed: 0,
            step: 0,
            stage: 0,
            segment_step: 0,
            decisions: 0,
            contact: None,
            phase: Phase::Idle,
        })
    }

    pub fn learner(&self) -> &Learner {
        &self.learner
    }

    /// Control steps of an episode.
    pub fn horizon(&self) -> u32 {
        self.learner.episode_steps
    }

    /// Starts an episode whose first observation is `observed` (the object at rest where it
    /// starts); `seed` keys the contact sampler's draws (the evaluation's episode seed reproduces
    /// its episode).
    pub fn reset(&mut self, seed: u64, observed: &Observed) -> Result<Command, DeployError> {
        let context = self.learner.vec_env.context().clone();
        let env = self.learner.vec_env.env_mut(0)?;
        env.apply_observed(&context, observed)?;
        env.restart_from_world(&context);
        self.seed = seed;
        self.step = 0;
        self.stage = 0;
        self.segment_step = 0;
        self.decisions = 0;
        self.contact = None;
        self.phase = Phase::Step;
        self.decide()
    }

    /// The robot's answer to the last command: the observation now, and for a contact command
    /// whether the contact was reached (`Some(false)`: the arm could not go there, or the object
    /// was in the way).
    pub fn observe(
        &mut self,
        observed: &Observed,
        contact_reached: Option<bool>,
    ) -> Result<Command, DeployError> {
        let context = self.learner.vec_env.context().clone();
        match self.phase {
            Phase::Idle => return Err(DeployError::NotStarted),
            Phase::Finished => return Err(DeployError::Finished(self.horizon())),
            Phase::ContactSent(kind) => {
                let reached = contact_reached.ok_or(DeployError::ContactAnswerMissing)?;
                let env = self.learner.vec_env.env_mut(0)?;
                env.apply_observed(&context, observed)?;
                if reached {
                    // As the teleport does: the fingers commanded to the contact's state.
                    let gripper = &context.scene.gripper;
                    env.episode.command.closed = !kind.open();
                    env.episode.command.finger_target = if kind.open() {
                        gripper.open_value()
                    } else {
                        gripper.closed_value()
                    };
                }
                self.contact = reached.then_some(kind);
                return self.act();
            }
            Phase::MoveSent | Phase::Step => {
                if contact_reached.is_some() {
                    return Err(DeployError::NoContactPending);
                }
            }
        }
        let env = self.learner.vec_env.env_mut(0)?;
        env.apply_observed(&context, observed)?;
        env.episode.steps += 1;
        self.step += 1;
        self.segment_step += 1;
        let stages = &self.learner.stages;
        if self.segment_step >= stages.get(self.stage).map_or(u32::MAX, |s| s.1) {
            self.segment_step = 0;
            self.stage = (self.stage + 1).min(stages.len().saturating_sub(1));
        }
        if self.step >= self.horizon() {
            self.phase = Phase::Finished;
            return Ok(Command::Done);
        }
        self.phase = Phase::Step;
        self.decide()
    }

    fn acting(&self) -> Acting<'_> {
        Acting {
            model: &self.model,
            observations: &self.observations,
            sampling: Sampling::GREEDY,
            uniform_k: 0.0,
            temperature: 1.0,
            streams: Streams::PerEpisode,
        }
    }

    /// At a segment's first step, a contact (or, with no valid candidate, straight on to the
    /// move); otherwise the move.
    fn decide(&mut self) -> Result<Command, DeployError> {
        if !(self.learner.contact_mode && self.segment_step == 0) {
            return self.act();
        }
        let seeds = [self.seed];
        let decisions = [self.decisions];
        let keys = DecisionKeys {
            shared: 0,
            per_episode: Some((&seeds, &decisions)),
        };
        let mut scratch = Rollout::default();
        // Deterministic: the generator is not drawn from.
        let mut rng = SplitMix64::new(0);
        let acting = self.acting();
        let chosen = choose_contacts(
            &self.learner,
            &[true],
            &[self.stage],
            &acting,
            &mut rng,
            &mut scratch,
            &keys,
        )?;
        self.decisions += 1;
        // The candidate and the V(s′) the choice scored it with.
        let Some((candidate, value)) = chosen.into_iter().next().flatten() else {
            self.contact = None;
            return self.act();
        };
        self.phase = Phase::ContactSent(candidate.kind);
        let palm_from_tcp = self.learner.vec_env.context().scene.gripper.palm_from_tcp;
        Ok(Command::Contact {
            kind: candidate.kind,
            world_from_palm: candidate.world_from_palm,
            world_from_tcp: candidate.world_from_palm * palm_from_tcp,
            open: candidate.kind.open(),
            value,
            point: candidate.point.to_array(),
            normal: candidate.normal.to_array(),
        })
    }

    /// The policy's mean action in the current state, as the env action the evaluation steps.
    fn act(&mut self) -> Result<Command, DeployError> {
        let state = self
            .learner
            .vec_env
            .env(0)?
            .state(self.learner.vec_env.context());
        let (_, means, _) = policy_outputs(&self.learner, &self.acting(), &[state]);
        let action = self.learner.action(0, &means, self.contact);
        let env = self.learner.vec_env.env_mut(0)?;
        env.episode.command.closed = action.close;
        self.phase = Phase::MoveSent;
        Ok(Command::Move {
            step: self.step,
            translation: action.translation,
            rotation: action.rotation,
            close: action.close,
        })
    }
}
