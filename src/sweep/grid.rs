//! A sweep file's grid: its cells (one training run each), expanded from the groups, with the
//! task globs resolved, and checked against the compiled tasks.
//!
//! The top-level grid is the group `default`; every entry of `groups` adds its own cells with
//! the top-level values it does not override. Cells come group by group (default first), then
//! seed by seed, so a sweep cut short has seed 0 of every cell before any seed 1.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use serde::Serialize;
use zerobot_compiler::files::normalise;
use zerobot_compiler::plan::{PpoConfig, SamplerConfig};
use zerobot_compiler::{CompileError, CompileOptions, compile_file};
use zerobot_spec::diagnostic::{did_you_mean, sort_diagnostics};
use zerobot_spec::sweep::{
    ContactEverySpec, DEFAULT_GROUP, EvaluationWorld, MAX_SWEEP_FILE_BYTES, SeedsSpec,
    StoppingRule as RuleSpec, StoppingSpec, SweepFile, TrainingOverridesSpec, decode_sweep_text,
    is_sweep_source, load_sweep,
};
use zerobot_spec::training::{ContactSamplerSpec, PpoSpec};
use zerobot_spec::{Diagnostic, Sp, Span};

use crate::report::render_text;
use zerobot_runtime::learn::train::EpisodeEnd;

/// Evaluation environments, episodes per environment: the paper's protocol (256 × 10).
pub const DEFAULT_EVAL_ENVS: u32 = 256;
pub const DEFAULT_EVAL_EPISODES: u32 = 10;
/// Episodes of the confirmed rule's confirmation (the runtime's default).
pub const DEFAULT_CONFIRM_EPISODES: u32 = zerobot_runtime::learn::train::CONFIRM_EPISODES as u32;

/// One training run of a sweep: a plan variant of a task with one seed and the group's settings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cell {
    /// `default` for the top-level grid, else the group's name.
    pub group: String,
    /// The task file: the sweep file's directory joined with the entry, `.` and `..` folded.
    pub task_file: PathBuf,
    /// The task's `name` (the file stem when the file does not load).
    pub task_name: String,
    /// The plan variant: `zerobot` or a baseline's name.
    pub variant: String,
    pub seed: u64,
    /// The training budget, seconds; `None` keeps the task's `training.time_limit_s`.
    pub time_limit_s: Option<f64>,
    pub training: TrainingOverrides,
    pub evaluation: Evaluation,
}

impl Cell {
    /// `group/task-variant-sSEED`: the run's directory relative to the sweep's output directory.
    pub fn id(&self) -> String {
        format!(
            "{}/{}-{}-s{}",
            self.group, self.task_name, self.variant, self.seed
        )
    }
}

/// A group's overrides of the task's training settings; `None` keeps the task's value.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrainingOverrides {
    /// Parallel simulated environments.
    pub envs: Option<u32>,
    /// Control steps per episode.
    pub episode_steps: Option<u32>,
    pub contact_every: Option<ContactEvery>,
    pub stopping: Option<StoppingRule>,
    /// The scene's workspace box `(min, max)`, world frame, metres.
    pub workspace: Option<([f64; 3], [f64; 3])>,
    /// Whether a grasp's goal-flow base waits while the fingers close.
    pub grasp_base_waits: Option<bool>,
    /// Training episodes always run to the horizon (`episode_end: horizon`, the default, or
    /// `settled`), or end at the first step in the goal (`episode_end: success`).
    pub to_horizon: bool,
    /// With `to_horizon`: the last step settles before it is judged (`episode_end: settled`).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub settle: bool,
    /// The contact sampler's keys the group replaces.
    #[serde(skip_serializing_if = "SamplerOverrides::is_empty")]
    pub contact_sampler: SamplerOverrides,
    /// The PPO keys the group replaces.
    #[serde(skip_serializing_if = "PpoOverrides::is_empty")]
    pub ppo: PpoOverrides,
}

/// A group's overrides of PPO (the task's `training.ppo`, lowered into the plan's `PpoConfig`);
/// `None` keeps the task's value.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct PpoOverrides {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub learning_rate: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gamma: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gae_lambda: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clip: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rollout_steps: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub epochs: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub minibatches: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value_coef: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub entropy_coef: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_grad_norm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hidden: Option<Vec<u32>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target_kl: Option<f64>,
}

impl PpoOverrides {
    fn of(spec: Option<&PpoSpec>) -> Self {
        let Some(s) = spec else {
            return Self::default();
        };
        Self {
            learning_rate: s.learning_rate.as_ref().map(|v| v.value),
            gamma: s.gamma.as_ref().map(|v| v.value),
            gae_lambda: s.gae_lambda.as_ref().map(|v| v.value),
            clip: s.clip.as_ref().map(|v| v.value),
            rollout_steps: s.rollout_steps.as_ref().map(|v| v.value),
            epochs: s.epochs.as_ref().map(|v| v.value),
            minibatches: s.minibatches.as_ref().map(|v| v.value),
            value_coef: s.value_coef.as_ref().map(|v| v.value),
            entropy_coef: s.entropy_coef.as_ref().map(|v| v.value),
            max_grad_norm: s.max_grad_norm.as_ref().map(|v| v.value),
            hidden: s
                .hidden
                .as_ref()
                .map(|h| h.value.iter().map(|w| w.value).collect()),
            target_kl: s.target_kl.as_ref().map(|v| v.value),
        }
    }

