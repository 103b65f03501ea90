//! Running episodes with the contact action space: contact selection by V(s′) at the start of
//! each stage segment, teleport, then the Gaussian policy's residual end-effector actions.
//!
//! The contact choice is part of the environment as PPO sees it: PPO's actions are the
//! continuous residuals only, and the teleport is a transition of the environment that happens
//! between two of them (it changes the state the next action is taken in). The value network PPO
//! trains is the one that scores the candidates, so better values make better contacts and
//! better contacts make higher returns; the softmax mixture with a uniform floor K (high during
//! the warm-up) keeps exploring contacts that the young value function undervalues. Putting the
//! discrete choice into PPO's action instead would need a log-probability over a candidate set
//! that changes every decision, which the paper does not do either.

use rapier3d::math::Vector;

use crate::contact::{
    Candidate, Cell, ContactKind, ContactSampler, OCTREE_LEVELS, octree_candidate, stage_kinds,
};
use crate::env::{Action, EnvContext};
use crate::error::{BuildError, EnvError};
use crate::learn::net::{ActorCritic, host, matrix};
use crate::learn::normalize::RunningMeanStd;
use crate::learn::ppo::gaussian_log_prob;
use crate::learn::select::{argmax, sample_index, selection_probabilities};
use crate::math::SplitMix64;
use crate::vec_env::{StepResult, VecEnv};
use crate::world::EnvConfig;
use zerobot_plan::{ActionKind, ContactSelection};

/// A vector env with the variant's action space around it.
pub struct Learner {
    pub vec_env: VecEnv,
    pub sampler: ContactSampler,
    /// `(allowed contact types, policy steps)` per stage.
    pub stages: Vec<(Vec<ContactKind>, u32)>,
    pub contact_mode: bool,
    /// Contacts by the CRL-Octree zoom over the workspace instead of sampled on the surface.
    pub octree: bool,
    pub residual: bool,
    pub flow_scale: f32,
    pub max_translation: f32,
    pub max_rotation: f32,
    pub observation_size: usize,
    pub action_size: usize,
    /// Control steps of one episode.
    pub episode_steps: u32,
    pub candidates: usize,
    /// The contact selection's uniform share K after the warm-up and its temperature T (the
    /// plan's sampler), for an evaluation that samples contacts.
    pub uniform_k: f64,
    pub temperature: f64,
    /// Whether a grasp's goal-flow base waits while the fingers close (the plan's
    /// `action_space.grasp_base_waits`).
    pub grasp_waits: bool,
    /// Untaken candidates kept per sampled contact decision for the value anchor
    /// ([`ANCHOR_CANDIDATES`] with the plan's `contact_sampler.value_anchor` > 0, else 0).
    pub anchor_candidates: usize,
}

/// The untaken candidates a sampled contact decision keeps for the value anchor
/// (`contact_sampler.value_anchor`): the first ones of its valid candidates, which are drawn at
/// random, other than the one taken.
pub const ANCHOR_CANDIDATES: usize = 16;

impl Learner {
    pub fn new(
        config: &EnvConfig,
        num_envs: usize,
        threads: Option<usize>,
    ) -> Result<Learner, BuildError> {
        Learner::with_context(config, EnvContext::new(config)?, num_envs, threads)
    }

