//! The sweep file format: a declared grid of training runs (tasks × variants × seeds, plus named
//! groups with overrides), its JSON Schema and its loading with spans.
//!
//! Loading follows the task file's two passes: the YAML tree is checked against the schema (every
//! structural problem at once), then deserialised into [`SweepFile`] and checked for what a
//! schema cannot say (names, duplicates, empty lists). Resolving the task globs and checking the
//! variants against the compiled plans happens in the `zerobot` crate (`sweep::grid`).

use std::fmt;

use schemars::generate::SchemaSettings;
use schemars::{JsonSchema, SchemaGenerator, json_schema};
use serde::Deserialize;
use serde::de::{self, Deserializer, SeqAccess, Visitor};

use crate::diagnostic::{Diagnostic, sort_diagnostics};
use crate::load::{MAX_TASK_FILE_BYTES, decode_task_text, parse_tree, widen_flow};
use crate::node::{Node, NodeKind};
use crate::span::{Sp, Span};
use crate::training::{ContactSamplerSpec, PpoSpec};
use crate::validate::validate;

/// The sweep format version this build reads.
pub const SWEEP_FORMAT_VERSION: u32 = 1;

/// The name of the top-level grid's group; no entry of `groups` may take it.
pub const DEFAULT_GROUP: &str = "default";

/// Sweep files are short, like task files.
pub const MAX_SWEEP_FILE_BYTES: usize = MAX_TASK_FILE_BYTES;

/// A zerobot sweep: a grid of training runs, tasks × variants × seeds, plus named groups of more
/// runs with overrides. Every run trains one plan variant of one task with one seed.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "zerobot sweep")]
pub struct SweepFile {
    /// Sweep format version. This build reads version 1.
    pub version: Sp<u32>,
    /// Identifier of the sweep: lowercase letters, digits and `_` (e.g. `real2sim`).
    pub sweep: Sp<String>,
    /// One sentence for people.
    #[serde(default)]
    pub description: Option<String>,
    /// Task files to train, as paths or globs (`../tasks/*.yaml`) relative to the directory of
    /// this file. At least one.
    pub tasks: Sp<Vec<Sp<String>>>,
    /// Plan variants to train: `zerobot`, or a baseline the task lists in its `baselines`.
    /// At least one.
    pub variants: Sp<Vec<Sp<String>>>,
    /// Seeds: a count N ≥ 1 (seeds 0 to N−1) or a list of distinct seeds.
    pub seeds: Sp<SeedsSpec>,
    /// Training budget per run, seconds. Default: the task's `training.time_limit_s`.
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub time_limit_s: Option<Sp<f64>>,
    /// How every trained run is evaluated.
    #[serde(default)]
    pub evaluation: Option<EvaluationSpec>,
    /// How many runs train at once.
    #[serde(default)]
    pub executor: Option<ExecutorSpec>,
    /// More cells: each group inherits every top-level value and overrides what it names.
    #[serde(default)]
    pub groups: Option<Sp<Vec<GroupSpec>>>,
}

/// Seeds to train with: a count N ≥ 1 (seeds 0 to N−1) or a list of distinct seeds.
#[derive(Debug, Clone, PartialEq)]
pub enum SeedsSpec {
    /// Seeds 0 to N−1.
    Count(u64),
    /// These seeds, in this order.
    List(Vec<Sp<u64>>),
}

impl SeedsSpec {
    /// The seeds, in the order runs are made.
    pub fn seeds(&self) -> Vec<u64> {
        match self {
            SeedsSpec::Count(count) => (0..*count).collect(),
            SeedsSpec::List(seeds) => seeds.iter().map(|s| s.value).collect(),
        }
    }
}

/// How every trained run is evaluated (the paper's protocol: argmax contacts, mean actions).
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EvaluationSpec {
    /// Parallel evaluation environments. Default 256.
    #[serde(default)]
    #[schemars(range(min = 1, max = 65536))]
    pub envs: Option<Sp<u32>>,
    /// Episodes per environment. Default 10.
    #[serde(default)]
    #[schemars(range(min = 1, max = 100000))]
    pub episodes: Option<Sp<u32>>,
    /// Where to evaluate: `trained` (the mesh the policy trained on) and/or `transfer` (the
    /// real-object stand-in). Default both.
    #[serde(default)]
    pub on: Option<Sp<Vec<Sp<EvaluationWorld>>>>,
    /// The pose tracker's noise in the `transfer` evaluation. Default none.
    #[serde(default)]
    pub tracking_noise: Option<TrackingNoiseSpec>,
}

/// A world a trained policy is evaluated in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum EvaluationWorld {
    /// The simulation the policy trained in: physics and perception on the trained mesh.
    Trained,
    /// The real-object stand-in: physics on the reference mesh, perception through the trained
    /// mesh at its tracked pose. Needs `object.mesh.reference`.
    Transfer,
}

