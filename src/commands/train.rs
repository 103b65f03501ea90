//! `zerobot train` and `zerobot eval`: PPO with the contact action space into a run directory,
//! and the paper's evaluation of a run.
//!
//! A run directory holds `run.json` (task, variant, seed, git revision, where the plan and its
//! assets are), `plan.json` (the plan it ran), `metrics.csv`, `checkpoint/` and, at the end,
//! `eval.json`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use serde::{Deserialize, Serialize};
use zerobot_compiler::Plan;
use zerobot_compiler::plan::Algorithm;
use zerobot_compiler::plan::ObjectMesh;
use zerobot_runtime::EnvConfig;
use zerobot_runtime::env::EnvContext;
use zerobot_runtime::learn::cem::{evaluate_sequence_observed, load_cem_state};
use zerobot_runtime::learn::episodes::{Learner, Sampling, Unobserved, episode_horizon};
use zerobot_runtime::learn::eval::{EvalHooks, EvalResult, Outcome, evaluate_observed};
use zerobot_runtime::learn::net::ActorCritic;
use zerobot_runtime::learn::train::{
    AnyTrainer, CONFIRM_EPISODES, EpisodeEnd, Stopping, TrainError, TrainOptions, TrainState,
    load_policy, write_atomic,
};
use zerobot_runtime::transfer::{Judge, Perception, TrackingNoise};

use zerobot_runtime::memory::Workload;

use crate::cli::PathFlags;
use crate::commands::{EnvsFrom, check_memory, envs_flag, prepare_with};
use crate::progress::{CountProgress, Mode};

#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// The task file (not with --resume).
    #[arg(required_unless_present = "resume", conflicts_with = "resume")]
    pub task: Option<PathBuf>,
    /// The plan variant to train.
    #[arg(long, default_value = "zerobot")]
    pub variant: String,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The run directory. Default: runs/<task>-<variant>-s<seed>.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Wall-clock budget in seconds. Default: the task's `training.time_limit_s` (400).
    #[arg(long, value_parser = positive_seconds, allow_hyphen_values = true)]
    pub time_limit: Option<f64>,
    /// Continue the run in RUN_DIR from its last checkpoint.
    #[arg(long, value_name = "RUN_DIR")]
    pub resume: Option<PathBuf>,
    /// Parallel envs instead of the task's `training.envs` (1 to 65536, and what fits in
    /// memory).
    #[arg(long, value_parser = crate::commands::envs_flag)]
    pub envs: Option<usize>,
    /// Stop after this many PPO iterations.
    #[arg(long)]
    pub max_iterations: Option<u64>,
    /// Episodes per env of the final evaluation (0: none). The default, with --eval-envs, is
    /// the paper's protocol: 256 envs × 10 episodes, success judged at the episode's end.
    #[arg(long, default_value_t = 10)]
    pub eval_episodes: usize,
    /// Envs of the final evaluation.
    #[arg(long, default_value_t = 256, value_parser = crate::commands::envs_flag)]
    pub eval_envs: usize,
    /// When training stops, besides the time limit: `confirmed` (the greedy window of the last
    /// 128 episodes passes the threshold, then --confirm-episodes fresh episodes judged at their
    /// end pass it too), `greedy-window` (the window alone: stops on a noisy high) or
    /// `checkpoint-eval` (the paper's: every 10th iteration evaluated on 256 envs × 10
    /// episodes, not counted in the wall clock). A resumed run keeps its own rule.
    #[arg(long, value_enum, default_value_t = StoppingArg::Confirmed)]
    pub stopping: StoppingArg,
    /// Episodes of the confirmation (`--stopping confirmed`), at most: it is sequential and
    /// stops from 128 episodes on once its 3-sigma Wilson interval lies wholly above or below
    /// the threshold.
    #[arg(long, default_value_t = CONFIRM_EPISODES, value_parser = episodes_flag)]
    pub confirm_episodes: usize,
    /// Where the plan and its assets are built. Default: build/<task name>.
    #[arg(long)]
    pub build_dir: Option<PathBuf>,
    /// When a training episode ends: always at the horizon with success judged at its last step
    /// (`horizon`, the default: the policy learns to stay in the goal, where every evaluation
    /// judges it), the same followed by the evaluations' 0.5 s settle before the last step's
    /// reward and success (`settled`: training judges exactly as the evaluations do), or at the
    /// first step in the goal (`success`: the policy learns to get there).
    #[arg(long, value_enum, default_value_t = EpisodeEndArg::of(EpisodeEnd::default()))]
    pub episode_end: EpisodeEndArg,
    /// No progress display (by default a live bar on a terminal, a line every 5 s in a log).
    #[arg(long, short)]
    pub quiet: bool,
    /// Skip the real2sim stage: only an articulated scene built from its URDF's meshes
    /// (`articulation.geometry: urdf`) trains then.
    #[arg(long, conflicts_with = "resume")]
    pub no_assets: bool,
    #[command(flatten)]
    pub path_flags: PathFlags,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum StoppingArg {
    Confirmed,
    GreedyWindow,
    CheckpointEval,
}