    /// Whether the group replaces none of PPO's keys.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    /// Writes the replaced keys into a plan's PPO settings.
    pub fn apply(&self, ppo: &mut PpoConfig) {
        let PpoOverrides {
            learning_rate,
            gamma,
            gae_lambda,
            clip,
            rollout_steps,
            epochs,
            minibatches,
            value_coef,
            entropy_coef,
            max_grad_norm,
            hidden,
            target_kl,
        } = self;
        let set = |to: &mut f64, from: &Option<f64>| {
            if let Some(v) = from {
                *to = *v;
            }
        };
        set(&mut ppo.learning_rate, learning_rate);
        set(&mut ppo.gamma, gamma);
        set(&mut ppo.gae_lambda, gae_lambda);
        set(&mut ppo.clip, clip);
        set(&mut ppo.value_coef, value_coef);
        set(&mut ppo.entropy_coef, entropy_coef);
        set(&mut ppo.max_grad_norm, max_grad_norm);
        for (to, from) in [
            (&mut ppo.rollout_steps, rollout_steps),
            (&mut ppo.epochs, epochs),
            (&mut ppo.minibatches, minibatches),
        ] {
            if let Some(v) = from {
                *to = *v;
            }
        }
        if let Some(widths) = hidden {
            ppo.hidden.clone_from(widths);
        }
        if let Some(kl) = target_kl {
            ppo.target_kl = Some(*kl);
        }
    }
}

/// A group's overrides of the contact sampler (the task's `training.contact_sampler`, lowered
/// into the plan's `SamplerConfig`); `None` keeps the task's value.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct SamplerOverrides {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub candidates: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub uniform_k: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub temperature: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub warmup_episodes: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub warmup_k: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_margin: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub selection_ema: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value_anchor: Option<f64>,
}

impl SamplerOverrides {
    fn of(spec: Option<&ContactSamplerSpec>) -> Self {
        let Some(s) = spec else {
            return Self::default();
        };
        Self {
            candidates: s.candidates.as_ref().map(|v| v.value),
            uniform_k: s.uniform_k.as_ref().map(|v| v.value),
            temperature: s.temperature.as_ref().map(|v| v.value),
            warmup_episodes: s.warmup_episodes.as_ref().map(|v| v.value),
            warmup_k: s.warmup_k.as_ref().map(|v| v.value),
            contact_margin: s.contact_margin.as_ref().map(|v| v.value),
            selection_ema: s.selection_ema.as_ref().map(|v| v.value),
            value_anchor: s.value_anchor.as_ref().map(|v| v.value),
        }
    }

    /// Whether the group replaces none of the sampler's keys.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    /// Writes the replaced keys into a plan's sampler.
    pub fn apply(&self, sampler: &mut SamplerConfig) {
        let SamplerOverrides {
            candidates,
            uniform_k,
            temperature,
            warmup_episodes,
            warmup_k,
            contact_margin,
            selection_ema,
            value_anchor,
        } = *self;
        if let Some(v) = candidates {
            sampler.candidates = v;
        }
        if let Some(v) = uniform_k {
            sampler.uniform_k = v;
        }
        if let Some(v) = temperature {
            sampler.temperature = v;
        }
        if let Some(v) = warmup_episodes {
            sampler.warmup_episodes = v;
        }
        if let Some(v) = warmup_k {
            sampler.warmup_k = v;
        }
        if let Some(v) = contact_margin {
            sampler.contact_margin = v;
        }
        if let Some(v) = selection_ema {
            sampler.selection_ema = v;
        }
        if let Some(v) = value_anchor {
            sampler.value_anchor = v;
        }
    }
}

impl Default for TrainingOverrides {
    /// The task's own settings, episodes ending as the runtime's default says
    /// (`EpisodeEnd::default()`, `zerobot train`'s default too).
    fn default() -> Self {
        TrainingOverrides {
            envs: None,
            episode_steps: None,
            contact_every: None,
            stopping: None,
            workspace: None,
            grasp_base_waits: None,
            to_horizon: EpisodeEnd::default().to_horizon(),
            settle: EpisodeEnd::default().settles(),
            contact_sampler: SamplerOverrides::default(),
            ppo: PpoOverrides::default(),
        }
    }
}

/// When contacts are sampled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactEvery {
    /// One contact at the start of each episode (the paper's single-stage setting).
    Episode,
    /// A new contact every N policy steps.
    Steps(u32),
}

/// When training stops (besides the time limit).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case", tag = "rule")]
pub enum StoppingRule {
    /// The success rate over the last greedy evaluation episodes (lenient).
    GreedyWindow,
    /// zerobot's default: the greedy window, then a confirmation on `episodes` fresh episodes.
    Confirmed { episodes: u32 },
    /// The paper's: each checkpoint evaluated greedily on `envs` × `episodes` episodes.
    CheckpointEval { envs: u32, episodes: u32 },
}

/// How a trained run is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Evaluation {
    pub envs: u32,
    /// Episodes per environment.
    pub episodes: u32,
    /// Evaluate in the simulation the policy trained in.
    pub on_trained: bool,
    /// Evaluate on the real-object stand-in (reference-mesh physics, trained-mesh perception).
    pub on_transfer: bool,
    pub tracking_noise: TrackingNoise,
}

impl Default for Evaluation {
    fn default() -> Self {
        Self {
            envs: DEFAULT_EVAL_ENVS,
            episodes: DEFAULT_EVAL_EPISODES,
            on_trained: true,
            on_transfer: true,
            tracking_noise: TrackingNoise::default(),
        }
    }
}