    /// The learner of `config`'s action space over envs of `context` (its physics may be
    /// another variant's, as in the transfer evaluation).
    pub fn with_context(
        config: &EnvConfig,
        context: EnvContext,
        num_envs: usize,
        threads: Option<usize>,
    ) -> Result<Learner, BuildError> {
        let mut vec_env = VecEnv::with_context(context, num_envs, threads)?;
        // Every round of episodes starts with a reset of all envs: one on finishing is wasted.
        vec_env.set_auto_reset(false);
        let space = &config.train.action_space;
        let contact_mode = space.kind == ActionKind::Contact;
        let stages: Vec<(Vec<ContactKind>, u32)> = space
            .stages
            .iter()
            .map(|s| (stage_kinds(&s.contacts), s.policy_steps.max(1)))
            .collect();
        if contact_mode && stages.iter().all(|(kinds, _)| kinds.is_empty()) {
            return Err(BuildError::Invalid(
                "the contact action space needs a stage that allows push or grasp".into(),
            ));
        }
        let sampler = ContactSampler::new(vec_env.context());
        if contact_mode && sampler.is_empty() {
            return Err(BuildError::Invalid(
                "the contact action space needs the object's surface mesh, and this scene has none"
                    .into(),
            ));
        }
        let episode_steps = episode_horizon(config);
        Ok(Learner {
            observation_size: vec_env.context().layout.len,
            action_size: action_size(space.kind),
            sampler,
            stages,
            contact_mode,
            octree: space.contact_selection == ContactSelection::OctreeZoom,
            residual: space.residual_on_goal_flow,
            flow_scale: space.flow_action_scale as f32,
            max_translation: space.max_step_translation as f32,
            max_rotation: space.max_step_rotation as f32,
            episode_steps,
            candidates: space.sampler.candidates.max(1) as usize,
            uniform_k: space.sampler.uniform_k,
            temperature: space.sampler.temperature,
            grasp_waits: space.grasp_base_waits,
            anchor_candidates: if contact_mode && space.sampler.value_anchor > 0.0 {
                ANCHOR_CANDIDATES
            } else {
                0
            },
            vec_env,
        })
    }

    pub fn num_envs(&self) -> usize {
        self.vec_env.num_envs()
    }

    /// The env action for a policy output `raw`: clipped to [−1, 1] per dimension and scaled to
    /// the step limits, plus the down-scaled goal-flow vector when the actions are residuals.
    /// A push's base is the flow's horizontal part: a pushed object moves along its support, and
    /// the flow's vertical part (a lift goal) would only take the closed gripper off the object.
    /// With the plan's `grasp_base_waits`, a grasp has no base while its fingers are closing
    /// ([`crate::env::Env::gripper_closing`]): the residuals alone move it until the fingers
    /// squeeze the object or close on nothing.
    pub fn action(&self, env: usize, raw: &[f32], contact: Option<ContactKind>) -> Action {
        let c = |i: usize| raw[i].clamp(-1.0, 1.0);
        let mut translation = Vector::new(c(0), c(1), c(2)) * self.max_translation;
        let mut rotation = Vector::new(c(3), c(4), c(5)) * self.max_rotation;
        if self.residual
            && let Ok(e) = self.vec_env.env(env)
        {
            let context = self.vec_env.context();
            let (mut flow_t, flow_r) = e.goal_flow_vector(context);
            if contact == Some(ContactKind::Push) {
                flow_t.z = 0.0;
            }
            // A grasp's base may wait for its fingers: moved while they close, the gripper
            // can leave the object behind or close on it somewhere else (docs/learning.md,
            // "A grasp's base may wait for its fingers").
            let waits = self.grasp_waits
                && contact == Some(ContactKind::Grasp)
                && e.gripper_closing(context);
            if !waits {
                translation += flow_t * self.flow_scale;
                rotation += flow_r * self.flow_scale;
            }
        }
        Action {
            translation: translation.to_array(),
            rotation: rotation.to_array(),
            close: if self.contact_mode {
                true
            } else {
                raw[6] > 0.0
            },
        }
    }
}

/// Control steps of one episode of `config`: its `episode_steps`, or (when that is 0) one pass
/// through its stages.
pub fn episode_horizon(config: &EnvConfig) -> u32 {
    let space = &config.train.action_space;
    if config.train.episode_steps > 0 {
        config.train.episode_steps
    } else {
        space
            .stages
            .iter()
            .map(|s| s.policy_steps.max(1))
            .sum::<u32>()
            .max(1)
    }
}