impl TrainArgs {
    /// The stopping rule the flags ask for.
    pub fn stopping_rule(&self) -> Stopping {
        match self.stopping {
            StoppingArg::Confirmed => Stopping::Confirmed {
                episodes: self.confirm_episodes,
            },
            StoppingArg::GreedyWindow => Stopping::GreedyWindow,
            StoppingArg::CheckpointEval => Stopping::CheckpointEval {
                envs: CHECKPOINT_EVAL_ENVS,
                episodes: CHECKPOINT_EVAL_EPISODES,
            },
        }
    }
}

/// `--stopping checkpoint-eval`: the paper's checkpoint evaluation, 256 envs × 10 episodes.
pub const CHECKPOINT_EVAL_ENVS: usize = 256;
pub const CHECKPOINT_EVAL_EPISODES: usize = 10;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum EpisodeEndArg {
    Success,
    Horizon,
    /// At the horizon, judged after the evaluations' 0.5 s settle.
    Settled,
}

impl EpisodeEndArg {
    /// The flag for the runtime's rule (its default is the flag's default).
    const fn of(end: EpisodeEnd) -> EpisodeEndArg {
        match end {
            EpisodeEnd::AtSuccess => EpisodeEndArg::Success,
            EpisodeEnd::AtHorizon => EpisodeEndArg::Horizon,
            EpisodeEnd::AtHorizonSettled => EpisodeEndArg::Settled,
        }
    }

    fn episode_end(self) -> EpisodeEnd {
        match self {
            EpisodeEndArg::Success => EpisodeEnd::AtSuccess,
            EpisodeEndArg::Horizon => EpisodeEnd::AtHorizon,
            EpisodeEndArg::Settled => EpisodeEnd::AtHorizonSettled,
        }
    }
}

/// `--time-limit`: a finite number of seconds above zero (a NaN budget would be written into
/// `run.json` as null and break the run directory).
fn positive_seconds(text: &str) -> Result<f64, String> {
    let seconds: f64 = text
        .parse()
        .map_err(|_| format!("`{text}` is not a number of seconds"))?;
    if seconds.is_finite() && seconds > 0.0 {
        Ok(seconds)
    } else {
        Err(format!(
            "the time limit must be a finite number of seconds above 0, not {text}"
        ))
    }
}

/// The most episodes per env one evaluation runs.
pub const MAX_EPISODES: usize = 100_000;

fn episodes_flag(text: &str) -> Result<usize, String> {
    crate::commands::count_flag(text, MAX_EPISODES)
}

/// When `zerobot eval` judges an episode's success.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SuccessAt {
    /// When the episode ends: after the policy's last action and a 0.5 s settle (the paper's
    /// rule; a can rolling through the goal and back down fails).
    End,
    /// At any step: the episode ends at the first step in the goal (training's rule).
    AnyStep,
}