/// The pose tracker's noise in the transfer evaluation: standard deviations per control step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct TrackingNoise {
    pub position_m: f64,
    pub rotation_deg: f64,
}

/// How the sweep's runs share the machine, as the sweep file says; `None` leaves the choice to
/// the command line and its defaults (one job; the machine's cores divided by the jobs).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize)]
pub struct Executor {
    /// Slurm instead of child processes on this machine.
    pub slurm: bool,
    /// Runs trained at once.
    pub jobs: Option<usize>,
    /// Threads per run.
    pub threads_per_job: Option<usize>,
    /// Slurm's settings (unused locally).
    pub partition: Option<String>,
    pub account: Option<String>,
    pub time_per_run_min: Option<u32>,
    pub sbatch_options: Vec<String>,
}

impl Executor {
    pub fn of(sweep: &SweepFile) -> Self {
        let spec = sweep.executor.as_ref();
        let count = |value: Option<&Sp<u32>>| value.map(|v| v.value as usize);
        let text = |value: Option<&Sp<String>>| value.map(|v| v.value.clone());
        Self {
            slurm: spec
                .and_then(|e| e.kind.as_ref())
                .is_some_and(|k| k.value == zerobot_spec::sweep::ExecutorKind::Slurm),
            jobs: count(spec.and_then(|e| e.jobs.as_ref())),
            threads_per_job: count(spec.and_then(|e| e.threads_per_job.as_ref())),
            partition: text(spec.and_then(|e| e.partition.as_ref())),
            account: text(spec.and_then(|e| e.account.as_ref())),
            time_per_run_min: spec
                .and_then(|e| e.time_per_run_min.as_ref())
                .map(|v| v.value),
            sbatch_options: spec
                .and_then(|e| e.sbatch_options.as_ref())
                .map(|o| o.value.iter().map(|v| v.value.clone()).collect())
                .unwrap_or_default(),
        }
    }
}

impl Evaluation {
    pub fn of(sweep: &SweepFile) -> Self {
        let Some(spec) = &sweep.evaluation else {
            return Self::default();
        };
        let on = |world: EvaluationWorld| {
            spec.on
                .as_ref()
                .is_none_or(|on| on.value.iter().any(|w| w.value == world))
        };
        let noise = spec.tracking_noise.as_ref();
        let noise_value = |value: Option<&Sp<f64>>| value.map_or(0.0, |v| v.value);
        Self {
            envs: spec.envs.as_ref().map_or(DEFAULT_EVAL_ENVS, |e| e.value),
            episodes: spec
                .episodes
                .as_ref()
                .map_or(DEFAULT_EVAL_EPISODES, |e| e.value),
            on_trained: on(EvaluationWorld::Trained),
            on_transfer: on(EvaluationWorld::Transfer),
            tracking_noise: TrackingNoise {
                position_m: noise_value(noise.and_then(|n| n.position_m.as_ref())),
                rotation_deg: noise_value(noise.and_then(|n| n.rotation_deg.as_ref())),
            },
        }
    }
}

impl TrainingOverrides {
    fn of(spec: Option<&TrainingOverridesSpec>) -> Self {
        let Some(spec) = spec else {
            return Self::default();
        };
        Self {
            envs: spec.envs.as_ref().map(|e| e.value),
            episode_steps: spec.episode_steps.as_ref().map(|e| e.value),
            contact_every: spec.contact_every.as_ref().map(|c| match c.value {
                ContactEverySpec::Episode => ContactEvery::Episode,
                ContactEverySpec::Steps(n) => ContactEvery::Steps(n),
            }),
            stopping: spec.stopping.as_ref().map(StoppingRule::of),
            workspace: spec.workspace.as_ref().map(|w| (w.min.value, w.max.value)),
            grasp_base_waits: spec.grasp_base_waits.as_ref().map(|g| g.value),
            to_horizon: spec
                .episode_end
                .as_ref()
                .map_or(Self::default().to_horizon, |e| {
                    e.value != zerobot_spec::sweep::EpisodeEndSpec::Success
                }),
            settle: spec
                .episode_end
                .as_ref()
                .map_or(Self::default().settle, |e| {
                    e.value == zerobot_spec::sweep::EpisodeEndSpec::Settled
                }),
            contact_sampler: SamplerOverrides::of(spec.contact_sampler.as_ref()),
            ppo: PpoOverrides::of(spec.ppo.as_ref()),
        }
    }
}

impl StoppingRule {
    fn of(spec: &StoppingSpec) -> Self {
        match spec.rule.value {
            RuleSpec::GreedyWindow => StoppingRule::GreedyWindow,
            RuleSpec::Confirmed => StoppingRule::Confirmed {
                episodes: spec
                    .episodes
                    .as_ref()
                    .map_or(DEFAULT_CONFIRM_EPISODES, |e| e.value),
            },
            RuleSpec::CheckpointEval => StoppingRule::CheckpointEval {
                envs: spec.envs.as_ref().map_or(DEFAULT_EVAL_ENVS, |e| e.value),
                episodes: spec
                    .episodes
                    .as_ref()
                    .map_or(DEFAULT_EVAL_EPISODES, |e| e.value),
            },
        }
    }
}

/// One group with the top-level values it inherits filled in.
struct GroupView<'a> {
    name: &'a str,
    tasks: &'a [Sp<String>],
    variants: &'a [Sp<String>],
    seeds: &'a SeedsSpec,
    time_limit_s: Option<f64>,
    training: TrainingOverrides,
}