impl EvaluationWorld {
    /// The name used in sweep files.
    pub const fn as_str(self) -> &'static str {
        match self {
            EvaluationWorld::Trained => "trained",
            EvaluationWorld::Transfer => "transfer",
        }
    }
}

/// The pose tracker's error: standard deviations of a per-control-step perturbation.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TrackingNoiseSpec {
    /// Standard deviation of each translation component, metres. Default 0.
    #[serde(default)]
    #[schemars(range(min = 0))]
    pub position_m: Option<Sp<f64>>,
    /// Standard deviation of the rotation angle, degrees. Default 0.
    #[serde(default)]
    #[schemars(range(min = 0))]
    pub rotation_deg: Option<Sp<f64>>,
}

/// How the sweep's runs share the machine.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ExecutorSpec {
    /// Where the runs go: `local` (child processes on this machine, the default) or `slurm`
    /// (one Slurm job array of the unfinished runs).
    #[serde(default)]
    pub kind: Option<Sp<ExecutorKind>>,
    /// Runs trained at once (on Slurm: array tasks running at once, `--array=…%jobs`).
    /// Default 1 locally, no limit on Slurm.
    #[serde(default)]
    #[schemars(range(min = 1, max = 1024))]
    pub jobs: Option<Sp<u32>>,
    /// Threads each run may use (on Slurm: `--cpus-per-task`). Default: the machine's cores
    /// divided by `jobs` locally, 2 on Slurm.
    #[serde(default)]
    #[schemars(range(min = 1, max = 1024))]
    pub threads_per_job: Option<Sp<u32>>,
    /// Slurm only: the partition (`--partition`).
    #[serde(default)]
    pub partition: Option<Sp<String>>,
    /// Slurm only: the account (`--account`).
    #[serde(default)]
    pub account: Option<Sp<String>>,
    /// Slurm only: the time limit of one array task, minutes (`--time`). Default: the run's
    /// training budget plus 30 minutes for building, evaluating and a resumed start.
    #[serde(default)]
    #[schemars(range(min = 1))]
    pub time_per_run_min: Option<Sp<u32>>,
    /// Slurm only: more `sbatch` options, one per entry (for example `--mem=8G`).
    #[serde(default)]
    pub sbatch_options: Option<Sp<Vec<Sp<String>>>>,
}

/// Where a sweep's runs go.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ExecutorKind {
    /// Child processes on this machine.
    Local,
    /// A Slurm job array.
    Slurm,
}

impl ExecutorKind {
    /// The name used in sweep files.
    pub const fn as_str(self) -> &'static str {
        match self {
            ExecutorKind::Local => "local",
            ExecutorKind::Slurm => "slurm",
        }
    }
}

/// A named group of cells: the top-level grid with the keys given here replaced.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GroupSpec {
    /// Identifier of the group, unique in the sweep; `default` names the top-level grid.
    pub name: Sp<String>,
    /// One sentence for people.
    #[serde(default)]
    pub description: Option<String>,
    /// Task files or globs, relative to the directory of this file. Default: the top-level
    /// `tasks`.
    #[serde(default)]
    pub tasks: Option<Sp<Vec<Sp<String>>>>,
    /// Plan variants. Default: the top-level `variants`.
    #[serde(default)]
    pub variants: Option<Sp<Vec<Sp<String>>>>,
    /// Seeds. Default: the top-level `seeds`.
    #[serde(default)]
    pub seeds: Option<Sp<SeedsSpec>>,
    /// Training budget per run, seconds. Default: the top-level `time_limit_s`.
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub time_limit_s: Option<Sp<f64>>,
    /// Overrides of the runs' training settings. Default: the task's own.
    #[serde(default)]
    pub training: Option<TrainingOverridesSpec>,
}

/// Overrides of a run's training settings; a key left out keeps the task's value.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TrainingOverridesSpec {
    /// Parallel simulated environments.
    #[serde(default)]
    #[schemars(range(min = 1, max = 65536))]
    pub envs: Option<Sp<u32>>,
    /// Control steps per episode, 1 to 100000.
    #[serde(default)]
    #[schemars(range(min = 1, max = 100000))]
    pub episode_steps: Option<Sp<u32>>,
    /// When contacts are sampled: `episode` (one contact per episode, the paper's single-stage
    /// setting) or an integer N ≥ 1 (a new contact every N policy steps).
    #[serde(default)]
    pub contact_every: Option<Sp<ContactEverySpec>>,
    /// When training stops.
    #[serde(default)]
    pub stopping: Option<StoppingSpec>,
    /// When a training episode ends: `horizon` (the default: always at the last step, success
    /// judged there: the policy learns to stay in the goal, which the evaluations judge),
    /// `success` (at the first step in the goal), or `settled` (at the horizon, then the
    /// evaluations' 0.5 s settle before the last step's reward and success: training judges as
    /// the evaluations do).
    #[serde(default)]
    pub episode_end: Option<Sp<EpisodeEndSpec>>,
    /// The scene's workspace box, world frame, metres (the task's `scene.workspace`): objects
    /// leaving it end the episode, contacts must lie in it, and it is CRL-Octree's root cell.
    #[serde(default)]
    pub workspace: Option<WorkspaceSpec>,
    /// Whether a grasp's goal-flow base waits while the fingers close (the task's
    /// `training.grasp_base_waits`).
    #[serde(default)]
    pub grasp_base_waits: Option<Sp<bool>>,
    /// The contact sampler's keys (the task's `training.contact_sampler`, same names, ranges and
    /// meaning): each key written replaces the task's value, the others keep it.
    #[serde(default)]
    pub contact_sampler: Option<ContactSamplerSpec>,
    /// PPO's keys (the task's `training.ppo`, same names, ranges and meaning): each key written
    /// replaces the task's value, the others keep it.
    #[serde(default)]
    pub ppo: Option<PpoSpec>,
}

