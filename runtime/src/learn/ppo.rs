//! PPO (Schulman et al. 2017) with the details that matter (Huang et al., "The 37
//! implementation details of PPO"): GAE(λ), the clipped surrogate, a value loss, an entropy
//! bonus, global-norm gradient clipping, per-minibatch advantage normalisation, Adam.

use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor};

use crate::learn::net::{ActorCritic, matrix, vector};
use crate::math::SplitMix64;

const LN_SQRT_2PI: f32 = 0.918_938_5;

/// The hyperparameters of one update, from the plan's `train.ppo`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hyper {
    pub learning_rate: f64,
    pub clip: f32,
    pub epochs: usize,
    pub minibatches: usize,
    pub value_coef: f32,
    pub entropy_coef: f32,
    pub max_grad_norm: f32,
    /// Stop after the first epoch whose mean approximate KL exceeds this (`None`: every epoch).
    pub target_kl: Option<f32>,
    /// Weight of the value anchor's loss beside the value loss (the plan's
    /// `contact_sampler.value_anchor`; 0 or a batch without anchor rows: none).
    pub anchor_coef: f32,
}

/// GAE(λ) over one trajectory segment: `values[t]` = V(s_t), `bootstrap` = V(s_T) after the
/// last step (0 when the episode ended in a terminal state). Returns (advantages, returns).
pub fn gae(
    rewards: &[f32],
    values: &[f32],
    bootstrap: f32,
    gamma: f32,
    lambda: f32,
) -> (Vec<f32>, Vec<f32>) {
    let n = rewards.len();
    let mut advantages = vec![0.0f32; n];
    let mut next_value = bootstrap;
    let mut running = 0.0f32;
    for t in (0..n).rev() {
        let delta = rewards[t] + gamma * next_value - values[t];
        running = delta + gamma * lambda * running;
        advantages[t] = running;
        next_value = values[t];
    }
    let returns = advantages.iter().zip(values).map(|(a, v)| a + v).collect();
    (advantages, returns)
}

/// log N(action; mean, exp(log_std)) summed over the dimensions.
pub fn gaussian_log_prob(action: &[f32], mean: &[f32], log_std: &[f32]) -> f32 {
    action
        .iter()
        .zip(mean)
        .zip(log_std)
        .map(|((&a, &m), &s)| {
            let z = (a - m) / s.exp();
            -0.5 * z * z - s - LN_SQRT_2PI
        })
        .sum()
}

/// The samples of one rollout, flattened row-major.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Batch {
    pub observation_size: usize,
    pub action_size: usize,
    pub observations: Vec<f32>,
    pub actions: Vec<f32>,
    pub log_probs: Vec<f32>,
    pub advantages: Vec<f32>,
    pub returns: Vec<f32>,
    /// The value anchor: normalised states (row-major, `observation_size` wide) whose V is held
    /// at `anchor_values` (V's own before the update) by a loss weighted by
    /// [`Hyper::anchor_coef`]; empty without one.
    pub anchor_observations: Vec<f32>,
    pub anchor_values: Vec<f32>,
}

impl Batch {
    pub fn len(&self) -> usize {
        self.log_probs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.log_probs.is_empty()
    }
}

/// Means over the update's minibatches, and the epochs it ran.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UpdateStats {
    /// Epochs run: `Hyper::epochs`, or fewer when `target_kl` stopped the update.
    pub epochs: u32,
    pub policy_loss: f32,
    pub value_loss: f32,
    pub entropy: f32,
    pub approx_kl: f32,
    pub clip_fraction: f32,
    pub grad_norm: f32,
    /// The value anchor's loss, ½·mean (V − V_before)² over its rows (`None` without anchor).
    pub anchor_loss: Option<f32>,
}