/// How the policy acts in a run of episodes.
pub struct Acting<'a> {
    /// The networks on the plain (non-autodiff) device.
    pub model: &'a ActorCritic,
    pub observations: &'a RunningMeanStd,
    /// Which parts are drawn (training) instead of taken greedily (evaluation: argmax
    /// contacts, mean actions).
    pub sampling: Sampling,
    /// The uniform share K and temperature T of the contact selection (training).
    pub uniform_k: f64,
    pub temperature: f64,
    /// Where the contact sampler's draws come from.
    pub streams: Streams,
}

/// Which parts of the policy a run of episodes draws from their distributions, as training
/// does, instead of taking them greedily, as the paper's evaluation does (argmax contacts, mean
/// actions). An evaluation that samples one part tells how much the greedy choice of that part
/// gains or loses against what training itself does (`zerobot eval --sample`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Sampling {
    /// Contacts drawn from p = (1−K)·softmax(V/T) + K/N instead of the argmax of V.
    pub contacts: bool,
    /// Actions drawn from the policy's Gaussian instead of its mean.
    pub actions: bool,
}

impl Sampling {
    /// Argmax contacts, mean actions: every evaluation's policy.
    pub const GREEDY: Sampling = Sampling {
        contacts: false,
        actions: false,
    };
    /// Both drawn: the training's policy.
    pub const TRAINING: Sampling = Sampling {
        contacts: true,
        actions: true,
    };
}

/// The random streams of the contact decisions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Streams {
    /// One seed per decision step, drawn from the run's generator and split by env index
    /// (training: the draws follow the run).
    Shared,
    /// A stream per episode seed and decision (evaluation and the deployed controller): an
    /// episode's contacts depend on its own seed only, not on how many envs run beside it, so
    /// `zerobot act` driven through the same episode reproduces `zerobot eval` exactly.
    PerEpisode,
}

/// Key of the per-episode decision streams (distinct from the env's own reset and tracker
/// streams of the same seed).
const DECISION_STREAM: u64 = 0xC0_47AC_7D3C_1510;

/// The draws of contact decision `decision` (its `level`-th octree level; 0 for the surface
/// sampler) in the episode of `episode_seed`, as [`Streams::PerEpisode`] takes them.
pub fn episode_decision_stream(episode_seed: u64, decision: u32, level: u64) -> SplitMix64 {
    SplitMix64::for_stream(
        episode_seed ^ DECISION_STREAM,
        (u64::from(decision) << 8) | (level & 0xFF),
    )
}

/// The seeds a decision step's draws come from, per env.
pub struct DecisionKeys<'a> {
    /// The step's seed from the run's generator ([`Streams::Shared`]).
    pub shared: u64,
    /// Per env: the episode's seed and how many decisions it has taken so far
    /// ([`Streams::PerEpisode`]); `None` for shared streams.
    pub per_episode: Option<(&'a [u64], &'a [u32])>,
}

impl DecisionKeys<'_> {
    fn stream(&self, env: usize, level: u64) -> SplitMix64 {
        match self.per_episode {
            Some((seeds, decisions)) => episode_decision_stream(
                seeds.get(env).copied().unwrap_or(0),
                decisions.get(env).copied().unwrap_or(0),
                level,
            ),
            None => SplitMix64::for_stream(
                self.shared
                    .wrapping_add(level.wrapping_mul(0x9E37_79B9_7F4A_7C15)),
                env as u64,
            ),
        }
    }
}

/// What an observer of [`run_episodes_observed`] sees: the video recorder's hooks. Each does
/// nothing unless overridden. The vector env does not reset a finished env before the next
/// round, so `stepped` sees every env as its step left it.
pub trait EpisodeObserver {
    /// After the reset, before the first decision.
    fn started(&mut self, _vec_env: &VecEnv) {}
    /// The contact chosen for `env` (after its teleport, or its refusal).
    fn contact(&mut self, _vec_env: &VecEnv, _env: usize, _candidate: &Candidate, _refused: bool) {}
    /// After a control step of the envs in `live`.
    fn stepped(&mut self, _vec_env: &VecEnv, _live: &[usize], _result: &StepResult) {}
}