fn group_views(sweep: &SweepFile) -> Vec<GroupView<'_>> {
    let top_time_limit = sweep.time_limit_s.as_ref().map(|t| t.value);
    let mut views = vec![GroupView {
        name: DEFAULT_GROUP,
        tasks: &sweep.tasks.value,
        variants: &sweep.variants.value,
        seeds: &sweep.seeds.value,
        time_limit_s: top_time_limit,
        training: TrainingOverrides::default(),
    }];
    for group in sweep.groups.iter().flat_map(|g| &g.value) {
        views.push(GroupView {
            name: &group.name.value,
            tasks: group
                .tasks
                .as_ref()
                .map_or(&sweep.tasks.value, |t| &t.value),
            variants: group
                .variants
                .as_ref()
                .map_or(&sweep.variants.value, |v| &v.value),
            seeds: group
                .seeds
                .as_ref()
                .map_or(&sweep.seeds.value, |s| &s.value),
            time_limit_s: group
                .time_limit_s
                .as_ref()
                .map(|t| t.value)
                .or(top_time_limit),
            training: TrainingOverrides::of(group.training.as_ref()),
        });
    }
    views
}

/// A task file matched by an entry of `tasks`, and where that entry is written.
#[derive(Debug, Clone)]
struct TaskMatch {
    file: PathBuf,
    entry: Span,
}

/// Resolves `tasks` entries against the sweep file's directory, each entry once however many
/// groups share it, and collects the problems of entries that match nothing.
struct Resolver {
    sweep_dir: PathBuf,
    resolved: BTreeMap<usize, Vec<PathBuf>>,
    problems: Vec<Diagnostic>,
}

impl Resolver {
    fn new(sweep_path: &Path) -> Self {
        let sweep_dir = match sweep_path.parent() {
            Some(dir) if !dir.as_os_str().is_empty() => dir.to_path_buf(),
            _ => PathBuf::from("."),
        };
        Self {
            sweep_dir,
            resolved: BTreeMap::new(),
            problems: Vec::new(),
        }
    }

    /// The task files of a group's entries: sorted by path, each file once.
    fn group_tasks(&mut self, entries: &[Sp<String>]) -> Vec<TaskMatch> {
        let mut matches: Vec<(String, TaskMatch)> = Vec::new();
        for entry in entries {
            for file in self.entry(entry) {
                let key = file
                    .canonicalize()
                    .unwrap_or_else(|_| file.clone())
                    .to_string_lossy()
                    .into_owned();
                if !matches.iter().any(|(k, _)| *k == key) {
                    matches.push((
                        key,
                        TaskMatch {
                            file,
                            entry: entry.span,
                        },
                    ));
                }
            }
        }
        let mut matches: Vec<TaskMatch> = matches.into_iter().map(|(_, m)| m).collect();
        matches.sort_by(|a, b| a.file.cmp(&b.file));
        matches
    }

    fn entry(&mut self, entry: &Sp<String>) -> Vec<PathBuf> {
        if let Some(files) = self.resolved.get(&entry.span.offset) {
            return files.clone();
        }
        let files = match self.resolve(entry) {
            Ok(files) => files,
            Err(problem) => {
                self.problems.push(problem);
                Vec::new()
            }
        };
        self.resolved.insert(entry.span.offset, files.clone());
        files
    }

    // A diagnostic is a plain value on the error path (as in the spec crate): no box.
    #[allow(clippy::result_large_err)]
    fn resolve(&self, entry: &Sp<String>) -> Result<Vec<PathBuf>, Diagnostic> {
        let text = entry.value.as_str();
        let is_glob = text.contains(['*', '?', '[']);
        if !is_glob {
            let file = fold(&self.sweep_dir.join(text));
            return if file.is_file() {
                Ok(vec![file])
            } else if file.is_dir() {
                Err(Diagnostic::new(
                    "sweep::no_task_file",
                    entry.span,
                    format!("`{text}` is a directory, not a task file"),
                )
                .label("a directory")
                .help(format!(
                    "write `{}/*.yaml` to take every task file in it",
                    text.trim_end_matches('/')
                )))
            } else {
                Err(self.missing_file(entry, &file))
            };
        }
        let dir = glob::Pattern::escape(&self.sweep_dir.to_string_lossy());
        let pattern = if Path::new(text).is_absolute() {
            normalise(text)
        } else {
            normalise(&format!("{dir}/{text}"))
        };
        let options = glob::MatchOptions {
            require_literal_leading_dot: true,
            ..glob::MatchOptions::new()
        };
        let paths = glob::glob_with(&pattern, options).map_err(|error| {
            Diagnostic::new(
                "sweep::invalid_glob",
                entry.span,
                format!("`{text}` is not a valid glob: {}", error.msg),
            )
            .label("invalid glob")
            .help("`*` matches any part of a name, `?` one character, `[abc]` one of a set")
        })?;
        let mut files: Vec<PathBuf> = paths
            .filter_map(Result::ok)
            .filter(|p| p.is_file())
            .collect();
        files.sort();
        if files.is_empty() {
            return Err(Diagnostic::new(
                "sweep::no_task_file",
                entry.span,
                format!("the glob `{text}` matches no file"),
            )
            .label("matches nothing")
            .help("paths and globs are relative to the directory of the sweep file"));
        }
        Ok(files)
    }