/// When a training episode ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum EpisodeEndSpec {
    /// At the first step that meets the task's criteria.
    Success,
    /// At the horizon, success judged at its last step.
    Horizon,
    /// At the horizon, success and the last reward judged after the evaluations' settle.
    Settled,
}

/// An axis-aligned box, world frame, metres.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WorkspaceSpec {
    pub min: Sp<[f64; 3]>,
    pub max: Sp<[f64; 3]>,
}

/// When contacts are sampled: once per episode, or every N policy steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactEverySpec {
    /// One contact at the start of each episode.
    Episode,
    /// A new contact every N policy steps.
    Steps(u32),
}

/// The stopping rule: training ends when its success rate reaches the task's threshold (or at
/// the time limit).
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StoppingSpec {
    /// `confirmed` (zerobot's default: the greedy window of the last 128 evaluation episodes
    /// passes, then a confirmation on `episodes` fresh episodes judged at their end passes too),
    /// `greedy_window` (the window alone) or `checkpoint_eval` (the paper's: each checkpoint
    /// evaluated on `envs` × `episodes`).
    pub rule: Sp<StoppingRule>,
    /// `checkpoint_eval` only: parallel evaluation environments per checkpoint. Default 256.
    #[serde(default)]
    #[schemars(range(min = 1, max = 65536))]
    pub envs: Option<Sp<u32>>,
    /// `checkpoint_eval`: episodes per environment per checkpoint (default 10); `confirmed`:
    /// episodes of the confirmation in all (default 512).
    #[serde(default)]
    #[schemars(range(min = 1, max = 100000))]
    pub episodes: Option<Sp<u32>>,
}

/// A stopping rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum StoppingRule {
    /// zerobot's default: the greedy window, then a confirmation on fresh episodes.
    Confirmed,
    /// The success rate over a window of recent greedy evaluation episodes.
    GreedyWindow,
    /// The paper's: each checkpoint evaluated greedily on `envs` × `episodes` episodes.
    CheckpointEval,
}

impl StoppingRule {
    /// The name used in sweep files.
    pub const fn as_str(self) -> &'static str {
        match self {
            StoppingRule::Confirmed => "confirmed",
            StoppingRule::GreedyWindow => "greedy_window",
            StoppingRule::CheckpointEval => "checkpoint_eval",
        }
    }
}

impl<'de> Deserialize<'de> for SeedsSpec {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct SeedsVisitor;
        impl<'de> Visitor<'de> for SeedsVisitor {
            type Value = SeedsSpec;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a seed count or a list of seeds")
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<SeedsSpec, E> {
                Ok(SeedsSpec::Count(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<SeedsSpec, E> {
                u64::try_from(v)
                    .map(SeedsSpec::Count)
                    .map_err(|_| E::custom("a seed count cannot be negative"))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<SeedsSpec, A::Error> {
                let mut seeds = Vec::new();
                while let Some(seed) = seq.next_element::<Sp<u64>>()? {
                    seeds.push(seed);
                }
                Ok(SeedsSpec::List(seeds))
            }
        }
        deserializer.deserialize_any(SeedsVisitor)
    }
}

impl JsonSchema for SeedsSpec {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "Seeds".into()
    }

    fn json_schema(_: &mut SchemaGenerator) -> schemars::Schema {
        json_schema!({
            "description": "Seeds: a count N ≥ 1 (seeds 0 to N−1) or a list of distinct seeds.",
            "anyOf": [
                {
                    "description": "Seeds 0 to N−1.",
                    "type": "integer",
                    "format": "uint64",
                    "minimum": 1
                },
                {
                    "description": "These seeds, each once.",
                    "type": "array",
                    "items": {"type": "integer", "format": "uint64", "minimum": 0}
                }
            ]
        })
    }
}

impl<'de> Deserialize<'de> for ContactEverySpec {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct ContactEveryVisitor;
        impl<'de> Visitor<'de> for ContactEveryVisitor {
            type Value = ContactEverySpec;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("`episode` or a number of policy steps")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<ContactEverySpec, E> {
                match v {
                    "episode" => Ok(ContactEverySpec::Episode),
                    other => Err(E::unknown_variant(other, &["episode"])),
                }
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<ContactEverySpec, E> {
                u32::try_from(v)
                    .map(ContactEverySpec::Steps)
                    .map_err(|_| E::custom("too many policy steps"))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<ContactEverySpec, E> {
                u32::try_from(v)
                    .map(ContactEverySpec::Steps)
                    .map_err(|_| E::custom("the number of policy steps cannot be negative"))
            }
        }
        deserializer.deserialize_any(ContactEveryVisitor)
    }
}

impl JsonSchema for ContactEverySpec {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "ContactEvery".into()
    }