#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// A run directory written by `zerobot train`.
    pub run_dir: PathBuf,
    /// Parallel envs (1 to 65536, and what fits in memory).
    #[arg(long, default_value_t = 256, value_parser = envs_flag)]
    pub envs: usize,
    /// Episodes per env (1 to 100000).
    #[arg(long, default_value_t = 10, value_parser = episodes_flag)]
    pub episodes: usize,
    /// Evaluate on the real-object stand-in instead of the world the policy trained in: the
    /// physics of the task's reference mesh at its fitted pose; the policy perceives it through
    /// the mesh it trained on, at the pose a tracker would report (contacts sampled on that
    /// mesh, executed on the real one).
    #[arg(long)]
    pub transfer: bool,
    /// The tracker's noise in the transfer evaluation, `POSITION_M,ROTATION_DEG` (standard
    /// deviations, drawn every control step). Default: none.
    #[arg(long, value_parser = tracking_noise, requires = "transfer")]
    pub tracking_noise: Option<TrackingNoise>,
    #[arg(long, value_enum, default_value_t = SuccessAt::End)]
    pub success_at: SuccessAt,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Also write where every episode ended against its goal to this CSV file (one row per
    /// episode: success, the final position error and its part along the goal's direction,
    /// negative short of the goal, the rotation error, the joint's value), and print how the
    /// failures ended.
    #[arg(long, value_name = "FILE.csv")]
    pub outcomes: Option<PathBuf>,
    /// Also write a video of the first episodes into this directory (`eval.gif`, or
    /// `eval-transfer.gif` with --transfer): the first --video-envs envs of the first round,
    /// tiled, as `zerobot render --rollout` draws them.
    #[arg(long, value_name = "DIR")]
    pub video: Option<PathBuf>,
    /// No progress on stderr.
    #[arg(long, short)]
    pub quiet: bool,
    /// Envs shown in the --video (1 to 16).
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u16).range(1..=16), requires = "video")]
    pub video_envs: u16,
    /// A diagnostic, not the paper's protocol: draw these parts of the policy as training does
    /// instead of taking them greedily (argmax contacts, mean actions) — `contacts` from the
    /// plan's p = (1−K)·softmax(V/T) + K/N after the warm-up, `actions` from the policy's
    /// Gaussian, or `both` (the training's own behaviour). Seeded like the greedy evaluation.
    #[arg(long, value_enum)]
    pub sample: Option<SampleParts>,
}

/// The parts of the policy `zerobot eval --sample` draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SampleParts {
    Contacts,
    Actions,
    Both,
}

impl SampleParts {
    fn sampling(parts: Option<SampleParts>) -> Sampling {
        match parts {
            None => Sampling::GREEDY,
            Some(SampleParts::Contacts) => Sampling {
                contacts: true,
                actions: false,
            },
            Some(SampleParts::Actions) => Sampling {
                contacts: false,
                actions: true,
            },
            Some(SampleParts::Both) => Sampling::TRAINING,
        }
    }
}

fn tracking_noise(text: &str) -> Result<TrackingNoise, String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let parse = |t: &str| t.parse::<f64>().ok().filter(|v| v.is_finite() && *v >= 0.0);
    match parts.as_slice() {
        [p, r] => match (parse(p), parse(r)) {
            (Some(p), Some(r)) => Ok(TrackingNoise {
                position_m: p as f32,
                rotation_rad: r.to_radians() as f32,
            }),
            _ => Err(format!(
                "`{text}`: both values must be finite numbers ≥ 0 (metres, degrees)"
            )),
        },
        _ => Err(format!(
            "`{text}` is not POSITION_M,ROTATION_DEG (for example 0.005,2)"
        )),
    }
}

/// Which world an evaluation runs in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EvalWorld {
    /// The world the policy trained in.
    Trained,
    /// The real-object stand-in, perceived through the trained mesh.
    Transfer(TrackingNoise),
}

/// An evaluation of a run: where, how many episodes, which success rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvalSpec {
    pub envs: usize,
    pub episodes: usize,
    /// [`Sampling::GREEDY`] everywhere but `zerobot eval --sample`.
    pub sampling: Sampling,
    pub world: EvalWorld,
    pub success_at: SuccessAt,
    pub seed: u64,
}

/// `run.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct RunInfo {
    pub(crate) task: String,
    pub(crate) variant: String,
    pub(crate) seed: u64,
    pub(crate) git_revision: String,
    /// The directory of the plan the run was built from (its assets are there).
    pub(crate) plan_dir: PathBuf,
    pub(crate) time_limit_s: f64,
    pub(crate) envs: Option<usize>,
    /// `horizon` when training episodes always run to the horizon (`--episode-end horizon`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub(crate) to_horizon: bool,
    /// With `to_horizon`: the last step settles before it is judged (`--episode-end settled`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub(crate) settle: bool,
    /// The stopping rule; absent in runs of a zerobot from before the confirmed rule, which
    /// stopped on the greedy window.
    #[serde(default = "greedy_window")]
    pub(crate) stopping: Stopping,
    /// The machine the run trained on ([`machine`]); `A then B` when it was resumed on another.
    /// Absent in runs started before the field.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) machine: Option<String>,
}

impl RunInfo {
    /// Notes that the run goes on on this machine: `machine` becomes `A then B` when this one,
    /// B, is not the one it last ran on. Whether it changed (then `run.json` is to be rewritten).
    pub(crate) fn note_machine(&mut self) -> bool {
        let Some(recorded) = &self.machine else {
            return false;
        };
        let here = machine();
        let last = recorded.rsplit(" then ").next().unwrap_or(recorded);
        if last == here {
            return false;
        }
        self.machine = Some(format!("{recorded} then {here}"));
        true
    }
}