    fn missing_file(&self, entry: &Sp<String>, file: &Path) -> Diagnostic {
        let text = entry.value.as_str();
        let diagnostic = Diagnostic::new(
            "sweep::no_task_file",
            entry.span,
            format!("no task file at `{text}`"),
        )
        .label("no such file");
        let siblings: Vec<String> = file
            .parent()
            .and_then(|dir| std::fs::read_dir(dir).ok())
            .map(|entries| {
                entries
                    .filter_map(Result::ok)
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default();
        let wrong_name = file
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        match did_you_mean(&wrong_name, siblings.iter().map(String::as_str)) {
            Some(close) => {
                let written_dir = text.rsplit_once('/').map_or("", |(dir, _)| dir);
                let suggestion = if written_dir.is_empty() {
                    close.to_owned()
                } else {
                    format!("{written_dir}/{close}")
                };
                diagnostic.help(format!("did you mean `{suggestion}`?"))
            }
            None => {
                diagnostic.help("paths and globs are relative to the directory of the sweep file")
            }
        }
    }
}

/// `path` with `.` and `dir/..` folded.
fn fold(path: &Path) -> PathBuf {
    PathBuf::from(normalise(&path.to_string_lossy()))
}

/// The task's `name` if the file loads as a task, else its file stem.
fn task_name(file: &Path) -> String {
    let stem = || {
        file.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "task".to_owned())
    };
    let Ok(bytes) = std::fs::read(file) else {
        return stem();
    };
    zerobot_spec::load::decode_task_text(&bytes)
        .ok()
        .and_then(|text| zerobot_spec::load_task(text).ok())
        .map_or_else(stem, |task| task.name.value)
}

/// The cells of a sweep, in run order: group (default first), then seed, then task (sorted by
/// path), then variant (as listed). Globs are resolved relative to the sweep file's directory;
/// an entry that matches no file, and two task files of one group with the same task name
/// (their runs would share a directory), are located problems.
pub fn expand(sweep_path: &Path, sweep: &SweepFile) -> Result<Vec<Cell>, Vec<Diagnostic>> {
    let mut resolver = Resolver::new(sweep_path);
    let evaluation = Evaluation::of(sweep);
    let mut names: BTreeMap<PathBuf, String> = BTreeMap::new();
    let mut problems = Vec::new();
    let mut cells = Vec::new();
    for group in group_views(sweep) {
        let tasks = resolver.group_tasks(group.tasks);
        for task in &tasks {
            names
                .entry(task.file.clone())
                .or_insert_with(|| task_name(&task.file));
        }
        let mut named: Vec<(&str, &TaskMatch)> = Vec::new();
        for task in &tasks {
            let name = names.get(&task.file).map_or("", String::as_str);
            if let Some((_, first)) = named.iter().find(|(n, _)| *n == name) {
                let mut problem = Diagnostic::new(
                    "sweep::duplicate_task_name",
                    task.entry,
                    format!(
                        "`{}` and `{}` are both the task `{name}`; their runs would share directories",
                        relative_to(&resolver.sweep_dir, &first.file),
                        relative_to(&resolver.sweep_dir, &task.file)
                    ),
                )
                .label("a second task of that name")
                .help("give the tasks different names, or keep one of the two in the sweep");
                if first.entry != task.entry {
                    problem = problem.related(first.entry, "the first");
                }
                problems.push(problem);
            } else {
                named.push((name, task));
            }
        }
        for seed in group.seeds.seeds() {
            for task in &tasks {
                for variant in group.variants {
                    cells.push(Cell {
                        group: group.name.to_owned(),
                        task_file: task.file.clone(),
                        task_name: names.get(&task.file).cloned().unwrap_or_default(),
                        variant: variant.value.clone(),
                        seed,
                        time_limit_s: group.time_limit_s,
                        training: group.training.clone(),
                        evaluation,
                    });
                }
            }
        }
    }
    problems.extend(resolver.problems);
    if problems.is_empty() {
        Ok(cells)
    } else {
        sort_diagnostics(&mut problems);
        Err(problems)
    }
}

/// Compiles each task of `cells` once, without assets (its directory is its library root), and
/// reports, in the sweep file, a task that does not compile (at its entry in `tasks`) and a
/// variant that is not one of a task's plan variants (at the variant).
pub fn check(sweep_path: &Path, sweep: &SweepFile, cells: &[Cell]) -> Vec<Diagnostic> {
    let mut compiled: Vec<(&Path, Result<Vec<String>, String>)> = Vec::new();
    for cell in cells {
        if compiled.iter().any(|(file, _)| *file == cell.task_file) {
            continue;
        }
        compiled.push((&cell.task_file, plan_variants(&cell.task_file)));
    }
    let mut resolver = Resolver::new(sweep_path);
    let mut problems = Vec::new();
    let mut reported_tasks: Vec<&Path> = Vec::new();
    let mut reported_variants: Vec<(Span, PathBuf)> = Vec::new();
    for group in group_views(sweep) {
        for task in resolver.group_tasks(group.tasks) {
            let Some((file, result)) = compiled.iter().find(|(file, _)| *file == task.file) else {
                continue;
            };
            let shown = relative_to(&resolver.sweep_dir, file);
            let variants = match result {
                Ok(variants) => variants,
                Err(problem) => {
                    if !reported_tasks.contains(file) {
                        reported_tasks.push(file);
                        problems.push(
                            Diagnostic::new(
                                "sweep::task_invalid",
                                task.entry,
                                format!("the task file `{shown}` {problem}"),
                            )
                            .label("this task does not compile")
                            .help(format!(
                                "run `zerobot validate {}` to see its problems",
                                file.display()
                            )),
                        );
                    }
                    continue;
                }
            };
            let task_name = cells
                .iter()
                .find(|c| c.task_file == *file)
                .map_or("", |c| c.task_name.as_str());
            for variant in group.variants {
                let seen = (variant.span, file.to_path_buf());
                if variants.contains(&variant.value) || reported_variants.contains(&seen) {
                    continue;
                }
                reported_variants.push(seen);
                let listed = variants
                    .iter()
                    .map(|v| format!("`{v}`"))
                    .collect::<Vec<_>>()
                    .join(", ");
                let help = match did_you_mean(&variant.value, variants.iter().map(String::as_str)) {
                    Some(close) => {
                        format!("did you mean `{close}`? `{task_name}` has the variants {listed}")
                    }
                    None => format!(
                        "`{task_name}` has the variants {listed}; a baseline is a variant of a task that lists it in `baselines`"
                    ),
                };
                problems.push(
                    Diagnostic::new(
                        "sweep::unknown_variant",
                        variant.span,
                        format!(
                            "the task `{task_name}` (`{shown}`) has no variant `{}`",
                            variant.value
                        ),
                    )
                    .label(format!("not a variant of `{task_name}`"))
                    .help(help),
                );
            }
        }
    }
    sort_diagnostics(&mut problems);
    problems
}

/// The plan's variant names, or why the task does not compile ("has 3 problems").
fn plan_variants(task_file: &Path) -> Result<Vec<String>, String> {
    let root = match task_file.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let options = CompileOptions {
        root: Some(root),
        allow_outside_root: false,
        plan_dir: None,
    };
    match compile_file(task_file, &options) {
        Ok(compiled) => Ok(compiled.plan.variants.into_iter().map(|v| v.name).collect()),
        Err(CompileError::Invalid { diagnostics, .. }) => Err(match diagnostics.len() {
            1 => "has 1 problem".to_owned(),
            n => format!("has {n} problems"),
        }),
        Err(CompileError::Unreadable { reason, .. }) => Err(format!("cannot be read: {reason}")),
    }
}

/// `path` relative to `dir`, as the sweep file's author would write it.
fn relative_to(dir: &Path, path: &Path) -> String {
    let absolute = |p: &Path| fold(&std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf()));
    let (dir, path) = (absolute(dir), absolute(path));
    let dir: Vec<_> = dir.components().collect();
    let path: Vec<_> = path.components().collect();
    let common = dir.iter().zip(&path).take_while(|(a, b)| a == b).count();
    let mut parts = vec!["..".to_owned(); dir.len() - common];
    parts.extend(
        path[common..]
            .iter()
            .map(|c| c.as_os_str().to_string_lossy().into_owned()),
    );
    parts.join("/")
}