/// The observer that watches nothing.
pub struct Unobserved;

impl EpisodeObserver for Unobserved {}

/// One env's episode as PPO needs it.
#[derive(Debug, Clone, Default)]
pub struct Trajectory {
    /// Normalised observations, one per step.
    pub observations: Vec<Vec<f32>>,
    /// Raw state vectors (the normaliser is updated with them after the rollout).
    pub raw_observations: Vec<Vec<f32>>,
    pub actions: Vec<Vec<f32>>,
    pub log_probs: Vec<f32>,
    pub values: Vec<f32>,
    pub rewards: Vec<f32>,
    /// Ended in a terminal state (success, NaN, left the workspace): no bootstrap.
    pub terminal: bool,
    /// V of the state after the last step when the episode was cut by the time limit.
    pub bootstrap: f32,
    pub success: bool,
}

/// What a run of one episode per env produced.
#[derive(Debug, Clone, Default)]
pub struct Rollout {
    pub trajectories: Vec<Trajectory>,
    pub candidates_drawn: usize,
    pub candidates_valid: usize,
    /// Contact decisions where no candidate was valid (the gripper stayed where it was).
    pub no_valid_contact: usize,
    /// Contacts chosen, and those of them the world refused (a teleport into the object): never
    /// in the world the policy trained in, whose candidates are filtered by the teleport's own
    /// test; in the transfer evaluation, contacts chosen on the trained mesh that the real object
    /// is in the way of.
    pub contacts_chosen: usize,
    pub contacts_refused: usize,
    /// Draws from the selection probabilities (sampled contacts only; an argmax is no draw), and
    /// the sum over them of the most likely candidate's probability: how close to the argmax
    /// training's contacts come (`selection_top_p` in `metrics.csv`).
    pub selection_draws: usize,
    pub selection_top_p_sum: f64,
    /// Normalised imagined states of candidates that sampled decisions did not take (row-major,
    /// [`Learner::anchor_candidates`] per decision at most): the value anchor's rows.
    pub anchor_observations: Vec<f32>,
    pub nan_resets: usize,
    pub workspace_resets: usize,
    pub env_steps: usize,
}

impl Rollout {
    pub fn successes(&self) -> usize {
        self.trajectories.iter().filter(|t| t.success).count()
    }

    pub fn mean_return(&self) -> f64 {
        let n = self.trajectories.len().max(1) as f64;
        self.trajectories
            .iter()
            .map(|t| t.rewards.iter().map(|&r| f64::from(r)).sum::<f64>())
            .sum::<f64>()
            / n
    }

    /// Adds `other`'s episodes and counts to these (one iteration's rollout of several
    /// episodes per env).
    pub fn absorb(&mut self, other: Rollout) {
        self.trajectories.extend(other.trajectories);
        self.candidates_drawn += other.candidates_drawn;
        self.candidates_valid += other.candidates_valid;
        self.no_valid_contact += other.no_valid_contact;
        self.contacts_chosen += other.contacts_chosen;
        self.contacts_refused += other.contacts_refused;
        self.selection_draws += other.selection_draws;
        self.selection_top_p_sum += other.selection_top_p_sum;
        self.anchor_observations.extend(other.anchor_observations);
        self.nan_resets += other.nan_resets;
        self.workspace_resets += other.workspace_resets;
        self.env_steps += other.env_steps;
    }

    /// The mean over the draws of the most likely candidate's probability; `None` without a
    /// draw (greedy contacts, or no contact selection).
    pub fn selection_top_p(&self) -> Option<f64> {
        (self.selection_draws > 0).then(|| self.selection_top_p_sum / self.selection_draws as f64)
    }
}