/// This machine as run records name it: the CPU model (`/proc/cpuinfo`'s first `model name`,
/// else the architecture) and the cores this process may use, e.g. `AMD EPYC, 2 cores`. Runs'
/// wall-clock times are comparable only on the same machine; the sweep report says when its runs
/// come from several.
pub(crate) fn machine() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .filter(|l| l.starts_with("model name"))
                .find_map(|l| l.split_once(':').map(|(_, v)| v.trim().to_string()))
        })
        .filter(|m| !m.is_empty())
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{model}, {cores} core{}", if cores == 1 { "" } else { "s" })
}

fn greedy_window() -> Stopping {
    Stopping::GreedyWindow
}

/// The git revision of the code that runs: the one the binary was built from (`build.rs`), or,
/// for a build outside a git checkout, `git rev-parse HEAD` where it runs.
pub(crate) fn git_revision() -> String {
    if let Some(built) = option_env!("ZEROBOT_BUILD_REVISION").filter(|r| !r.is_empty()) {
        return built.to_string();
    }
    std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

fn fail(message: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {message}");
    ExitCode::FAILURE
}

pub(crate) fn read_run(run_dir: &Path) -> Result<(RunInfo, Plan), String> {
    let info_path = run_dir.join("run.json");
    let text = std::fs::read_to_string(&info_path)
        .map_err(|e| format!("{}: {e} (is this a run directory?)", info_path.display()))?;
    let info: RunInfo =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", info_path.display()))?;
    let plan =
        zerobot_compiler::plan::read_plan(&run_dir.join("plan.json")).map_err(|e| e.to_string())?;
    Ok((info, plan))
}

pub fn train(args: &TrainArgs) -> ExitCode {
    let (info, plan, run_dir, resume) = if let Some(run_dir) = &args.resume {
        match read_run(run_dir) {
            Ok((mut info, plan)) => {
                if let Some(limit) = args.time_limit {
                    info.time_limit_s = limit;
                }
                if info.note_machine() {
                    let json = serde_json::to_string_pretty(&info).unwrap_or_default() + "\n";
                    if let Err(e) = write_atomic(&run_dir.join("run.json"), json.as_bytes()) {
                        return fail(e);
                    }
                }
                (info, plan, run_dir.clone(), true)
            }
            Err(message) => return fail(message),
        }
    } else {
        let Some(task) = &args.task else {
            return fail("give a task file or --resume RUN_DIR");
        };
        let prepared = match prepare_with(
            task,
            args.build_dir.as_deref(),
            &args.variant,
            !args.no_assets,
            &args.path_flags,
        ) {
            Ok(p) => p,
            Err(code) => return code,
        };
        if let Err(code) = check_train_memory(&prepared.config, args.envs, None, Some(task)) {
            return code;
        }
        let name = prepared.plan.task.name.clone();
        let run_dir = args.output.clone().unwrap_or_else(|| {
            PathBuf::from("runs").join(format!("{name}-{}-s{}", args.variant, args.seed))
        });
        if run_dir.join("checkpoint").exists() {
            return fail(format!(
                "{} already holds a run; continue it with `zerobot train --resume {}` or choose another -o",
                run_dir.display(),
                run_dir.display()
            ));
        }
        if let Err(e) = std::fs::create_dir_all(&run_dir) {
            return fail(format!("cannot create {}: {e}", run_dir.display()));
        }
        let plan_dir = std::fs::canonicalize(&prepared.plan_dir).unwrap_or(prepared.plan_dir);
        let info = RunInfo {
            task: task.display().to_string(),
            variant: args.variant.clone(),
            seed: args.seed,
            git_revision: git_revision(),
            plan_dir,
            time_limit_s: args
                .time_limit
                .unwrap_or(prepared.config.train.time_limit_s),
            envs: args.envs,
            to_horizon: args.episode_end.episode_end().to_horizon(),
            settle: args.episode_end.episode_end().settles(),
            stopping: args.stopping_rule(),
            machine: Some(machine()),
        };
        let plan_json = zerobot_compiler::plan_json(&prepared.plan);
        let info_json = serde_json::to_string_pretty(&info).unwrap_or_default() + "\n";
        for (name, bytes) in [
            ("plan.json", plan_json.as_bytes()),
            ("run.json", info_json.as_bytes()),
        ] {
            if let Err(e) = write_atomic(&run_dir.join(name), bytes) {
                return fail(e);
            }
        }
        (info, prepared.plan, run_dir, false)
    };
    let config = match run_env_config(&plan, &info) {
        Ok(c) => c,
        Err(e) => return fail(e),
    };
    if resume && let Err(code) = check_train_memory(&config, args.envs, info.envs, None) {
        return code;
    }
    let progress =
        crate::progress::TrainProgress::new(crate::progress::Mode::for_stderr(args.quiet));
    let options = TrainOptions {
        seed: info.seed,
        time_limit_s: info.time_limit_s,
        max_iterations: args.max_iterations,
        envs: args.envs.or(info.envs),
        threads: None,
        progress: progress.sink(),
        stopping: info.stopping,
        episode_end: EpisodeEnd::of(info.to_horizon, info.settle),
    };
    let made = AnyTrainer::start(&config, &info.variant, &run_dir, &options, resume);
    let mut trainer = match made {
        Ok(t) => t,
        Err(e) => return fail(e),
    };
    eprintln!(
        "training {} ({}), seed {}, {} envs, {} s budget, stopping: {} → {}",
        plan.task.name,
        info.variant,
        info.seed,
        trainer.num_envs(),
        info.time_limit_s,
        stopping_text(info.stopping),
        run_dir.display()
    );
    let outcome = trainer.run(&options);
    progress.finish();
    let outcome = match outcome {
        Ok(o) => o,
        Err(e) => return fail(e),
    };
    println!(
        "{}: {} after {} iterations, {} env steps, {:.1} s ({}; threshold {:.0}%)",
        plan.task.name,
        if outcome.reached_threshold {
            "reached the success threshold"
        } else {
            "stopped at the time limit or the iteration limit"
        },
        outcome.iterations,
        outcome.env_steps,
        outcome.wall_s,
        outcome_rates(&outcome),
        config.train.success_threshold * 100.0
    );
    if args.eval_episodes > 0 {
        let spec = EvalSpec {
            envs: args.eval_envs,
            episodes: args.eval_episodes,
            sampling: Sampling::GREEDY,
            world: EvalWorld::Trained,
            success_at: SuccessAt::End,
            seed: 0,
        };
        let result = match evaluate_run(&run_dir, &spec) {
            Ok(r) => r,
            Err(e) => return fail(e),
        };
        let record = EvalRecord {
            result: &result,
            envs: args.eval_envs,
            episodes_per_env: args.eval_episodes,
            success_at: "end",
            training: TrainingRecord {
                stopping: outcome.stopping,
                reached_threshold: outcome.reached_threshold,
                stopping_success_rate: outcome.success_rate,
                iterations: outcome.iterations,
                wall_s: outcome.wall_s,
            },
        };
        let text = serde_json::to_string_pretty(&record).unwrap_or_default() + "\n";
        if let Err(e) = write_atomic(&run_dir.join("eval.json"), text.as_bytes()) {
            return fail(e);
        }
        println!("{}", eval_line(&result));
    }
    ExitCode::SUCCESS
}

/// `eval.json`: the final evaluation, its protocol, and how the training it judges stopped.
#[derive(Serialize)]
struct EvalRecord<'a> {
    #[serde(flatten)]
    result: &'a EvalResult,
    envs: usize,
    episodes_per_env: usize,
    /// When success is judged: at the episode's end (the paper's rule).
    success_at: &'static str,
    training: TrainingRecord,
}

