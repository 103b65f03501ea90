//! What a run will need in memory, estimated from its plan before anything is allocated, and
//! what this machine (or its cgroup, e.g. a Slurm job's `--mem`) can give it.
//!
//! The estimate is a model, not a measurement: a fixed part (the process, the networks and their
//! optimiser state) plus a part per env (its rapier world, its share of the learner's batch and
//! of the contact sampler's candidate batch). The per-env physics constants are calibrated on
//! measured peak resident memory (`zerobot sim/train --envs 64…2048` under `/usr/bin/time`, see
//! docs/benchmarks.md) and rounded up, so the estimate errs high.

use std::fmt;

use crate::world::EnvConfig;

/// Bytes of a run's process before any env: the binary, burn's allocator pools, the scene.
const FIXED_BYTES: u64 = 96 << 20;
/// A rapier world with the gripper, the table and an idle object, per env.
const WORLD_BYTES: u64 = 160 << 10;
/// Each convex piece of the object, in every env's world (colliders, broad-phase proxies,
/// contact manifolds while touched).
const PIECE_BYTES: u64 = 16 << 10;
/// Each background body, in every env's world.
const BODY_BYTES: u64 = 8 << 10;

/// What the memory is for: the learner's buffers exist only in training.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Workload {
    /// `zerobot sim` and benchmarks: the worlds only.
    Simulate,
    /// `zerobot eval`: the worlds, the policy, the contact candidates, `episodes` results per env.
    Evaluate { episodes: usize },
    /// `zerobot train`: all of the above and the learner's batch and optimiser state.
    Train,
}

/// An estimate, in bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Estimate {
    pub envs: usize,
    pub per_env: u64,
    pub fixed: u64,
    pub total: u64,
}

/// What a run of `envs` envs of `config` needs (saturating: a silly env count gives a huge
/// number, not an overflow).
pub fn estimate(config: &EnvConfig, envs: usize, workload: Workload) -> Estimate {
    let train = &config.train;
    let obs: u64 = train.observation.iter().map(|p| u64::from(p.size)).sum();
    let action: u64 = 7;
    let pieces = u64::from(config.sim.object.max_convex_hulls.max(1));
    let bodies = config.sim.background.len() as u64;
    let physics = WORLD_BYTES + pieces * PIECE_BYTES + bodies * BODY_BYTES;
    // Every env holds its flow points' goal and current positions (f32 × 3 each).
    let flow = u64::from(train.reward.flow_points) * 24;
    // V(s') of every candidate contact: one observation row each, and its forward pass.
    let hidden: Vec<u64> = train.ppo.as_ref().map_or_else(
        || vec![64, 64],
        |p| p.hidden.iter().map(|&h| u64::from(h)).collect(),
    );
    let widest = hidden.iter().copied().max().unwrap_or(64).max(obs);
    let candidates = u64::from(train.action_space.sampler.candidates) * (obs + widest) * 4 * 2;
    let mut sizes = vec![obs];
    sizes.extend(&hidden);
    let layers: u64 = sizes
        .windows(2)
        .map(|w| w[0].saturating_mul(w[1]))
        .fold(0, u64::saturating_add)
        .saturating_add(hidden.last().copied().unwrap_or(64) * (action + 1));
    // Policy and value networks; in training also gradients and Adam's two moments.
    let copies = if workload == Workload::Train { 8 } else { 2 };
    let networks = layers.saturating_mul(4 * copies);
    let activations: u64 = hidden.iter().sum::<u64>() * 4;
    let per_env = match workload {
        Workload::Simulate => physics + flow,
        Workload::Evaluate { episodes } => {
            physics + flow + candidates + (episodes as u64).saturating_mul(256)
        }
        Workload::Train => {
            // One iteration's batch: every step of every env's episodes, with its
            // observation, action, log-prob, value, return and advantage, and the activations
            // kept for the backward pass (forward and backward, policy and value).
            let steps = u64::from(
                train
                    .ppo
                    .as_ref()
                    .map_or(16, |p| p.rollout_steps)
                    .max(train.episode_steps),
            );
            let row = (obs + action + 6) * 4 + activations * 4;
            physics + flow + candidates + steps.saturating_mul(row)
        }
    };
    let fixed = FIXED_BYTES.saturating_add(networks);
    let total = (envs as u64).saturating_mul(per_env).saturating_add(fixed);
    Estimate {
        envs,
        per_env,
        fixed,
        total,
    }
}

/// Where the limit came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LimitSource {
    /// `ZEROBOT_MEMORY_LIMIT`.
    Variable,
    /// The cgroup's `memory.max` less what it uses (a container, a Slurm job's `--mem`).
    Cgroup,
    /// `MemAvailable` in `/proc/meminfo`.
    Machine,
}

/// The memory a run may use.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Limit {
    pub bytes: u64,
    pub source: LimitSource,
}

impl fmt::Display for Limit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let from = match self.source {
            LimitSource::Variable => "ZEROBOT_MEMORY_LIMIT",
            LimitSource::Cgroup => "this process's cgroup limit, less what it uses",
            LimitSource::Machine => "available on this machine",
        };
        write!(f, "{} ({from})", human(self.bytes))
    }
}

/// The environment variable that sets the memory limit of a run (`8G`, `512M`, `2GiB` or bytes).
pub const LIMIT_VARIABLE: &str = "ZEROBOT_MEMORY_LIMIT";