/// `epochs` passes over `batch` in `minibatches` shuffled minibatches (the shuffle from `rng`).
pub fn update(
    mut model: ActorCritic,
    optimizer: &mut ModuleOptimizer,
    batch: &Batch,
    hyper: &Hyper,
    rng: &mut SplitMix64,
    device: &Device,
) -> (ActorCritic, UpdateStats) {
    let n = batch.len();
    let mut stats = UpdateStats::default();
    if n == 0 {
        return (model, stats);
    }
    let minibatches = hyper.minibatches.clamp(1, n);
    let size = n.div_ceil(minibatches);
    let mut count = 0usize;
    let mut order: Vec<usize> = (0..n).collect();
    // The anchor's rows are shuffled too and split into as many chunks as there are
    // minibatches (none drawn without anchor: a run without one trains as before).
    let anchors = if hyper.anchor_coef > 0.0 {
        batch.anchor_values.len()
    } else {
        0
    };
    let mut anchor_order: Vec<usize> = (0..anchors).collect();
    let mut anchor_loss = 0.0f32;
    for _ in 0..hyper.epochs.max(1) {
        // Fisher–Yates with our generator: the same seed gives the same minibatches.
        shuffle(&mut order, rng);
        shuffle(&mut anchor_order, rng);
        let chunks = order.chunks(size).count();
        let anchor_size = anchors.div_ceil(chunks).max(1);
        let mut anchor_chunks = anchor_order.chunks(anchor_size);
        let (epoch_kl, epoch_count) = (stats.approx_kl, count);
        for chunk in order.chunks(size) {
            let anchor_rows = anchor_chunks.next().unwrap_or(&[]);
            let (next, mb) =
                minibatch_step(model, optimizer, batch, chunk, anchor_rows, hyper, device);
            model = next;
            anchor_loss += mb.anchor_loss.unwrap_or(0.0);
            stats.policy_loss += mb.policy_loss;
            stats.value_loss += mb.value_loss;
            stats.entropy += mb.entropy;
            stats.approx_kl += mb.approx_kl;
            stats.clip_fraction += mb.clip_fraction;
            stats.grad_norm += mb.grad_norm;
            count += 1;
        }
        stats.epochs += 1;
        let kl = (stats.approx_kl - epoch_kl) / (count - epoch_count).max(1) as f32;
        if hyper.target_kl.is_some_and(|target| kl > target) {
            break;
        }
    }
    let c = count.max(1) as f32;
    stats.policy_loss /= c;
    stats.value_loss /= c;
    stats.entropy /= c;
    stats.approx_kl /= c;
    stats.clip_fraction /= c;
    stats.grad_norm /= c;
    stats.anchor_loss = (anchors > 0).then_some(anchor_loss / c);
    (model, stats)
}

fn shuffle(order: &mut [usize], rng: &mut SplitMix64) {
    for i in (1..order.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        order.swap(i, j);
    }
}

fn gather(source: &[f32], width: usize, rows: &[usize]) -> Vec<f32> {
    let mut out = Vec::with_capacity(rows.len() * width);
    for &r in rows {
        out.extend_from_slice(&source[r * width..(r + 1) * width]);
    }
    out
}