#[derive(Serialize)]
struct TrainingRecord {
    stopping: Stopping,
    reached_threshold: bool,
    /// The stopping rule's success rate when training ended.
    stopping_success_rate: f64,
    iterations: u64,
    wall_s: f64,
}

/// What the stopping rule last read, in words: the greedy window's rate, and the last
/// confirmation's or checkpoint evaluation's.
fn outcome_rates(outcome: &zerobot_runtime::learn::train::TrainOutcome) -> String {
    let percent = |r: f64| format!("{:.1}%", r * 100.0);
    let window = outcome
        .window_success_rate
        .map_or("no evaluation yet".to_owned(), |r| {
            format!("greedy window {}", percent(r))
        });
    match outcome.stopping {
        Stopping::GreedyWindow => window,
        Stopping::Confirmed { .. } => {
            match (outcome.stop.confirmed, outcome.stop.confirmed_episodes) {
                (Some(rate), Some(episodes)) => format!(
                    "{window}, last confirmation {} of {episodes} episodes judged at their end",
                    percent(rate)
                ),
                _ => format!("{window}, no confirmation (the window never passed)"),
            }
        }
        Stopping::CheckpointEval { .. } => outcome
            .stop
            .checkpoint_eval
            .map_or("no checkpoint evaluation yet".to_owned(), |r| {
                format!("last checkpoint evaluation {}", percent(r))
            }),
    }
}

