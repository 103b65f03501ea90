//! Running observation normalisation and reward scaling (as in Stable-Baselines3's
//! `VecNormalize`): running mean and variance by Chan's parallel update, in f64.

use serde::{Deserialize, Serialize};

/// Clip of normalised observations, in standard deviations.
pub const OBSERVATION_CLIP: f32 = 10.0;
const EPSILON: f64 = 1e-8;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunningMeanStd {
    pub mean: Vec<f64>,
    pub var: Vec<f64>,
    pub count: f64,
}

impl RunningMeanStd {
    pub fn new(size: usize) -> RunningMeanStd {
        RunningMeanStd {
            mean: vec![0.0; size],
            var: vec![1.0; size],
            count: EPSILON,
        }
    }

    /// Merges a batch of rows (each `mean.len()` long).
    pub fn update(&mut self, rows: &[Vec<f32>]) {
        if rows.is_empty() {
            return;
        }
        let n = rows.len() as f64;
        let size = self.mean.len();
        let mut batch_mean = vec![0.0f64; size];
        for row in rows {
            for (m, &x) in batch_mean.iter_mut().zip(row) {
                *m += f64::from(x);
            }
        }
        batch_mean.iter_mut().for_each(|m| *m /= n);
        let mut batch_var = vec![0.0f64; size];
        for row in rows {
            for ((v, &x), m) in batch_var.iter_mut().zip(row).zip(&batch_mean) {
                *v += (f64::from(x) - m).powi(2);
            }
        }
        batch_var.iter_mut().for_each(|v| *v /= n);
        let total = self.count + n;
        for i in 0..size {
            let delta = batch_mean[i] - self.mean[i];
            let m2 = self.var[i] * self.count
                + batch_var[i] * n
                + delta * delta * self.count * n / total;
            self.mean[i] += delta * n / total;
            self.var[i] = m2 / total;
        }
        self.count = total;
    }

    /// `(x − mean)/std`, clipped to ±[`OBSERVATION_CLIP`].
    pub fn normalize(&self, x: &[f32]) -> Vec<f32> {
        x.iter()
            .zip(self.mean.iter().zip(&self.var))
            .map(|(&x, (&m, &v))| {
                (((f64::from(x) - m) / (v + EPSILON).sqrt()) as f32)
                    .clamp(-OBSERVATION_CLIP, OBSERVATION_CLIP)
            })
            .collect()
    }
}

/// Reward scaling: rewards divided by the running standard deviation of the discounted return.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RewardScaler {
    pub returns: RunningMeanStd,
    pub gamma: f64,
}

impl RewardScaler {
    pub fn new(gamma: f64) -> RewardScaler {
        RewardScaler {
            returns: RunningMeanStd::new(1),
            gamma,
        }
    }

    /// Feeds whole episodes of raw rewards (one slice per episode) into the return statistics.
    pub fn update(&mut self, episodes: &[Vec<f32>]) {
        let mut rows = Vec::new();
        for rewards in episodes {
            let mut ret = 0.0f64;
            for &r in rewards {
                ret = ret * self.gamma + f64::from(r);
                rows.push(vec![ret as f32]);
            }
        }
        self.returns.update(&rows);
    }

    pub fn scale(&self) -> f32 {
        (1.0 / (self.returns.var[0] + EPSILON).sqrt()) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn batched_updates_match_the_whole_sample() {
        let rows: Vec<Vec<f32>> = (0..100)
            .map(|i| vec![i as f32, (i * i) as f32 * 0.01])
            .collect();
        let mut whole = RunningMeanStd::new(2);
        whole.update(&rows);
        let mut parts = RunningMeanStd::new(2);
        for chunk in rows.chunks(7) {
            parts.update(chunk);
        }
        for i in 0..2 {
            assert!((whole.mean[i] - parts.mean[i]).abs() < 1e-9);
            assert!((whole.var[i] - parts.var[i]).abs() / whole.var[i] < 1e-9);
        }
        assert!((whole.mean[0] - 49.5).abs() < 1e-6);
        assert!((whole.var[0] - 833.25).abs() < 1e-4);
        let z = whole.normalize(&[49.5, whole.mean[1] as f32]);
        assert!(z[0].abs() < 1e-5 && z[1].abs() < 1e-5);
    }
}