/// Runs one episode in every env (env `i` from `seeds[i]`) and records it.
pub fn run_episodes(
    learner: &mut Learner,
    seeds: &[u64],
    acting: &Acting,
    rng: &mut SplitMix64,
) -> Result<Rollout, EnvError> {
    run_episodes_observed(learner, seeds, acting, rng, &mut Unobserved)
}

/// [`run_episodes`], with `observer` told of every start, contact and step.
pub fn run_episodes_observed(
    learner: &mut Learner,
    seeds: &[u64],
    acting: &Acting,
    rng: &mut SplitMix64,
    observer: &mut dyn EpisodeObserver,
) -> Result<Rollout, EnvError> {
    let n = learner.num_envs();
    let device = acting.model.log_std.val().device();
    learner.vec_env.reset(seeds)?;
    observer.started(&learner.vec_env);
    let log_std = host(acting.model.log_std.val());
    let mut rollout = Rollout {
        trajectories: vec![Trajectory::default(); n],
        ..Rollout::default()
    };
    let mut active = vec![true; n];
    let mut stage = vec![0usize; n];
    let mut segment_step = vec![0u32; n];
    let mut finals: Vec<Option<Vec<f32>>> = vec![None; n];
    let mut contacts: Vec<Option<ContactKind>> = vec![None; n];
    let mut decisions = vec![0u32; n];
    for _ in 0..learner.episode_steps {
        if !active.iter().any(|&a| a) {
            break;
        }
        if learner.contact_mode {
            let needs: Vec<bool> = (0..n).map(|i| active[i] && segment_step[i] == 0).collect();
            if needs.iter().any(|&b| b) {
                let keys = DecisionKeys {
                    shared: rng.next_u64(),
                    per_episode: (acting.streams == Streams::PerEpisode)
                        .then_some((seeds, decisions.as_slice())),
                };
                let chosen =
                    choose_contacts(learner, &needs, &stage, acting, rng, &mut rollout, &keys)?;
                for (i, scored) in chosen.iter().enumerate().filter(|(i, _)| needs[*i]) {
                    decisions[i] += 1;
                    let candidate = scored.as_ref().map(|(c, _)| c);
                    let refused = teleport(learner, i, candidate, &mut rollout)?;
                    contacts[i] = candidate.filter(|_| !refused).map(|c| c.kind);
                    if let Some(c) = candidate {
                        observer.contact(&learner.vec_env, i, c, refused);
                    }
                }
            }
        }
        let live: Vec<usize> = (0..n).filter(|&i| active[i]).collect();
        let states = learner.vec_env.states();
        let raw: Vec<Vec<f32>> = live.iter().map(|&i| states[i].clone()).collect();
        let (normalized, means, values) = policy_outputs(learner, acting, &raw);
        let a = learner.action_size;
        let mut actions: Vec<Option<Action>> = vec![None; n];
        for (row, &i) in live.iter().enumerate() {
            let mean = &means[row * a..(row + 1) * a];
            let sample: Vec<f32> = if !acting.sampling.actions {
                mean.to_vec()
            } else {
                mean.iter()
                    .zip(&log_std)
                    .map(|(m, s)| m + s.exp() * rng.normal() as f32)
                    .collect()
            };
            let trajectory = &mut rollout.trajectories[i];
            trajectory
                .log_probs
                .push(gaussian_log_prob(&sample, mean, &log_std));
            trajectory.values.push(values[row]);
            actions[i] = Some(learner.action(i, &sample, contacts[i]));
            trajectory.actions.push(sample);
        }
        for ((&i, r), z) in live.iter().zip(raw).zip(normalized) {
            rollout.trajectories[i].raw_observations.push(r);
            rollout.trajectories[i].observations.push(z);
        }
        let result = learner.vec_env.step_masked(&actions)?;
        observer.stepped(&learner.vec_env, &live, &result);
        rollout.env_steps += live.len();
        for &i in &live {
            let trajectory = &mut rollout.trajectories[i];
            trajectory.rewards.push(result.rewards[i]);
            let info = &result.infos;
            if info.nan_resets[i] {
                rollout.nan_resets += 1;
            }
            if info.workspace_resets[i] {
                rollout.workspace_resets += 1;
            }
            if result.dones[i] {
                active[i] = false;
                trajectory.success = info.successes[i];
                trajectory.terminal =
                    info.successes[i] || info.nan_resets[i] || info.workspace_resets[i];
                if !trajectory.terminal {
                    finals[i] = info.final_states[i].clone();
                }
            }
            segment_step[i] += 1;
            if segment_step[i] >= learner.stages.get(stage[i]).map_or(u32::MAX, |s| s.1) {
                segment_step[i] = 0;
                stage[i] = (stage[i] + 1).min(learner.stages.len().saturating_sub(1));
            }
        }
    }
    // Cut by the loop's end without a `done` (episode_steps beyond the env's own limit cannot
    // happen, but a bootstrap from the current state is the right answer if it does).
    let states = learner.vec_env.states();
    for i in 0..n {
        if active[i] {
            finals[i] = Some(states[i].clone());
        }
    }
    let boot_rows: Vec<usize> = (0..n).filter(|&i| finals[i].is_some()).collect();
    if !boot_rows.is_empty() {
        let rows: Vec<f32> = boot_rows
            .iter()
            .flat_map(|&i| {
                acting
                    .observations
                    .normalize(finals[i].as_deref().unwrap_or(&[]))
            })
            .collect();
        let obs = matrix(rows, boot_rows.len(), learner.observation_size, &device);
        let values = host(acting.model.values(obs));
        for (&i, v) in boot_rows.iter().zip(values) {
            rollout.trajectories[i].bootstrap = v;
        }
    }
    Ok(rollout)
}

