//! Evaluation with the paper's protocol: argmax contacts, mean actions, `envs` × `episodes`
//! episodes from seeds disjoint from training's, the success rate with a Wilson 95% interval.

use serde::{Deserialize, Serialize};

use crate::error::EnvError;
use crate::learn::episodes::{
    Acting, EpisodeObserver, Learner, Sampling, Streams, Unobserved, run_episodes_observed,
};
use crate::learn::net::ActorCritic;
use crate::learn::normalize::RunningMeanStd;
use crate::math::{SplitMix64, pose_from_plan, rotation_angle};

/// Evaluation seeds start here (training's come from a hash of the run seed).
pub const EVAL_SEED_BASE: u64 = 1 << 48;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EvalResult {
    pub success_rate: f64,
    pub ci95_low: f64,
    pub ci95_high: f64,
    pub episodes: usize,
    pub successes: usize,
    pub mean_return: f64,
    /// Contacts chosen, and those the world refused (see [`Rollout`](crate::learn::episodes::Rollout)).
    #[serde(default)]
    pub contacts_chosen: usize,
    #[serde(default)]
    pub contacts_refused: usize,
}

/// The Wilson score interval at 95% for `successes` of `n`.
pub fn wilson_interval(successes: usize, n: usize) -> (f64, f64) {
    wilson_interval_z(successes, n, 1.959_963_984_540_054)
}

/// The Wilson score interval of `successes` of `n` at `z` standard deviations.
pub fn wilson_interval_z(successes: usize, n: usize, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let n = n as f64;
    let p = successes as f64 / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// A sequential evaluation stops early only once it has at least this many episodes.
pub const DECIDE_AFTER: usize = 128;
/// ... and the Wilson interval of its episodes at this z lies wholly on one side of the
/// threshold: a policy whose true rate is at the threshold is given up on, or accepted, at one
/// look with probability about 0.13 % each (one-sided 3 sigma), so an early stop almost never
/// decides otherwise than all the episodes would have.
pub const DECIDE_Z: f64 = 3.0;

/// Whether `successes` of `n` episodes put `threshold` out of reach: the upper end of their
/// Wilson interval at [`DECIDE_Z`] is below it.
pub fn out_of_reach(successes: usize, n: usize, threshold: f64) -> bool {
    n >= DECIDE_AFTER && wilson_interval_z(successes, n, DECIDE_Z).1 < threshold
}

/// Whether `successes` of `n` episodes already assure `threshold`: the lower end of their
/// Wilson interval at [`DECIDE_Z`] is at or above it.
pub fn assured(successes: usize, n: usize, threshold: f64) -> bool {
    n >= DECIDE_AFTER && wilson_interval_z(successes, n, DECIDE_Z).0 >= threshold
}

/// Whether a sequential evaluation against `threshold` is decided after `successes` of `n`
/// episodes, one way ([`assured`]) or the other ([`out_of_reach`]).
pub fn decided(successes: usize, n: usize, threshold: f64) -> bool {
    out_of_reach(successes, n, threshold) || assured(successes, n, threshold)
}

/// `episodes` rounds of one episode per env of `learner`.
pub fn evaluate(
    learner: &mut Learner,
    model: &ActorCritic,
    observations: &RunningMeanStd,
    episodes: usize,
    seed: u64,
) -> Result<EvalResult, EnvError> {
    evaluate_observed(
        learner,
        model,
        observations,
        episodes,
        seed,
        Sampling::GREEDY,
        &mut EvalHooks::quiet(None),
    )
}

/// Where one evaluation episode ended, against its goal (`zerobot eval --outcomes`): the
/// quantities the success criteria judge, for the episodes that pass and those that do not.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Outcome {
    /// Evaluation round (0-based) and env: the episode's seed is [`eval_seeds`]'s.
    pub round: usize,
    pub env: usize,
    pub seed: u64,
    pub success: bool,
    /// The object's final position minus its goal's, world frame (m).
    pub position_error: [f32; 3],
    /// `position_error` along the task's goal translation: negative short of the goal, positive
    /// past it. `None` for a goal without a translation.
    pub along_goal_m: Option<f32>,
    /// The angle between the object's final rotation and its goal's (degrees).
    pub rotation_error_deg: f32,
    /// The tracked joint's final value; `None` without an articulation.
    pub joint_value: Option<f32>,
    /// The object's centre of mass above where it was at the episode's start (m).
    pub com_raised_m: f32,
}

impl Outcome {
    /// The object's final distance from its goal (m).
    pub fn distance_m(&self) -> f32 {
        self.position_error
            .iter()
            .map(|e| e * e)
            .sum::<f32>()
            .sqrt()
    }
}