/// The memory a run may use: `ZEROBOT_MEMORY_LIMIT` if set, else the smaller of what the machine
/// has available and what the cgroup allows. `None` where neither can be read (not Linux).
pub fn limit() -> Result<Option<Limit>, String> {
    if let Ok(text) = std::env::var(LIMIT_VARIABLE) {
        return parse_bytes(&text)
            .map(|bytes| {
                Some(Limit {
                    bytes,
                    source: LimitSource::Variable,
                })
            })
            .ok_or_else(|| {
                format!("{LIMIT_VARIABLE}=`{text}` is not a size (write e.g. 8G, 512M or bytes)")
            });
    }
    let machine = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find_map(|line| line.strip_prefix("MemAvailable:"))
                .and_then(|rest| {
                    rest.trim()
                        .trim_end_matches("kB")
                        .trim()
                        .parse::<u64>()
                        .ok()
                })
        })
        .map(|kb| Limit {
            bytes: kb * 1024,
            source: LimitSource::Machine,
        });
    let cgroup = cgroup_headroom().map(|bytes| Limit {
        bytes,
        source: LimitSource::Cgroup,
    });
    Ok(match (machine, cgroup) {
        (Some(m), Some(c)) => Some(if c.bytes < m.bytes { c } else { m }),
        (m, c) => m.or(c),
    })
}

/// cgroup v2 `memory.max − memory.current` of this process's cgroup, where it has a limit.
fn cgroup_headroom() -> Option<u64> {
    let membership = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    let path = membership
        .lines()
        .find_map(|line| line.strip_prefix("0::"))?
        .trim();
    let dir = std::path::Path::new("/sys/fs/cgroup").join(path.trim_start_matches('/'));
    let read = |name: &str| std::fs::read_to_string(dir.join(name)).ok();
    let max: u64 = read("memory.max")?.trim().parse().ok()?;
    let current: u64 = read("memory.current")
        .and_then(|t| t.trim().parse().ok())
        .unwrap_or(0);
    Some(max.saturating_sub(current))
}

/// `8G`, `8GB`, `8GiB`, `512M`, `100k` or plain bytes (powers of 1024).
pub fn parse_bytes(text: &str) -> Option<u64> {
    let text = text.trim();
    let split = text
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(text.len());
    let (number, unit) = text.split_at(split);
    let number: f64 = number.parse().ok()?;
    let scale: u64 = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1,
        "k" | "kb" | "kib" => 1 << 10,
        "m" | "mb" | "mib" => 1 << 20,
        "g" | "gb" | "gib" => 1 << 30,
        "t" | "tb" | "tib" => 1 << 40,
        _ => return None,
    };
    let bytes = number * scale as f64;
    (bytes.is_finite() && bytes >= 0.0 && bytes < u64::MAX as f64).then_some(bytes as u64)
}

/// `1.5 GiB`.
pub fn human(bytes: u64) -> String {
    const UNITS: [&str; 6] = ["B", "KiB", "MiB", "GiB", "TiB", "PiB"];
    let mut value = bytes as f64;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{bytes} B")
    } else {
        format!("{value:.1} {}", UNITS[unit])
    }
}

/// A run that does not fit.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}\n  help: {}", self.summary(), self.advice())]
pub struct TooLarge {
    pub estimate: Estimate,
    pub limit: Limit,
}

impl TooLarge {
    /// What the run needs against what it may use.
    pub fn summary(&self) -> String {
        let e = &self.estimate;
        format!(
            "{} envs need about {} ({} per env and {} besides); {}",
            e.envs,
            human(e.total),
            human(e.per_env),
            human(e.fixed),
            self.limit
        )
    }

    /// What to do instead.
    pub fn advice(&self) -> String {
        format!(
            "use at most {} envs here, or set {LIMIT_VARIABLE} if the estimate is wrong for this machine",
            fits(&self.estimate, &self.limit)
        )
    }
}

/// The most envs that fit under `limit` by the same estimate.
pub fn fits(estimate: &Estimate, limit: &Limit) -> u64 {
    limit.bytes.saturating_sub(estimate.fixed) / estimate.per_env.max(1)
}

/// Refuses `estimate` when it is over `limit` (no limit known: nothing to refuse).
pub fn check(estimate: Estimate, limit: Option<Limit>) -> Result<Estimate, TooLarge> {
    match limit {
        Some(limit) if estimate.total > limit.bytes => Err(TooLarge { estimate, limit }),
        _ => Ok(estimate),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_in_powers_of_1024() {
        assert_eq!(parse_bytes("8G"), Some(8 << 30));
        assert_eq!(parse_bytes("512 MiB"), Some(512 << 20));
        assert_eq!(parse_bytes("1.5k"), Some(1536));
        assert_eq!(parse_bytes("1000"), Some(1000));
        assert_eq!(parse_bytes("lots"), None);
        assert_eq!(parse_bytes("-1G"), None);
        assert_eq!(human(3 << 29), "1.5 GiB");
    }

    #[test]
    fn the_largest_fitting_count_fits_and_one_more_does_not() {
        let limit = Limit {
            bytes: 10 << 20,
            source: LimitSource::Variable,
        };
        let per = |envs: usize| Estimate {
            envs,
            per_env: 100 << 10,
            fixed: 1 << 20,
            total: (envs as u64) * (100 << 10) + (1 << 20),
        };
        let n = fits(&per(1), &limit) as usize;
        assert!(check(per(n), Some(limit.clone())).is_ok());
        assert!(check(per(n + 1), Some(limit)).is_err());
    }
}