/// The stopping rule in words, for the log.
fn stopping_text(stopping: Stopping) -> String {
    match stopping {
        Stopping::GreedyWindow => "the greedy window of 128 episodes".to_owned(),
        Stopping::Confirmed { episodes } => {
            format!("the greedy window, confirmed on {episodes} fresh episodes")
        }
        Stopping::CheckpointEval { envs, episodes } => {
            format!("checkpoint evaluation on {envs} envs × {episodes} episodes")
        }
    }
}

/// The memory check of a training run of `config` with `--envs` `flag`, else the run's own
/// `stored` count, else the plan's; refused at `training.envs` of `task` when the count is the
/// task file's.
fn check_train_memory(
    config: &EnvConfig,
    flag: Option<usize>,
    stored: Option<usize>,
    task: Option<&Path>,
) -> Result<(), ExitCode> {
    let envs = flag.or(stored).unwrap_or(config.train.envs as usize);
    let from = match (flag, task) {
        (Some(_), _) => EnvsFrom::Flag("--envs"),
        (None, Some(task)) => EnvsFrom::Task(task),
        (None, None) => EnvsFrom::Other,
    };
    check_memory(config, envs, Workload::Train, from)
}

fn eval_line(r: &EvalResult) -> String {
    format!(
        "evaluation: success {:.1}% (95% CI {:.1}–{:.1}%) over {} episodes, mean return {:.3}",
        r.success_rate * 100.0,
        r.ci95_low * 100.0,
        r.ci95_high * 100.0,
        r.episodes,
        r.mean_return
    ) + &if r.contacts_refused > 0 {
        format!(
            "; {} of {} chosen contacts refused (the teleport would have touched the object)",
            r.contacts_refused, r.contacts_chosen
        )
    } else {
        String::new()
    }
}

/// The envs of a run's variant, from the plan it ran and the assets in its build directory; when
/// those are gone (a cleaned `build/`), says how to build them again.
pub(crate) fn run_env_config(plan: &Plan, info: &RunInfo) -> Result<EnvConfig, String> {
    let config =
        EnvConfig::from_plan(plan, &info.plan_dir, &info.variant).map_err(|e| e.to_string())?;
    check_assets(&config, info)?;
    Ok(config)
}

fn check_assets(config: &EnvConfig, info: &RunInfo) -> Result<(), String> {
    let Some(assets) = &config.sim.object.assets else {
        return Ok(());
    };
    for file in [&assets.mesh, &assets.hulls] {
        let path = config.plan_dir.join(file);
        if !path.is_file() {
            return Err(format!(
                "the run's simulation asset {} is missing\n  help: the run's assets were built in \
                 {dir}; rebuild them with `zerobot compile {task} -o {dir}`",
                path.display(),
                dir = info.plan_dir.display(),
                task = info.task,
            ));
        }
    }
    Ok(())
}

/// The real-object stand-in's physics for a run of `plan`: the run's own settings with the
/// object of the plan's reference-mesh variant (the task's true mesh, fitted to the same view).
fn real_object_config(
    plan: &Plan,
    trained: &EnvConfig,
    info: &RunInfo,
) -> Result<EnvConfig, String> {
    let reference = plan
        .variants
        .iter()
        .find(|v| {
            matches!(v.sim.object.mesh, ObjectMesh::Reference { .. })
                && v.sim.object.assets.is_some()
        })
        .ok_or_else(|| {
            "the plan has no reference-mesh variant with assets: the transfer evaluation needs \
             the task's `object.mesh.reference` and the oracle_mesh baseline"
                .to_string()
        })?;
    let mut real = trained.clone();
    real.sim.object = reference.sim.object.clone();
    check_assets(&real, info)?;
    Ok(real)
}

/// What a run learned: a policy (its networks and observation statistics), or TrajOpt-Rew's
/// open-loop sequence.
pub(crate) enum Learned {
    Policy(ActorCritic, Box<TrainState>),
    Sequence(Vec<f32>),
}