    fn json_schema(_: &mut SchemaGenerator) -> schemars::Schema {
        json_schema!({
            "description": "When contacts are sampled: `episode` or every N ≥ 1 policy steps.",
            "anyOf": [
                {
                    "description": "One contact at the start of each episode.",
                    "type": "string",
                    "const": "episode"
                },
                {
                    "description": "A new contact every N policy steps.",
                    "type": "integer",
                    "format": "uint32",
                    "minimum": 1
                }
            ]
        })
    }
}

/// The JSON Schema of a sweep file, generated from the serde types and their doc comments.
pub fn sweep_schema() -> serde_json::Value {
    let generator = SchemaSettings::draft07().into_generator();
    generator.into_root_schema_for::<SweepFile>().to_value()
}

/// The schema as committed in `schema/sweep.schema.json`: pretty JSON with a final newline.
pub fn sweep_schema_text() -> String {
    let mut text = serde_json::to_string_pretty(&sweep_schema()).unwrap_or_default();
    text.push('\n');
    text
}

/// Whether `source` is a sweep file rather than a task file: its top level is a mapping with the
/// key `sweep`. Text that is not YAML is not a sweep file.
pub fn is_sweep_source(source: &str) -> bool {
    let Ok(tree) = parse_tree(source) else {
        return false;
    };
    match tree.kind {
        NodeKind::Map(entries) => entries
            .iter()
            .any(|(key, _)| matches!(&key.kind, NodeKind::Str(k) if k == "sweep")),
        _ => false,
    }
}

/// Decodes the bytes of a sweep file as UTF-8 text, refusing huge or binary files.
pub fn decode_sweep_text(bytes: &[u8]) -> Result<&str, Diagnostic> {
    if bytes.len() > MAX_SWEEP_FILE_BYTES {
        return Err(Diagnostic::new(
            "spec::file_too_large",
            Span::file_start(),
            format!(
                "the sweep file is {} bytes; sweep files are limited to {MAX_SWEEP_FILE_BYTES} bytes",
                bytes.len()
            ),
        )
        .label("file starts here")
        .help("a sweep file is a short YAML document: list task files, do not paste them in"));
    }
    decode_task_text(bytes).map_err(for_sweep)
}

fn options() -> serde_saphyr::Options {
    serde_saphyr::options! {
        duplicate_keys: serde_saphyr::options::DuplicateKeyPolicy::PassThrough,
        non_finite_float_policy: serde_saphyr::options::NonFiniteFloatPolicy::PassThrough,
        with_snippet: false,
    }
}

/// Parses and checks a sweep file. On failure returns every problem found, in file order.
pub fn load_sweep(source: &str) -> Result<SweepFile, Vec<Diagnostic>> {
    let mut tree = parse_tree(source).map_err(|d| vec![for_sweep(d)])?;
    keys_as_written(&mut tree, source);
    if matches!(tree.kind, NodeKind::Null) {
        return Err(vec![
            Diagnostic::new(
                "spec::empty_file",
                Span::file_start(),
                "the sweep file is empty",
            )
            .label("nothing here")
            .help("start from the example in docs/sweeps.md"),
        ]);
    }
    let problems = validate(&tree, &sweep_schema());
    if !problems.is_empty() {
        let problems = problems
            .into_iter()
            .map(|d| either_form(for_sweep(d)))
            .collect();
        return Err(finish(source, problems));
    }
    let sweep = serde_saphyr::from_str_with_options::<SweepFile>(source, options())
        .map_err(|error| vec![from_serde_error(source, &error)])?;
    let problems = check_sweep(&sweep);
    if problems.is_empty() {
        Ok(sweep)
    } else {
        Err(finish(source, problems))
    }
}

/// YAML 1.1 reads a plain `on`, `off`, `yes` or `no` as a boolean; as a key (`evaluation.on`)
/// it is the word as written.
fn keys_as_written(node: &mut Node, source: &str) {
    match &mut node.kind {
        NodeKind::Map(entries) => {
            for (key, value) in entries {
                if matches!(key.kind, NodeKind::Bool(_))
                    && let Some(text) = source.get(key.span.offset..key.span.offset + key.span.len)
                {
                    key.kind = NodeKind::Str(text.to_owned());
                }
                keys_as_written(value, source);
            }
        }
        NodeKind::Seq(items) => {
            for item in items {
                keys_as_written(item, source);
            }
        }
        _ => {}
    }
}

fn finish(source: &str, mut problems: Vec<Diagnostic>) -> Vec<Diagnostic> {
    for problem in &mut problems {
        problem.span = widen_flow(source, problem.span);
    }
    sort_diagnostics(&mut problems);
    problems
}

/// The task file's loader says "the task file"; on a sweep it is the sweep file. Help lines of
/// missing keys quote the schema's descriptions and are left as written.
fn for_sweep(mut diagnostic: Diagnostic) -> Diagnostic {
    fn reword(text: &str) -> String {
        text.replace("the task file", "the sweep file")
            .replace("a task file", "a sweep file")
            .replace("task files are", "sweep files are")
    }
    diagnostic.message = reword(&diagnostic.message);
    if diagnostic.code != "spec::missing_field" {
        diagnostic.help = diagnostic.help.as_deref().map(reword);
    }
    diagnostic
}

/// `seeds` and `contact_every` take a number or another form. Where a value fits neither, the
/// validator describes only one of them; say both, and how to write each.
fn either_form(mut diagnostic: Diagnostic) -> Diagnostic {
    let message = diagnostic.message.as_str();
    let (path, found) = match diagnostic.code {
        "spec::wrong_type" => {
            let Some((path, rest)) = message.strip_prefix('`').and_then(|m| m.split_once('`'))
            else {
                return diagnostic;
            };
            let Some((_, found)) = rest.split_once(", found ") else {
                return diagnostic;
            };
            (path, found.to_owned())
        }
        "spec::unknown_variant" => {
            let Some((value, path)) = message
                .strip_prefix("unknown value `")
                .and_then(|m| m.split_once("` for `"))
            else {
                return diagnostic;
            };
            (path.trim_end_matches('`'), format!("`{value}`"))
        }
        _ => return diagnostic,
    };
    let (wanted, help) = if path == "seeds" || path.ends_with(".seeds") {
        (
            "a count ≥ 1 or a list of seeds",
            "write a count such as `3` (seeds 0, 1 and 2) or a list such as `[0, 1, 2]`",
        )
    } else if path.ends_with(".contact_every") {
        (
            "`episode` or an integer ≥ 1",
            "write `episode` (one contact per episode) or a number of policy steps such as `10`",
        )
    } else {
        return diagnostic;
    };
    diagnostic.message = format!("`{path}` must be {wanted}, found {found}");
    diagnostic.label = format!("expected {wanted}");
    diagnostic.help = Some(help.to_owned());
    diagnostic
}

/// The schema pass accepted the tree, so serde should too; if it does not, say where.
fn from_serde_error(source: &str, error: &serde_saphyr::Error) -> Diagnostic {
    let span = error
        .location()
        .map(|location| Span::from_location(&location, source))
        .filter(|span| span.offset <= source.len())
        .unwrap_or_default();
    let text = error.to_string();
    let first_line = text.lines().next().unwrap_or("invalid value").trim();
    let message = match first_line.find(" at line ") {
        Some(cut) => &first_line[..cut],
        None => first_line,
    };
    Diagnostic::new("spec::invalid", span, message.to_owned())
        .label("here")
        .help("fix this value")
}

/// What the schema cannot say: the version, names, empty lists, duplicates, and stopping
/// options that do not apply to their rule. Returns every problem found.
pub fn check_sweep(sweep: &SweepFile) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    if sweep.version.value != SWEEP_FORMAT_VERSION {
        out.push(
            Diagnostic::new(
                "sweep::unsupported_version",
                sweep.version.span,
                format!(
                    "sweep format version {} is not supported; this zerobot reads version {SWEEP_FORMAT_VERSION}",
                    sweep.version.value
                ),
            )
            .label("unknown version")
            .help(format!(
                "write `version: {SWEEP_FORMAT_VERSION}` and check the file against docs/sweeps.md"
            )),
        );
    }
    check_name(&mut out, "the sweep name", &sweep.sweep);
    check_tasks(&mut out, "tasks", &sweep.tasks, false);
    check_variants(&mut out, "variants", &sweep.variants, false);
    check_seeds(&mut out, "seeds", &sweep.seeds, false);
    if let Some(evaluation) = &sweep.evaluation {
        check_evaluation(&mut out, evaluation);
    }
    if let Some(executor) = &sweep.executor {
        check_executor(&mut out, executor);
    }
    if let Some(groups) = &sweep.groups {
        let mut seen: Vec<&Sp<String>> = Vec::new();
        for (index, group) in groups.value.iter().enumerate() {
            check_group(&mut out, index, group);
            if let Some(first) = seen.iter().find(|n| n.value == group.name.value) {
                out.push(
                    Diagnostic::new(
                        "sweep::duplicate_group",
                        group.name.span,
                        format!("two groups are named `{}`", group.name.value),
                    )
                    .label("used again here")
                    .related(first.span, "first used here")
                    .help("give each group its own name"),
                );
            } else {
                seen.push(&group.name);
            }
        }
    }
    out
}

fn check_group(out: &mut Vec<Diagnostic>, index: usize, group: &GroupSpec) {
    if group.name.value == DEFAULT_GROUP {
        out.push(
            Diagnostic::new(
                "sweep::reserved_group_name",
                group.name.span,
                "`default` is the top-level grid's group and cannot name another",
            )
            .label("reserved name")
            .help("give the group another name, e.g. `paper_protocol`"),
        );
    } else {
        check_name(out, "the group name", &group.name);
    }
    let at = |key: &str| format!("groups[{index}].{key}");
    if let Some(tasks) = &group.tasks {
        check_tasks(out, &at("tasks"), tasks, true);
    }
    if let Some(variants) = &group.variants {
        check_variants(out, &at("variants"), variants, true);
    }
    if let Some(seeds) = &group.seeds {
        check_seeds(out, &at("seeds"), seeds, true);
    }
    if let Some(workspace) = group.training.as_ref().and_then(|t| t.workspace.as_ref()) {
        let (min, max) = (workspace.min.value, workspace.max.value);
        if (0..3).any(|i| !(min[i].is_finite() && max[i].is_finite() && min[i] < max[i])) {
            out.push(
                Diagnostic::new(
                    "sweep::range_inverted",
                    workspace.max.span,
                    format!(
                        "`{}.max` {max:?} is not above `min` {min:?} on every axis",
                        at("training.workspace")
                    ),
                )
                .label("not above min")
                .related(workspace.min.span, "min"),
            );
        }
    }
    if let Some(stopping) = group.training.as_ref().and_then(|t| t.stopping.as_ref()) {
        check_stopping(out, &at("training.stopping"), stopping);
    }
}

/// Names are identifiers: they end up in run directories and result records.
fn check_name(out: &mut Vec<Diagnostic>, what: &str, name: &Sp<String>) {
    let text = &name.value;
    let valid = !text.is_empty()
        && text.len() <= 64
        && text
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        && text.chars().next().is_some_and(|c| c.is_ascii_lowercase());
    if !valid {
        out.push(
            Diagnostic::new(
                "sweep::invalid_name",
                name.span,
                format!("{what} `{text}` is not a valid name"),
            )
            .label("not an identifier")
            .help("use lowercase letters, digits and `_`, starting with a letter (at most 64 characters), e.g. `real2sim`"),
        );
    }
}

fn inherit_hint(in_group: bool, key: &str) -> String {
    if in_group {
        format!(", or leave the key out to use the top-level `{key}`")
    } else {
        String::new()
    }
}

fn empty_list(path: &str, span: Span, label: &str, help: String) -> Diagnostic {
    Diagnostic::new("sweep::empty_list", span, format!("`{path}` is empty"))
        .label(label)
        .help(help)
}

fn check_tasks(out: &mut Vec<Diagnostic>, path: &str, tasks: &Sp<Vec<Sp<String>>>, in_group: bool) {
    if tasks.value.is_empty() {
        out.push(empty_list(
            path,
            tasks.span,
            "no task",
            format!(
                "name at least one task file or glob, e.g. `[../tasks/slide_bowl.yaml]`{}",
                inherit_hint(in_group, "tasks")
            ),
        ));
    }
}

fn check_variants(
    out: &mut Vec<Diagnostic>,
    path: &str,
    variants: &Sp<Vec<Sp<String>>>,
    in_group: bool,
) {
    if variants.value.is_empty() {
        out.push(empty_list(
            path,
            variants.span,
            "no variant",
            format!(
                "name at least one plan variant, e.g. `[zerobot]`{}",
                inherit_hint(in_group, "variants")
            ),
        ));
    }
    check_unique(
        out,
        "sweep::duplicate_variant",
        variants.value.iter().map(|v| (v.value.as_str(), v.span)),
        |variant| format!("variant `{variant}` is listed twice in `{path}`"),
        "list each variant once",
    );
}

fn check_seeds(out: &mut Vec<Diagnostic>, path: &str, seeds: &Sp<SeedsSpec>, in_group: bool) {
    let SeedsSpec::List(list) = &seeds.value else {
        return;
    };
    if list.is_empty() {
        out.push(empty_list(
            path,
            seeds.span,
            "no seed",
            format!(
                "give at least one seed, e.g. `[0, 1, 2]`, or a count such as `3`{}",
                inherit_hint(in_group, "seeds")
            ),
        ));
    }
    check_unique(
        out,
        "sweep::duplicate_seed",
        list.iter().map(|s| (s.value, s.span)),
        |seed| format!("seed {seed} is listed twice in `{path}`"),
        "list each seed once; a seed makes the same run again",
    );
}

fn check_evaluation(out: &mut Vec<Diagnostic>, evaluation: &EvaluationSpec) {
    let Some(on) = &evaluation.on else {
        return;
    };
    if on.value.is_empty() {
        out.push(empty_list(
            "evaluation.on",
            on.span,
            "nothing to evaluate on",
            "write `[trained]`, `[transfer]` or both, or leave the key out for both".to_owned(),
        ));
    }
    check_unique(
        out,
        "sweep::duplicate_evaluation",
        on.value.iter().map(|w| (w.value.as_str(), w.span)),
        |world| format!("`{world}` is listed twice in `evaluation.on`"),
        "list each evaluation once",
    );
}

/// Slurm's keys with a local executor are a mistake the user should hear about.
fn check_executor(out: &mut Vec<Diagnostic>, executor: &ExecutorSpec) {
    let kind = executor
        .kind
        .as_ref()
        .map_or(ExecutorKind::Local, |k| k.value);
    if kind == ExecutorKind::Slurm {
        return;
    }
    let spans = [
        ("partition", executor.partition.as_ref().map(|v| v.span)),
        ("account", executor.account.as_ref().map(|v| v.span)),
        (
            "time_per_run_min",
            executor.time_per_run_min.as_ref().map(|v| v.span),
        ),
        (
            "sbatch_options",
            executor.sbatch_options.as_ref().map(|v| v.span),
        ),
    ];
    for (key, span) in spans {
        if let Some(span) = span {
            let mut diagnostic = Diagnostic::new(
                "sweep::slurm_option_unused",
                span,
                format!("`executor.{key}` applies to `kind: slurm` only"),
            )
            .label("not used by the local executor")
            .help("write `kind: slurm` in `executor`, or remove the key");
            if let Some(kind) = &executor.kind {
                diagnostic = diagnostic.related(kind.span, "the executor");
            }
            out.push(diagnostic);
        }
    }
}

fn check_stopping(out: &mut Vec<Diagnostic>, path: &str, stopping: &StoppingSpec) {
    let rule = stopping.rule.value;
    for (key, value, rules) in [
        ("envs", &stopping.envs, "`rule: checkpoint_eval` only"),
        (
            "episodes",
            &stopping.episodes,
            "`rule: checkpoint_eval` and `rule: confirmed` only",
        ),
    ] {
        let used = match key {
            "envs" => rule == StoppingRule::CheckpointEval,
            _ => rule != StoppingRule::GreedyWindow,
        };
        if let (Some(value), false) = (value, used) {
            out.push(
                Diagnostic::new(
                    "sweep::stopping_option_unused",
                    value.span,
                    format!(
                        "`{path}.{key}` applies to {rules}, not to `rule: {}`",
                        rule.as_str()
                    ),
                )
                .label("not used by this rule")
                .related(stopping.rule.span, "the rule")
                .help(format!(
                    "remove `{key}`, or write `rule: checkpoint_eval` to evaluate each checkpoint"
                )),
            );
        }
    }
}

/// Reports every entry whose key was listed before, pointing at both places.
fn check_unique<K: PartialEq + Copy>(
    out: &mut Vec<Diagnostic>,
    code: &'static str,
    entries: impl IntoIterator<Item = (K, Span)>,
    message: impl Fn(K) -> String,
    help: &str,
) {
    let mut seen: Vec<(K, Span)> = Vec::new();
    for (key, span) in entries {
        if let Some((_, first)) = seen.iter().find(|(k, _)| *k == key) {
            out.push(
                Diagnostic::new(code, span, message(key))
                    .label("listed again")
                    .related(*first, "first listed here")
                    .help(help),
            );
        } else {
            seen.push((key, span));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const VALID: &str = "version: 1
sweep: real2sim
tasks: [../tasks/slide_bowl.yaml, \"../tasks/*.yaml\"]
variants: [zerobot, zb_noprior]
seeds: 3
time_limit_s: 400
evaluation:
  envs: 64
  on: [transfer]
  tracking_noise: {position_m: 0.005}
executor: {jobs: 2}
groups:
  - name: paper_protocol
    seeds: [7, 11]
    training:
      contact_every: episode
      stopping: {rule: checkpoint_eval, envs: 128}
  - name: recontact
    training: {contact_every: 5, stopping: {rule: greedy_window}}
";

    fn codes(source: &str) -> Vec<&'static str> {
        match load_sweep(source) {
            Ok(_) => Vec::new(),
            Err(problems) => problems.iter().map(|d| d.code).collect(),
        }
    }

    #[test]
    fn a_full_sweep_loads_with_every_value() {
        let sweep = load_sweep(VALID).expect("valid sweep");
        assert_eq!(sweep.sweep.value, "real2sim");
        let tasks: Vec<&str> = sweep.tasks.value.iter().map(|t| t.value.as_str()).collect();
        assert_eq!(tasks, ["../tasks/slide_bowl.yaml", "../tasks/*.yaml"]);
        assert_eq!(sweep.seeds.value.seeds(), [0, 1, 2]);
        assert_eq!(sweep.time_limit_s.as_ref().map(|t| t.value), Some(400.0));
        let evaluation = sweep.evaluation.as_ref().expect("evaluation");
        assert_eq!(evaluation.envs.as_ref().map(|e| e.value), Some(64));
        assert_eq!(
            evaluation.on.as_ref().map(|on| on.value[0].value),
            Some(EvaluationWorld::Transfer)
        );
        let groups = &sweep.groups.as_ref().expect("groups").value;
        assert_eq!(
            groups[0].seeds.as_ref().map(|s| s.value.seeds()),
            Some(vec![7, 11])
        );
        let training = groups[0].training.as_ref().expect("training");
        assert_eq!(
            training.contact_every.as_ref().map(|c| c.value),
            Some(ContactEverySpec::Episode)
        );
        let stopping = training.stopping.as_ref().expect("stopping");
        assert_eq!(stopping.rule.value, StoppingRule::CheckpointEval);
        assert_eq!(stopping.envs.as_ref().map(|e| e.value), Some(128));
        let training = groups[1].training.as_ref().expect("training");
        assert_eq!(
            training.contact_every.as_ref().map(|c| c.value),
            Some(ContactEverySpec::Steps(5))
        );
    }

    #[test]
    fn spans_point_at_entries_and_group_names() {
        let sweep = load_sweep(VALID).expect("valid sweep");
        let at = |span: Span| &VALID[span.offset..span.offset + span.len];
        assert_eq!(at(sweep.tasks.value[0].span), "../tasks/slide_bowl.yaml");
        assert_eq!(at(sweep.variants.value[1].span), "zb_noprior");
        let groups = &sweep.groups.as_ref().expect("groups").value;
        assert_eq!(at(groups[1].name.span), "recontact");
        let SeedsSpec::List(seeds) = &groups[0].seeds.as_ref().expect("seeds").value else {
            panic!("a list of seeds");
        };
        assert_eq!(at(seeds[1].span), "11");
    }

    #[test]
    fn every_structural_problem_is_reported_at_once() {
        let source = "version: 1\nsweep: s\ntasks: x\nvariants: [zerobot]\nseeds: 0\nextra: 1\n";
        assert_eq!(
            codes(source),
            [
                "spec::wrong_type",
                "spec::out_of_range",
                "spec::unknown_field"
            ]
        );
    }

    #[test]
    fn meaning_problems_are_reported_at_once() {
        let source = "version: 2
sweep: Real2Sim
tasks: []
variants: [zerobot, zerobot]
seeds: [0, 1, 0]
evaluation: {on: [trained, trained]}
groups:
  - name: default
  - name: a
    training: {stopping: {rule: greedy_window, episodes: 5}}
  - name: a
";
        assert_eq!(
            codes(source),
            [
                "sweep::unsupported_version",
                "sweep::invalid_name",
                "sweep::empty_list",
                "sweep::duplicate_variant",
                "sweep::duplicate_seed",
                "sweep::duplicate_evaluation",
                "sweep::reserved_group_name",
                "sweep::stopping_option_unused",
                "sweep::duplicate_group",
            ]
        );
    }

    #[test]
    fn root_problems_name_the_sweep_file() {
        let problems = load_sweep("version: 1\n").expect_err("incomplete");
        assert!(
            problems
                .iter()
                .all(|d| d.message.starts_with("the sweep file is missing")),
            "{problems:?}"
        );
        let problems = load_sweep("- 1\n").expect_err("not a mapping");
        assert!(
            problems[0].message.contains("the sweep file"),
            "{problems:?}"
        );
        assert_eq!(codes(""), ["spec::empty_file"]);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 1000, ..Default::default() })]

        #[test]
        fn arbitrary_text_never_panics(text in "[a-z0-9_:\\[\\]{}&*!|>'\", \n-]{0,300}") {
            let _ = load_sweep(&text);
            let _ = is_sweep_source(&text);
        }

        #[test]
        fn broken_variants_of_a_valid_sweep_never_panic(cut in 0..VALID.len(), byte in 0u8..128) {
            let mut bytes = VALID.as_bytes().to_vec();
            bytes[cut] = byte;
            if let Ok(text) = decode_sweep_text(&bytes) {
                let _ = load_sweep(text);
            }
        }
    }

    #[test]
    fn sweep_files_are_told_from_task_files() {
        assert!(is_sweep_source(VALID));
        assert!(!is_sweep_source("version: 1\nname: slide_bowl\n"));
        assert!(!is_sweep_source("[unclosed"));
        assert!(!is_sweep_source("- sweep: x\n"));
    }

    #[test]
    fn contact_every_takes_episode_or_a_positive_count() {
        let with = |value: &str| {
            format!(
                "version: 1\nsweep: s\ntasks: [a.yaml]\nvariants: [zerobot]\nseeds: 1\ngroups:\n  - name: g\n    training: {{contact_every: {value}}}\n"
            )
        };
        assert!(codes(&with("episode")).is_empty());
        assert!(codes(&with("3")).is_empty());
        assert_eq!(codes(&with("0")), ["spec::out_of_range"]);
        assert_eq!(codes(&with("sometimes")), ["spec::unknown_variant"]);
        assert_eq!(codes(&with("2.5")), ["spec::wrong_type"]);
    }
}