fn minibatch_step(
    model: ActorCritic,
    optimizer: &mut ModuleOptimizer,
    batch: &Batch,
    rows: &[usize],
    anchor_rows: &[usize],
    hyper: &Hyper,
    device: &Device,
) -> (ActorCritic, UpdateStats) {
    let b = rows.len();
    let (os, a_size) = (batch.observation_size, batch.action_size);
    let obs = matrix(gather(&batch.observations, os, rows), b, os, device);
    let actions = matrix(gather(&batch.actions, a_size, rows), b, a_size, device);
    let old_log_probs = vector(gather(&batch.log_probs, 1, rows), device);
    let mut advantages = gather(&batch.advantages, 1, rows);
    let mean = advantages.iter().sum::<f32>() / b as f32;
    let std = (advantages.iter().map(|a| (a - mean).powi(2)).sum::<f32>() / b as f32).sqrt();
    advantages
        .iter_mut()
        .for_each(|a| *a = (*a - mean) / (std + 1e-8));
    let advantages = vector(advantages, device);
    let returns = vector(gather(&batch.returns, 1, rows), device);

    let action_mean = model.policy.forward(obs.clone());
    let log_std = model.log_std.val();
    let log_std_row: Tensor<2> = log_std.clone().unsqueeze_dim::<2>(0);
    let z = (actions - action_mean).div(log_std_row.clone().exp());
    let log_probs: Tensor<1> = (z.powi_scalar(2).mul_scalar(-0.5) - log_std_row)
        .sum_dim(1)
        .squeeze_dim::<1>(1)
        .sub_scalar(LN_SQRT_2PI * a_size as f32);
    let log_ratio = log_probs - old_log_probs;
    let ratio = log_ratio.clone().exp();
    let surrogate = ratio.clone() * advantages.clone();
    let clipped = ratio.clone().clamp(1.0 - hyper.clip, 1.0 + hyper.clip) * advantages;
    let policy_loss = surrogate.min_pair(clipped).mean().neg();
    let values = model.values(obs);
    let value_loss = (values - returns).powi_scalar(2).mean().mul_scalar(0.5);
    let entropy = log_std
        .sum()
        .add_scalar((0.5 + LN_SQRT_2PI) * a_size as f32);
    let mut loss = policy_loss.clone() + value_loss.clone().mul_scalar(hyper.value_coef)
        - entropy.clone().mul_scalar(hyper.entropy_coef);
    let mut anchor_loss = None;
    if !anchor_rows.is_empty() {
        let rows = anchor_rows.len();
        let anchor_obs = matrix(
            gather(&batch.anchor_observations, os, anchor_rows),
            rows,
            os,
            device,
        );
        let held = vector(gather(&batch.anchor_values, 1, anchor_rows), device);
        let anchor = (model.values(anchor_obs) - held)
            .powi_scalar(2)
            .mean()
            .mul_scalar(0.5);
        loss = loss
            + anchor
                .clone()
                .mul_scalar(hyper.value_coef * hyper.anchor_coef);
        anchor_loss = Some(anchor);
    }

    let mut grads = GradientsParams::from_grads(loss.backward(), &model);
    let grad_norm = model.clip_global_norm(&mut grads, hyper.max_grad_norm);

    let ratio_host = crate::learn::net::host(ratio.detach());
    let log_ratio_host = crate::learn::net::host(log_ratio.detach());
    let approx_kl = ratio_host
        .iter()
        .zip(&log_ratio_host)
        .map(|(r, lr)| (r - 1.0) - lr)
        .sum::<f32>()
        / b as f32;
    let clip_fraction = ratio_host
        .iter()
        .filter(|r| (**r - 1.0).abs() > hyper.clip)
        .count() as f32
        / b as f32;
    let stats = UpdateStats {
        // A minibatch is not an epoch: `update` counts those.
        epochs: 0,
        policy_loss: policy_loss.into_scalar::<f32>(),
        value_loss: value_loss.into_scalar::<f32>(),
        entropy: entropy.into_scalar::<f32>(),
        approx_kl,
        clip_fraction,
        grad_norm,
        anchor_loss: anchor_loss.map(|a| a.into_scalar::<f32>()),
    };
    let model = optimizer.step(hyper.learning_rate, model, grads);
    (model, stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gae_matches_a_hand_computed_case() {
        // γ = 0.9, λ = 0.8, rewards [1, 0, 2], values [0.5, 1.0, 1.5], bootstrap 2.0:
        // δ2 = 2 + 0.9·2 − 1.5 = 2.3;  A2 = 2.3
        // δ1 = 0 + 0.9·1.5 − 1.0 = 0.35;  A1 = 0.35 + 0.72·2.3 = 2.006
        // δ0 = 1 + 0.9·1.0 − 0.5 = 1.4;   A0 = 1.4 + 0.72·2.006 = 2.84432
        let (adv, ret) = gae(&[1.0, 0.0, 2.0], &[0.5, 1.0, 1.5], 2.0, 0.9, 0.8);
        let expected = [2.84432, 2.006, 2.3];
        for (a, e) in adv.iter().zip(expected) {
            assert!((a - e).abs() < 1e-5, "{adv:?}");
        }
        assert!((ret[0] - 3.34432).abs() < 1e-5 && (ret[2] - 3.8).abs() < 1e-5);
        // A terminal end (bootstrap 0) with λ = 1 gives the discounted return minus V.
        let (adv, _) = gae(&[1.0, 1.0], &[0.0, 0.0], 0.0, 0.5, 1.0);
        assert!((adv[0] - 1.5).abs() < 1e-6 && (adv[1] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn log_prob_of_a_standard_normal() {
        let lp = gaussian_log_prob(&[0.0, 1.0], &[0.0, 0.0], &[0.0, 0.0]);
        assert!((lp - (-2.0 * LN_SQRT_2PI - 0.5)).abs() < 1e-6);
    }
}