/// A sweep file loaded, expanded and checked.
#[derive(Debug, Clone)]
pub struct LoadedSweep {
    /// The sweep file's text (diagnostics of later stages point into it).
    pub text: String,
    pub sweep: SweepFile,
    pub cells: Vec<Cell>,
    pub executor: Executor,
}

/// Why a sweep file cannot be run.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The sweep file itself could not be read.
    #[error("cannot read the sweep file {}: {reason}", path.display())]
    Unreadable { path: PathBuf, reason: String },
    /// The sweep file has problems; `text` is its content, for rendering them.
    #[error("the sweep file has {} problem(s)", diagnostics.len())]
    Invalid {
        text: String,
        diagnostics: Vec<Diagnostic>,
    },
}

/// Whether the file at `path` is a sweep file (a top-level key `sweep`) rather than a task file.
pub fn is_sweep_file(path: &Path) -> bool {
    let small = std::fs::metadata(path)
        .is_ok_and(|m| m.is_file() && m.len() <= MAX_SWEEP_FILE_BYTES as u64);
    small
        && std::fs::read(path)
            .ok()
            .is_some_and(|bytes| decode_sweep_text(&bytes).is_ok_and(is_sweep_source))
}

/// Reads, loads, expands and checks the sweep file at `path`.
pub fn load_sweep_file(path: &Path) -> Result<LoadedSweep, SweepError> {
    let unreadable = |reason: String| SweepError::Unreadable {
        path: path.to_owned(),
        reason,
    };
    let metadata = std::fs::metadata(path).map_err(|e| unreadable(e.to_string()))?;
    if metadata.is_dir() {
        return Err(unreadable("it is a directory".to_owned()));
    }
    let bytes = std::fs::read(path).map_err(|e| unreadable(e.to_string()))?;
    let text = match decode_sweep_text(&bytes) {
        Ok(text) => text.to_owned(),
        Err(diagnostic) => {
            let shown = if bytes.len() > MAX_SWEEP_FILE_BYTES {
                String::new()
            } else {
                String::from_utf8_lossy(&bytes).replace('\0', " ")
            };
            return Err(SweepError::Invalid {
                text: shown,
                diagnostics: vec![diagnostic],
            });
        }
    };
    let invalid = |text: &str, diagnostics| SweepError::Invalid {
        text: text.to_owned(),
        diagnostics,
    };
    let sweep = load_sweep(&text).map_err(|d| invalid(&text, d))?;
    let cells = expand(path, &sweep).map_err(|d| invalid(&text, d))?;
    let problems = check(path, &sweep, &cells);
    if !problems.is_empty() {
        return Err(invalid(&text, problems));
    }
    let executor = Executor::of(&sweep);
    Ok(LoadedSweep {
        text,
        sweep,
        cells,
        executor,
    })
}

