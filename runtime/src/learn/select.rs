//! Contact selection from candidate values: p = (1−K)·softmax(V/T) + K/N in training (with a
//! high K during the value warm-up), argmax at test time.

use crate::math::SplitMix64;

/// The selection probabilities over `values` (one per valid candidate).
pub fn selection_probabilities(values: &[f32], uniform_k: f64, temperature: f64) -> Vec<f64> {
    let n = values.len();
    if n == 0 {
        return Vec::new();
    }
    let t = temperature.max(1e-6);
    let max = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let exps: Vec<f64> = values
        .iter()
        .map(|&v| {
            let e = ((f64::from(v) - f64::from(max)) / t).exp();
            if e.is_finite() { e } else { 0.0 }
        })
        .collect();
    let sum: f64 = exps.iter().sum();
    let k = uniform_k.clamp(0.0, 1.0);
    exps.iter()
        .map(|&e| {
            let softmax = if sum > 0.0 { e / sum } else { 1.0 / n as f64 };
            (1.0 - k) * softmax + k / n as f64
        })
        .collect()
}

/// An index drawn from `probabilities` (which sum to 1).
pub fn sample_index(probabilities: &[f64], rng: &mut SplitMix64) -> usize {
    let target = rng.next_f64();
    let mut cumulative = 0.0;
    for (i, p) in probabilities.iter().enumerate() {
        cumulative += p;
        if target < cumulative {
            return i;
        }
    }
    probabilities.len().saturating_sub(1)
}

/// The index of the largest value (the first of ties).
pub fn argmax(values: &[f32]) -> Option<usize> {
    let mut best: Option<(usize, f32)> = None;
    for (i, &v) in values.iter().enumerate() {
        if best.is_none_or(|(_, b)| v > b) {
            best = Some((i, v));
        }
    }
    best.map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probabilities_mix_softmax_and_uniform() {
        let p = selection_probabilities(&[0.0, 1.0f32.ln() + 2.0f32.ln(), 0.0], 0.3, 1.0);
        // softmax of [0, ln 2, 0] = [1/4, 1/2, 1/4].
        let expected = [0.7 * 0.25 + 0.1, 0.7 * 0.5 + 0.1, 0.7 * 0.25 + 0.1];
        for (a, b) in p.iter().zip(expected) {
            assert!((a - b).abs() < 1e-6, "{p:?}");
        }
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn k_one_is_uniform_and_low_temperature_is_greedy() {
        let values = [3.0, -1.0, 10.0, 2.0];
        let uniform = selection_probabilities(&values, 1.0, 1.0);
        assert!(uniform.iter().all(|&p| (p - 0.25).abs() < 1e-12));
        let greedy = selection_probabilities(&values, 0.0, 1e-3);
        assert!((greedy[2] - 1.0).abs() < 1e-9);
        assert_eq!(argmax(&values), Some(2));
        assert_eq!(argmax(&[]), None);
    }

    #[test]
    fn sampled_frequencies_follow_the_probabilities() {
        // K = 0.2, T = 0.5 over four values: the empirical frequencies of 200,000 draws are
        // within 4 standard errors of p.
        let values = [0.0, 0.5, 1.0, -0.5];
        let p = selection_probabilities(&values, 0.2, 0.5);
        let mut counts = [0usize; 4];
        let mut rng = SplitMix64::new(11);
        let draws = 200_000;
        for _ in 0..draws {
            counts[sample_index(&p, &mut rng)] += 1;
        }
        for (i, &c) in counts.iter().enumerate() {
            let f = c as f64 / draws as f64;
            let se = (p[i] * (1.0 - p[i]) / draws as f64).sqrt();
            assert!(
                (f - p[i]).abs() < 4.0 * se,
                "candidate {i}: {f} vs {}",
                p[i]
            );
        }
        // The uniform floor: even the worst candidate keeps at least K/N.
        assert!(p.iter().all(|&q| q >= 0.2 / 4.0 - 1e-12));
    }
}