/// The normalised rows of the raw states `raw`, and the policy's mean actions and V for them
/// (row-major, one row per state).
pub fn policy_outputs(
    learner: &Learner,
    acting: &Acting,
    raw: &[Vec<f32>],
) -> (Vec<Vec<f32>>, Vec<f32>, Vec<f32>) {
    let device = acting.model.log_std.val().device();
    let normalized: Vec<Vec<f32>> = raw
        .iter()
        .map(|s| acting.observations.normalize(s))
        .collect();
    let obs = matrix(
        normalized.concat(),
        raw.len(),
        learner.observation_size,
        &device,
    );
    let means = host(acting.model.policy.forward(obs.clone()));
    let values = host(acting.model.values(obs));
    (normalized, means, values)
}

/// The policy's action size in an action space of `kind`: a 6-DoF move (residual on the goal
/// flow, or direct) after a contact, or the 6-DoF move and the gripper's closing from the home
/// pose.
pub fn action_size(kind: ActionKind) -> usize {
    if kind == ActionKind::Contact { 6 } else { 7 }
}

/// The networks' sizes of `config`'s learner, `(observation, action)`, known without building a
/// world (as a controller loading a trained policy needs them).
pub fn network_sizes(config: &EnvConfig) -> Result<(usize, usize), BuildError> {
    let layout = crate::state::StateLayout::new(&config.train.observation)?;
    Ok((layout.len, action_size(config.train.action_space.kind)))
}