/// The outcomes of the round of episodes `seeds` just run on `learner`'s envs, `success[i]`
/// whether env `i`'s passed. Each env still holds its episode's last state: a learner's envs do
/// not reset on finishing ([`Learner::with_context`]).
pub fn round_outcomes(
    learner: &Learner,
    round: usize,
    seeds: &[u64],
    success: &[bool],
) -> Result<Vec<Outcome>, EnvError> {
    let vec_env = &learner.vec_env;
    let context = vec_env.context();
    let relative = pose_from_plan(&context.scene.config.train.goal).translation;
    let direction = (relative.length() > 1e-9).then(|| relative.normalize());
    (0..learner.num_envs())
        .map(|i| {
            let env = vec_env.env(i)?;
            let progress = env.progress(context, vec_env.object_pose(i)?);
            let error =
                progress.world_from_object.translation - progress.world_from_goal.translation;
            let rotation =
                progress.world_from_goal.rotation.inverse() * progress.world_from_object.rotation;
            Ok(Outcome {
                round,
                env: i,
                seed: seeds.get(i).copied().unwrap_or_default(),
                success: success.get(i).copied().unwrap_or_default(),
                position_error: error.to_array(),
                along_goal_m: direction.map(|d| error.dot(d)),
                rotation_error_deg: rotation_angle(rotation).to_degrees(),
                joint_value: progress.joint,
                com_raised_m: progress.com_raised,
            })
        })
        .collect()
}

/// What watches an evaluation: an observer of its first rounds (the video), a callback after
/// every round with the rounds done and the result so far (progress), the threshold below
/// which it may stop early, and where each episode's [`Outcome`] goes.
pub struct EvalHooks<'a> {
    pub observer: &'a mut dyn EpisodeObserver,
    pub observed_rounds: usize,
    pub on_round: &'a mut dyn FnMut(usize, &EvalResult),
    /// `Some`: every episode's outcome is appended, round by round.
    pub outcomes: Option<&'a mut Vec<Outcome>>,
    /// `Some(threshold)`: a sequential evaluation, which stops after the round that
    /// [`decided`] it against `threshold` (the stopping rule's confirmation: a failing policy
    /// costs a quarter of the episodes, a 90 % one under half). `None`: every
    /// round runs (the final evaluation).
    pub sequential: Option<f64>,
}

impl EvalHooks<'_> {
    /// After round `round` (1-based) with `successes` of `total` episodes so far: tells
    /// `on_round`, and says whether a sequential evaluation stops here.
    pub fn round_done(
        &mut self,
        round: usize,
        successes: usize,
        total: usize,
        returns: f64,
    ) -> bool {
        (self.on_round)(round, &result_of(successes, total, returns));
        self.sequential
            .is_some_and(|t| decided(successes, total, t))
    }
}

impl EvalHooks<'static> {
    /// No observer, no progress (both zero-sized: nothing is allocated, nothing leaks).
    pub fn quiet(sequential: Option<f64>) -> EvalHooks<'static> {
        EvalHooks {
            observer: Box::leak(Box::new(Unobserved)),
            observed_rounds: 0,
            on_round: Box::leak(Box::new(|_: usize, _: &EvalResult| {})),
            outcomes: None,
            sequential,
        }
    }
}

/// [`evaluate`], watched by `hooks`, the policy acting as `sampling` says ([`Sampling::GREEDY`]
/// is the paper's protocol; sampled contacts use the plan's K and T after the warm-up).
pub fn evaluate_observed(
    learner: &mut Learner,
    model: &ActorCritic,
    observations: &RunningMeanStd,
    episodes: usize,
    seed: u64,
    sampling: Sampling,
    hooks: &mut EvalHooks,
) -> Result<EvalResult, EnvError> {
    let acting = Acting {
        model,
        observations,
        sampling,
        uniform_k: learner.uniform_k,
        temperature: learner.temperature,
        streams: Streams::PerEpisode,
    };
    let n = learner.num_envs();
    let mut rng = SplitMix64::new(seed);
    let (mut successes, mut total, mut returns) = (0usize, 0usize, 0.0f64);
    let (mut chosen, mut refused) = (0usize, 0usize);
    for round in 0..episodes {
        let seeds = eval_seeds(seed, round, n);
        let rollout = if round < hooks.observed_rounds {
            run_episodes_observed(learner, &seeds, &acting, &mut rng, hooks.observer)?
        } else {
            run_episodes_observed(learner, &seeds, &acting, &mut rng, &mut Unobserved)?
        };
        successes += rollout.successes();
        total += rollout.trajectories.len();
        returns += rollout.mean_return() * rollout.trajectories.len() as f64;
        chosen += rollout.contacts_chosen;
        refused += rollout.contacts_refused;
        if let Some(outcomes) = hooks.outcomes.as_deref_mut() {
            let success: Vec<bool> = rollout.trajectories.iter().map(|t| t.success).collect();
            outcomes.extend(round_outcomes(learner, round, &seeds, &success)?);
        }
        if hooks.round_done(round + 1, successes, total, returns) {
            break;
        }
    }
    Ok(EvalResult {
        contacts_chosen: chosen,
        contacts_refused: refused,
        ..result_of(successes, total, returns)
    })
}

