//! Evaluation with the paper's protocol: argmax contacts, mean actions, `envs` × `episodes`
//! episodes from seeds disjoint from training's, the success rate with a Wilson 95% interval.

use serde::{Deserialize, Serialize};

use crate::error::EnvError;
use crate::learn::episodes::{
    Acting, EpisodeObserver, Learner, Streams, Unobserved, run_episodes_observed,
};
use crate::learn::net::ActorCritic;
use crate::learn::normalize::RunningMeanStd;
use crate::math::SplitMix64;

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
    if n == 0 {
        return (0.0, 1.0);
    }
    let z = 1.959_963_984_540_054_f64;
    let n = n as f64;
    let p = successes as f64 / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// `episodes` rounds of one episode per env of `learner`.
pub fn evaluate(
    learner: &mut Learner,
    model: &ActorCritic,
    observations: &RunningMeanStd,
    episodes: usize,
    seed: u64,
) -> Result<EvalResult, EnvError> {
    let mut hooks = EvalHooks {
        observer: &mut Unobserved,
        observed_rounds: 0,
        on_round: &mut |_, _| {},
    };
    evaluate_observed(learner, model, observations, episodes, seed, &mut hooks)
}

/// What watches an evaluation: an observer of its first rounds (the video), and a callback after
/// every round with the rounds done and the result so far (progress).
pub struct EvalHooks<'a> {
    pub observer: &'a mut dyn EpisodeObserver,
    pub observed_rounds: usize,
    pub on_round: &'a mut dyn FnMut(usize, &EvalResult),
}

/// [`evaluate`], watched by `hooks`.
pub fn evaluate_observed(
    learner: &mut Learner,
    model: &ActorCritic,
    observations: &RunningMeanStd,
    episodes: usize,
    seed: u64,
    hooks: &mut EvalHooks,
) -> Result<EvalResult, EnvError> {
    let acting = Acting {
        model,
        observations,
        deterministic: true,
        uniform_k: 0.0,
        temperature: 1.0,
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
        (hooks.on_round)(round + 1, &result_of(successes, total, returns));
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
}