/// Samples candidates for the envs that `needs` (stage `stage[i]`'s contact types), scores them
/// with V(s′) (the contact critic: the selection critic when the plan has one) and picks one
/// each: argmax at test time, else a draw from the softmax/uniform mixture; each with the V(s′)
/// it was scored with. `None` for an env with no valid candidate
/// (or that needs none).
pub fn choose_contacts(
    learner: &Learner,
    needs: &[bool],
    stage: &[usize],
    acting: &Acting,
    rng: &mut SplitMix64,
    rollout: &mut Rollout,
    keys: &DecisionKeys,
) -> Result<Vec<Option<(Candidate, f32)>>, EnvError> {
    if learner.octree {
        return choose_octree_contacts(learner, needs, stage, acting, rng, rollout, keys);
    }
    let sampler = &learner.sampler;
    let stages = &learner.stages;
    let count = learner.candidates;
    let per_env = learner.vec_env.map_envs(|i, env, context| {
        if !needs.get(i).copied().unwrap_or(false) {
            return (Vec::new(), Vec::new(), 0);
        }
        let kinds = stages.get(stage[i]).map(|s| s.0.as_slice()).unwrap_or(&[]);
        let mut stream = keys.stream(i, 0);
        let sampled = sampler.sample(env, context, kinds, count, &mut stream);
        let base = env.state_values(context);
        let states: Vec<Vec<f32>> = sampled
            .candidates
            .iter()
            .map(|c| {
                acting
                    .observations
                    .normalize(&sampler.imagined_state(&base, context, c))
            })
            .collect();
        (sampled.candidates, states, sampled.drawn)
    });
    let total: usize = per_env.iter().map(|(c, _, _)| c.len()).sum();
    rollout.candidates_drawn += per_env.iter().map(|(_, _, d)| d).sum::<usize>();
    rollout.candidates_valid += total;
    let rows: Vec<f32> = per_env
        .iter()
        .flat_map(|(_, s, _)| s.iter().flatten().copied())
        .collect();
    let values = batch_values(learner, acting, rows, total);
    let mut offset = 0;
    let mut chosen = vec![None; needs.len()];
    for (i, (candidates, states, _)) in per_env.into_iter().enumerate() {
        if !needs[i] {
            continue;
        }
        let scores = &values[offset..offset + candidates.len()];
        offset += candidates.len();
        let k = pick(acting, scores, rng, rollout);
        keep_anchors(learner, acting, &states, k, rollout);
        chosen[i] = k.and_then(|k| Some((candidates.into_iter().nth(k)?, *scores.get(k)?)));
    }
    Ok(chosen)
}

/// Keeps the first [`Learner::anchor_candidates`] of a sampled decision's candidate `states`
/// other than the `taken` one as the value anchor's rows (nothing for a greedy decision).
fn keep_anchors(
    learner: &Learner,
    acting: &Acting,
    states: &[Vec<f32>],
    taken: Option<usize>,
    rollout: &mut Rollout,
) {
    if learner.anchor_candidates == 0 || !acting.sampling.contacts {
        return;
    }
    let untaken = states
        .iter()
        .enumerate()
        .filter(|(j, _)| Some(*j) != taken)
        .take(learner.anchor_candidates);
    for (_, state) in untaken {
        rollout.anchor_observations.extend_from_slice(state);
    }
}

/// The contact critic's V of `total` normalised imagined states (`rows`, row-major), in one
/// batch.
fn batch_values(learner: &Learner, acting: &Acting, rows: Vec<f32>, total: usize) -> Vec<f32> {
    if total == 0 {
        return Vec::new();
    }
    let device = acting.model.log_std.val().device();
    host(
        acting
            .model
            .contact_values(matrix(rows, total, learner.observation_size, &device)),
    )
}

/// The candidate index to take given its `scores`: argmax at test time, else a draw from the
/// softmax/uniform mixture (counted in `rollout`'s selection figures); `None` when there is none.
fn pick(
    acting: &Acting,
    scores: &[f32],
    rng: &mut SplitMix64,
    rollout: &mut Rollout,
) -> Option<usize> {
    if !acting.sampling.contacts {
        argmax(scores)
    } else if scores.is_empty() {
        None
    } else {
        let p = selection_probabilities(scores, acting.uniform_k, acting.temperature);
        rollout.selection_draws += 1;
        rollout.selection_top_p_sum += p.iter().copied().fold(0.0, f64::max);
        Some(sample_index(&p, rng))
    }
}