/// The learner that evaluates the run in `run_dir` as `spec` says (on the world it trained in
/// or on the real-object stand-in, success judged by `spec.success_at`), with `envs` envs, and
/// what the run learned.
pub(crate) fn eval_learner(
    run_dir: &Path,
    spec: &EvalSpec,
    envs: usize,
) -> Result<(Learner, Learned), String> {
    let (info, plan) = read_run(run_dir)?;
    let trained = run_env_config(&plan, &info)?;
    let context = match spec.world {
        EvalWorld::Trained => EnvContext::new(&trained),
        EvalWorld::Transfer(noise) => {
            let real = real_object_config(&plan, &trained, &info)?;
            Perception::new(&real, &trained, noise).and_then(|p| EnvContext::transfer(&real, p))
        }
    }
    .map_err(|e| e.to_string())?;
    let judge = match spec.success_at {
        SuccessAt::End => Judge::at_end(episode_horizon(&trained)),
        SuccessAt::AnyStep => Judge::AnyStep,
    };
    let learner = Learner::with_context(&trained, context.with_judge(judge), envs.max(1), None)
        .map_err(|e| e.to_string())?;
    if trained.train.algorithm == Algorithm::Cem {
        let state = load_cem_state(run_dir).map_err(|e| e.to_string())?;
        return Ok((learner, Learned::Sequence(state.mean)));
    }
    let (model, state) = load_policy(
        run_dir,
        &trained,
        learner.observation_size,
        learner.action_size,
    )
    .map_err(|e: TrainError| e.to_string())?;
    let model = burn::module::Module::valid(&model);
    Ok((learner, Learned::Policy(model, Box::new(state))))
}

/// Evaluates `learned` on `learner`'s envs: `spec.episodes` rounds, watched by `hooks`.
pub(crate) fn evaluate_learned(
    learner: &mut Learner,
    learned: &Learned,
    spec: &EvalSpec,
    hooks: &mut EvalHooks,
) -> Result<EvalResult, String> {
    let episodes = spec.episodes.max(1);
    match learned {
        Learned::Sequence(_) if spec.sampling != Sampling::GREEDY => {
            return Err(
                "this run learned an open-loop action sequence (CEM), which has no contacts or \
                 action distribution to sample: evaluate it without --sample"
                    .to_owned(),
            );
        }
        Learned::Sequence(mean) => {
            evaluate_sequence_observed(learner, mean, episodes, spec.seed, hooks)
        }
        Learned::Policy(model, state) => evaluate_observed(
            learner,
            model,
            &state.observations,
            episodes,
            spec.seed,
            spec.sampling,
            hooks,
        ),
    }
    .map_err(|e| e.to_string())
}

/// Evaluates the run in `run_dir` as `spec` says: argmax contacts, mean actions, success judged
/// by `spec.success_at`, on the world it trained in or on the real-object stand-in.
pub fn evaluate_run(run_dir: &Path, spec: &EvalSpec) -> Result<EvalResult, String> {
    evaluate_run_with(run_dir, spec, Mode::Quiet, None)
}

/// [`evaluate_run`], its progress (rounds, success so far) shown as `mode` says, every
/// episode's [`Outcome`] appended to `outcomes` when given.
pub fn evaluate_run_with(
    run_dir: &Path,
    spec: &EvalSpec,
    mode: Mode,
    outcomes: Option<&mut Vec<Outcome>>,
) -> Result<EvalResult, String> {
    let (mut learner, learned) = eval_learner(run_dir, spec, spec.envs)?;
    let mut progress = CountProgress::new(mode, "eval", spec.episodes.max(1) as u64);
    let mut on_round = |done: usize, so_far: &EvalResult| {
        progress.report(done as u64, &round_message(so_far));
    };
    let mut hooks = EvalHooks {
        observer: &mut Unobserved,
        observed_rounds: 0,
        on_round: &mut on_round,
        outcomes,
        sequential: None,
    };
    let result = evaluate_learned(&mut learner, &learned, spec, &mut hooks);
    progress.finish();
    result
}

/// The header of `zerobot eval --outcomes`'s CSV file.
pub const OUTCOMES_HEADER: &str = "round,env,seed,success,error_x_m,error_y_m,error_z_m,\
                                   distance_m,along_goal_m,rotation_error_deg,joint_value,\
                                   com_raised_m";