/// For the commands: the sweep's name, executor settings and cells, or its problems printed to
/// stderr (rendered with the file's snippets, as task files' are).
// The commands print the diagnostics here and only need to know that they did.
#[allow(clippy::result_unit_err)]
pub fn load_cells(path: &Path) -> Result<(String, Executor, Vec<Cell>), ()> {
    match load_sweep_file(path) {
        Ok(loaded) => Ok((loaded.sweep.sweep.value, loaded.executor, loaded.cells)),
        Err(SweepError::Invalid { text, diagnostics }) => {
            let color = std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none();
            let file = path.display().to_string();
            eprint!("{}", render_text(&file, &text, &diagnostics, color));
            Err(())
        }
        Err(error) => {
            eprintln!("error: {error}");
            Err(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sweep file in `dir/sweeps/` over task files in `dir/tasks/`.
    struct Library {
        dir: tempfile::TempDir,
    }

    impl Library {
        fn new(tasks: &[(&str, &str)]) -> Self {
            let dir = tempfile::TempDir::new().expect("temp dir");
            std::fs::create_dir_all(dir.path().join("sweeps")).unwrap();
            std::fs::create_dir_all(dir.path().join("tasks")).unwrap();
            for (file, text) in tasks {
                std::fs::write(dir.path().join("tasks").join(file), text).unwrap();
            }
            Self { dir }
        }

        fn expand(&self, text: &str) -> Result<Vec<Cell>, Vec<Diagnostic>> {
            let path = self.dir.path().join("sweeps/sweep.yaml");
            std::fs::write(&path, text).unwrap();
            let sweep = load_sweep(text).expect("the sweep loads");
            expand(&path, &sweep)
        }
    }

    const SLIDE_BOWL: &str = include_str!("../../tasks/slide_bowl.yaml");

    fn two_tasks() -> Library {
        Library::new(&[("a.yaml", "not a task"), ("b.yaml", "not a task either")])
    }

    const GRID: &str = "version: 1
sweep: grid
tasks: [\"../tasks/*.yaml\"]
variants: [zerobot, zb_noprior]
seeds: 3
time_limit_s: 100
evaluation: {envs: 32, on: [transfer], tracking_noise: {rotation_deg: 2}}
groups:
  - name: paper
    tasks: [../tasks/b.yaml]
    variants: [acdc_nn]
    seeds: [5, 9]
    training:
      envs: 256
      contact_every: episode
      stopping: {rule: checkpoint_eval}
";

    #[test]
    fn the_grid_has_every_cell_seed_by_seed() {
        let cells = two_tasks().expand(GRID).expect("expands");
        // 2 tasks × 2 variants × 3 seeds, then 1 task × 1 variant × 2 seeds.
        assert_eq!(cells.len(), 14);
        let ids: Vec<String> = cells.iter().map(Cell::id).collect();
        assert_eq!(
            ids[..5],
            [
                "default/a-zerobot-s0",
                "default/a-zb_noprior-s0",
                "default/b-zerobot-s0",
                "default/b-zb_noprior-s0",
                "default/a-zerobot-s1",
            ]
        );
        assert_eq!(ids[11], "default/b-zb_noprior-s2");
        assert_eq!(ids[12..], ["paper/b-acdc_nn-s5", "paper/b-acdc_nn-s9"]);
        assert!(cells[..4].iter().all(|c| c.seed == 0));
    }

    #[test]
    fn groups_inherit_the_top_level_and_override_what_they_name() {
        let cells = two_tasks().expand(GRID).expect("expands");
        let default = &cells[0];
        assert_eq!(default.group, "default");
        assert_eq!(default.time_limit_s, Some(100.0));
        assert_eq!(default.training, TrainingOverrides::default());
        let paper = &cells[12];
        assert_eq!(paper.group, "paper");
        assert_eq!(paper.time_limit_s, Some(100.0), "inherited");
        assert_eq!(
            paper.training,
            TrainingOverrides {
                envs: Some(256),
                episode_steps: None,
                contact_every: Some(ContactEvery::Episode),
                stopping: Some(StoppingRule::CheckpointEval {
                    envs: 256,
                    episodes: 10
                }),
                workspace: None,
                grasp_base_waits: None,
                to_horizon: true,
                settle: false,
                contact_sampler: SamplerOverrides::default(),
                ppo: PpoOverrides::default(),
            }
        );
        for cell in [default, paper] {
            assert_eq!(
                cell.evaluation,
                Evaluation {
                    envs: 32,
                    episodes: 10,
                    on_trained: false,
                    on_transfer: true,
                    tracking_noise: TrackingNoise {
                        position_m: 0.0,
                        rotation_deg: 2.0
                    },
                }
            );
        }
        let overridden = GRID.replace(
            "    seeds: [5, 9]\n",
            "    seeds: [5, 9]\n    time_limit_s: 1800\n",
        );
        let cells = two_tasks().expand(&overridden).expect("expands");
        assert_eq!(cells[12].time_limit_s, Some(1800.0));
        assert_eq!(cells[0].time_limit_s, Some(100.0));
        // Training episodes run to the horizon unless a group says `episode_end: success`.
        assert!(default.training.to_horizon);
        assert_eq!(GRID.matches("      envs: 256\n").count(), 1);
        let at_success = GRID.replace(
            "      envs: 256\n",
            "      envs: 256\n      episode_end: success\n",
        );
        let cells = two_tasks().expand(&at_success).expect("expands");
        assert!(!cells[12].training.to_horizon);
        assert!(cells[0].training.to_horizon);
        // `episode_end: settled` runs to the horizon and settles before the last judgement.
        let settled = GRID.replace(
            "      envs: 256\n",
            "      envs: 256\n      episode_end: settled\n",
        );
        let cells = two_tasks().expand(&settled).expect("expands");
        assert!(cells[12].training.to_horizon && cells[12].training.settle);
        assert!(cells[0].training.to_horizon && !cells[0].training.settle);
        // A group's `grasp_base_waits` reaches its cells only.
        let waits = GRID.replace(
            "      envs: 256\n",
            "      envs: 256\n      grasp_base_waits: true\n",
        );
        let cells = two_tasks().expand(&waits).expect("expands");
        assert_eq!(cells[12].training.grasp_base_waits, Some(true));
        assert_eq!(cells[0].training.grasp_base_waits, None);
        // So do the contact sampler's keys it names, and only those.
        let sampler = GRID.replace(
            "      envs: 256\n",
            "      envs: 256\n      contact_sampler: {warmup_episodes: 50, uniform_k: 0.2}\n",
        );
        let cells = two_tasks().expand(&sampler).expect("expands");
        assert_eq!(
            cells[12].training.contact_sampler,
            SamplerOverrides {
                warmup_episodes: Some(50),
                uniform_k: Some(0.2),
                ..SamplerOverrides::default()
            }
        );
        assert!(cells[0].training.contact_sampler.is_empty());
        // And PPO's.
        let ppo = GRID.replace(
            "      envs: 256\n",
            "      envs: 256\n      ppo: {learning_rate: 0.0005, epochs: 10, hidden: [128, 128]}\n",
        );
        let cells = two_tasks().expand(&ppo).expect("expands");
        assert_eq!(
            cells[12].training.ppo,
            PpoOverrides {
                learning_rate: Some(0.0005),
                epochs: Some(10),
                hidden: Some(vec![128, 128]),
                ..PpoOverrides::default()
            }
        );
        assert!(cells[0].training.ppo.is_empty());
    }

    #[test]
    fn task_files_are_folded_sorted_and_taken_once() {
        let library = two_tasks();
        let text = GRID.replace(
            "tasks: [\"../tasks/*.yaml\"]",
            "tasks: [../tasks/b.yaml, \"../tasks/*.yaml\", ./../tasks/a.yaml]",
        );
        let cells = library.expand(&text).expect("expands");
        assert_eq!(cells.len(), 14);
        let tasks_dir = library.dir.path().join("tasks");
        assert_eq!(cells[0].task_file, fold(&tasks_dir.join("a.yaml")));
        assert_eq!(cells[2].task_file, fold(&tasks_dir.join("b.yaml")));
    }

    #[test]
    fn cells_are_named_after_the_task_name_when_the_file_loads() {
        let library = Library::new(&[("bowl.yaml", SLIDE_BOWL)]);
        let text =
            "version: 1\nsweep: s\ntasks: [../tasks/bowl.yaml]\nvariants: [zerobot]\nseeds: [4]\n";
        let cells = library.expand(text).expect("expands");
        assert_eq!(cells.len(), 1);
        assert_eq!(cells[0].task_name, "slide_bowl");
        assert_eq!(cells[0].id(), "default/slide_bowl-zerobot-s4");
        assert_eq!(cells[0].evaluation, Evaluation::default());
        assert_eq!(cells[0].time_limit_s, None);
    }

    #[test]
    fn a_group_may_repeat_a_default_cell() {
        let text = "version: 1\nsweep: s\ntasks: [../tasks/a.yaml]\nvariants: [zerobot]\nseeds: 1\ngroups:\n  - name: again\n";
        let cells = two_tasks().expand(text).expect("expands");
        let ids: Vec<String> = cells.iter().map(Cell::id).collect();
        assert_eq!(ids, ["default/a-zerobot-s0", "again/a-zerobot-s0"]);
    }

    #[test]
    fn entries_that_match_nothing_are_located_once() {
        let text = "version: 1\nsweep: s\ntasks: [../tasks/c.yaml, \"../tasks/*.yml\", ../tasks]\nvariants: [zerobot]\nseeds: 1\ngroups:\n  - name: again\n";
        let problems = two_tasks().expand(text).expect_err("nothing matches");
        let found: Vec<(&str, &str)> = problems
            .iter()
            .map(|d| (d.code, &text[d.span.offset..d.span.offset + d.span.len]))
            .collect();
        assert_eq!(
            found,
            [
                ("sweep::no_task_file", "../tasks/c.yaml"),
                ("sweep::no_task_file", "\"../tasks/*.yml\""),
                ("sweep::no_task_file", "../tasks"),
            ]
        );
    }

    #[test]
    fn two_files_of_one_task_name_are_refused() {
        let library = Library::new(&[("one.yaml", SLIDE_BOWL), ("two.yaml", SLIDE_BOWL)]);
        let text =
            "version: 1\nsweep: s\ntasks: [\"../tasks/*.yaml\"]\nvariants: [zerobot]\nseeds: 1\n";
        let problems = library.expand(text).expect_err("the ids would collide");
        assert_eq!(problems.len(), 1);
        assert_eq!(problems[0].code, "sweep::duplicate_task_name");
    }

    #[test]
    fn relative_paths_climb_out_of_the_sweep_directory() {
        assert_eq!(
            relative_to(
                Path::new("/w/sweeps"),
                Path::new("/w/sweeps/../tasks/a.yaml")
            ),
            "../tasks/a.yaml"
        );
        assert_eq!(
            relative_to(Path::new("/w"), Path::new("/w/a.yaml")),
            "a.yaml"
        );
    }
}