/// Teleports env `i`'s gripper into `chosen`; with none (or a teleport that would collide) the
/// gripper stays and the decision counts as having no valid contact. Returns whether the world
/// refused the chosen contact.
fn teleport(
    learner: &mut Learner,
    i: usize,
    chosen: Option<&Candidate>,
    rollout: &mut Rollout,
) -> Result<bool, EnvError> {
    let Some(c) = chosen else {
        rollout.no_valid_contact += 1;
        return Ok(false);
    };
    rollout.contacts_chosen += 1;
    match learner
        .vec_env
        .teleport_gripper(i, c.world_from_palm, c.kind.open())
    {
        Ok(()) => Ok(false),
        Err(EnvError::TeleportCollides { .. }) => {
            rollout.no_valid_contact += 1;
            rollout.contacts_refused += 1;
            Ok(true)
        }
        Err(other) => Err(other),
    }
}

/// CRL-Octree: for each env that needs a contact, [`OCTREE_LEVELS`] rounds of scoring a
/// candidate at the centre of each of the current cell's eight octants with V(s′) (the root is
/// the workspace) and zooming into the chosen octant, by the same rule as ZeroBot's candidates
/// (argmax at test time, the softmax/uniform mixture in training). The gripper teleports to the
/// last chosen candidate; a level with no valid octant ends the zoom at the level above.
fn choose_octree_contacts(
    learner: &Learner,
    needs: &[bool],
    stage: &[usize],
    acting: &Acting,
    rng: &mut SplitMix64,
    rollout: &mut Rollout,
    keys: &DecisionKeys,
) -> Result<Vec<Option<(Candidate, f32)>>, EnvError> {
    let root = Cell::workspace(learner.vec_env.context());
    let mut cells: Vec<Option<Cell>> = needs.iter().map(|&b| b.then_some(root)).collect();
    let mut chosen: Vec<Option<(Candidate, f32)>> = vec![None; needs.len()];
    for level in 0..OCTREE_LEVELS as u64 {
        if cells.iter().all(Option::is_none) {
            break;
        }
        let (sampler, stages, cells_now) = (&learner.sampler, &learner.stages, &cells);
        let per_env = learner.vec_env.map_envs(|i, env, context| {
            let kinds = stages.get(stage[i]).map(|s| s.0.as_slice()).unwrap_or(&[]);
            let Some(cell) = cells_now[i].filter(|_| !kinds.is_empty()) else {
                return (Vec::new(), Vec::new());
            };
            let mut stream = keys.stream(i, level);
            let base = env.state_values(context);
            let mut found = Vec::new();
            let mut states = Vec::new();
            // The eight octants are tested against the same obstacles.
            let obstacles = env.perceived_obstacles(context);
            for child in cell.children() {
                let kind = kinds[(stream.next_u64() % kinds.len() as u64) as usize];
                let angle = stream.uniform(-std::f64::consts::PI, std::f64::consts::PI) as f32;
                if let Some(c) = octree_candidate(&obstacles, context, &child, kind, angle) {
                    states.push(
                        acting
                            .observations
                            .normalize(&sampler.imagined_state(&base, context, &c)),
                    );
                    found.push((child, c));
                }
            }
            (found, states)
        });
        rollout.candidates_drawn += 8 * cells.iter().filter(|c| c.is_some()).count();
        let total: usize = per_env.iter().map(|(f, _)| f.len()).sum();
        rollout.candidates_valid += total;
        let rows: Vec<f32> = per_env
            .iter()
            .flat_map(|(_, s)| s.iter().flatten().copied())
            .collect();
        let values = batch_values(learner, acting, rows, total);
        let mut offset = 0;
        for (i, (found, states)) in per_env.iter().enumerate() {
            let scores = &values[offset..offset + found.len()];
            offset += found.len();
            if cells[i].is_none() {
                continue;
            }
            let k = pick(acting, scores, rng, rollout);
            keep_anchors(learner, acting, states, k, rollout);
            match k {
                Some(k) => {
                    cells[i] = Some(found[k].0);
                    chosen[i] = Some((found[k].1, scores[k]));
                }
                None => cells[i] = None,
            }
        }
    }
    Ok(chosen)
}