/// `outcomes` as CSV ([`OUTCOMES_HEADER`]; an absent value is an empty field), written
/// atomically to `path`.
pub fn write_outcomes(path: &Path, outcomes: &[Outcome]) -> Result<(), String> {
    let optional = |v: Option<f32>| v.map(|v| format!("{v:.6}")).unwrap_or_default();
    let mut csv = String::from(OUTCOMES_HEADER);
    csv.push('\n');
    for o in outcomes {
        let [x, y, z] = o.position_error;
        let distance = o.distance_m();
        csv.push_str(&format!(
            "{},{},{},{},{x:.6},{y:.6},{z:.6},{distance:.6},{},{:.3},{},{:.6}\n",
            o.round,
            o.env,
            o.seed,
            u8::from(o.success),
            optional(o.along_goal_m),
            o.rotation_error_deg,
            optional(o.joint_value),
            o.com_raised_m,
        ));
    }
    write_atomic(path, csv.as_bytes()).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// How the failed episodes of `outcomes` ended: their median distance to the goal and, along
/// the goal's direction, how many stopped short of it and how many went past it.
pub fn outcomes_line(outcomes: &[Outcome], path: &Path) -> String {
    let failed: Vec<&Outcome> = outcomes.iter().filter(|o| !o.success).collect();
    let mut line = format!(
        "{} episode outcomes → {} ({} failed",
        outcomes.len(),
        path.display(),
        failed.len()
    );
    if !failed.is_empty() {
        let mut distances: Vec<f32> = failed.iter().map(|o| o.distance_m()).collect();
        distances.sort_by(f32::total_cmp);
        let median = distances[distances.len() / 2];
        line.push_str(&format!(": median {:.1} cm from the goal", median * 100.0));
        let along: Vec<f32> = failed.iter().filter_map(|o| o.along_goal_m).collect();
        if !along.is_empty() {
            let short = along.iter().filter(|&&a| a < 0.0).count();
            let share = |k: usize| 100.0 * k as f64 / failed.len() as f64;
            line.push_str(&format!(
                "; along the goal's direction {:.0} % short of it, {:.0} % past it",
                share(short),
                share(along.len() - short)
            ));
        }
    }
    line.push(')');
    line
}

/// An evaluation so far, for a progress line.
pub(crate) fn round_message(so_far: &EvalResult) -> String {
    format!(
        "rounds, {} episodes, success {:.1}% so far",
        so_far.episodes,
        so_far.success_rate * 100.0
    )
}

pub fn eval(args: &EvalArgs) -> ExitCode {
    let checked = read_run(&args.run_dir).and_then(|(info, plan)| run_env_config(&plan, &info));
    match checked {
        Ok(config) => {
            let workload = Workload::Evaluate {
                episodes: args.episodes,
            };
            if let Err(code) = check_memory(&config, args.envs, workload, EnvsFrom::Flag("--envs"))
            {
                return code;
            }
        }
        Err(message) => return fail(message),
    }
    let spec = EvalSpec {
        envs: args.envs,
        episodes: args.episodes,
        sampling: SampleParts::sampling(args.sample),
        world: if args.transfer {
            EvalWorld::Transfer(args.tracking_noise.unwrap_or_default())
        } else {
            EvalWorld::Trained
        },
        success_at: args.success_at,
        seed: args.seed,
    };
    if let Some(path) = &args.outcomes {
        let folder = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        if !folder.is_dir() {
            return fail(format!(
                "cannot write the outcomes to {}: no folder {}",
                path.display(),
                folder.display()
            ));
        }
    }
    let mode = Mode::for_stderr(args.quiet);
    let mut outcomes = Vec::new();
    let wanted = args.outcomes.is_some().then_some(&mut outcomes);
    let evaluated = match &args.video {
        None => evaluate_run_with(&args.run_dir, &spec, mode, wanted),
        Some(dir) => {
            let name = if args.transfer {
                "eval-transfer.gif"
            } else {
                "eval.gif"
            };
            let path = dir.join(name);
            let record = crate::commands::rollout::RecordSpec {
                tiles: usize::from(args.video_envs),
                rounds: 1,
                tile_width: 320,
                camera: crate::commands::rollout::CameraChoice::Task,
            };
            crate::commands::rollout::record_run(
                &args.run_dir,
                &spec,
                args.envs,
                &record,
                &path,
                mode,
                wanted,
            )
            .map(|(result, frames)| {
                eprintln!(
                    "video of the first episodes → {} ({frames} frames)",
                    path.display()
                );
                result
            })
        }
    };
    match evaluated {
        Ok(result) => {
            if args.json {
                println!("{}", serde_json::to_string(&result).unwrap_or_default());
            } else {
                let line = eval_line(&result);
                match args.sample {
                    None => println!("{line}"),
                    Some(parts) => println!(
                        "{line} (sampled {}, not the greedy protocol)",
                        match parts {
                            SampleParts::Contacts => "contacts",
                            SampleParts::Actions => "actions",
                            SampleParts::Both => "contacts and actions",
                        }
                    ),
                }
            }
            if let Some(path) = &args.outcomes {
                if let Err(message) = write_outcomes(path, &outcomes) {
                    return fail(message);
                }
                eprintln!("{}", outcomes_line(&outcomes, path));
            }
            ExitCode::SUCCESS
        }
        Err(message) => fail(message),
    }
}