/// The seeds of evaluation round `round` over `n` envs: disjoint from training's, and from
/// another evaluation `seed`'s.
pub fn eval_seeds(seed: u64, round: usize, n: usize) -> Vec<u64> {
    (0..n)
        .map(|i| EVAL_SEED_BASE + seed.wrapping_mul(1 << 32) + (round * n + i) as u64)
        .collect()
}

/// The result of `successes` of `total` episodes whose returns sum to `returns`.
pub fn result_of(successes: usize, total: usize, returns: f64) -> EvalResult {
    let (low, high) = wilson_interval(successes, total);
    EvalResult {
        success_rate: successes as f64 / total.max(1) as f64,
        ci95_low: low,
        ci95_high: high,
        episodes: total,
        successes,
        mean_return: returns / total.max(1) as f64,
        contacts_chosen: 0,
        contacts_refused: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_interval_matches_a_known_case() {
        // 8 of 10: Wilson 95% = [0.4902, 0.9433].
        let (low, high) = wilson_interval(8, 10);
        assert!(
            (low - 0.4902).abs() < 1e-3 && (high - 0.9433).abs() < 1e-3,
            "{low} {high}"
        );
        let (low, high) = wilson_interval(0, 2560);
        assert!(low == 0.0 && high < 0.002);
    }

    /// 20,000 confirmations of 8 rounds of 64 episodes, each episode a success with probability
    /// `p`: whether all 512 would pass 0.8, and the episodes after which the sequential rule
    /// stopped it (`None`: it ran all 8 rounds), with its own verdict.
    fn confirmations(p: f64, rng: &mut SplitMix64) -> Vec<(bool, Option<usize>, bool)> {
        (0..20_000)
            .map(|_| {
                let (mut successes, mut stop) = (0, None);
                for round in 1..=8 {
                    successes += (0..64).filter(|_| rng.next_f64() < p).count();
                    if stop.is_none() && decided(successes, round * 64, 0.8) {
                        stop = Some((round * 64, assured(successes, round * 64, 0.8)));
                    }
                }
                let full = successes as f64 / 512.0 >= 0.8;
                (full, stop.map(|s| s.0), stop.map_or(full, |s| s.1))
            })
            .collect()
    }

    #[test]
    fn a_sequential_confirmation_almost_never_decides_otherwise_than_all_its_episodes() {
        let mut rng = SplitMix64::new(7);
        for p in [0.74, 0.78, 0.8, 0.82, 0.86] {
            let runs = confirmations(p, &mut rng);
            let differ = runs.iter().filter(|r| r.0 != r.2).count();
            assert!(
                differ < 20,
                "at p = {p}, {differ} of 20,000 early stops decided otherwise than 512 episodes"
            );
        }
    }

    #[test]
    fn a_poor_policy_is_soon_refused_and_a_clearly_good_one_soon_accepted() {
        let mut rng = SplitMix64::new(11);
        let mean_episodes = |runs: &[(bool, Option<usize>, bool)]| {
            runs.iter().map(|r| r.1.unwrap_or(512)).sum::<usize>() as f64 / runs.len() as f64
        };
        let poor = confirmations(0.6, &mut rng);
        assert!(poor.iter().all(|r| !r.2));
        let episodes = mean_episodes(&poor);
        assert!(episodes < 140.0, "a 60 % policy costs {episodes} episodes");
        let good = confirmations(0.9, &mut rng);
        assert!(good.iter().filter(|r| r.2).count() > 19_900);
        let episodes = mean_episodes(&good);
        assert!(episodes < 240.0, "a 90 % policy costs {episodes} episodes");
        // At the threshold itself, neither way early: nearly all run to the end.
        let even = confirmations(0.8, &mut rng);
        let stopped = even.iter().filter(|r| r.1.is_some()).count();
        assert!(
            stopped < 400,
            "{stopped} of 20,000 stopped early at p = 0.8"
        );
        // Never before the first 128 episodes, whatever they are.
        assert!(!decided(0, 64, 0.8) && !decided(64, 64, 0.8));
        assert!(out_of_reach(0, 128, 0.8) && assured(128, 128, 0.8));
    }
}
