//! The command line: clap's types and the dispatch to [`crate::commands`], where every command
//! lives. Exit status: 0 success, 1 problems in the input, 2 usage errors (clap).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

use crate::commands::bench::BenchSimArgs;
use crate::commands::compile::{compile, real2sim, validate};
use crate::commands::render::RenderArgs;
use crate::commands::sim::SimArgs;
use crate::commands::train::{EvalArgs, TrainArgs};

#[derive(Debug, Parser)]
#[command(
    name = "zerobot",
    version,
    about = "Learn a manipulation task from one RGB-D view and a goal pose"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    Text,
    Json,
}

#[derive(Debug, clap::Args)]
pub struct PathFlags {
    /// The task library's root: paths in task files must stay inside it. Default: the
    /// directory given to `validate`, or the task file's directory.
    #[arg(long)]
    pub root: Option<PathBuf>,
    /// Allow paths that leave the library root (and absolute paths).
    #[arg(long)]
    pub allow_outside_root: bool,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Check task files (or every *.yaml under a directory) and print a table; exit 1 on any problem.
    Validate {
        /// Task files or directories.
        #[arg(required = true)]
        paths: Vec<PathBuf>,
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
        #[command(flatten)]
        path_flags: PathFlags,
    },
    /// Check a task file and write its plan to DIR/plan.json.
    Compile {
        /// The task file.
        task: PathBuf,
        /// Output directory. Default: build/<task name>.
        #[arg(short, long)]
        output: Option<PathBuf>,
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
        /// Skip the real2sim asset stage (the plan's `assets` stay `null`).
        #[arg(long)]
        no_assets: bool,
        #[command(flatten)]
        path_flags: PathFlags,
    },
    /// Run the real2sim stage alone: metric meshes, convex hulls, initial pose, report pictures.
    Real2sim {
        /// The task file.
        task: PathBuf,
        /// Output directory. Default: build/<task name>.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Print one JSON object per mesh variant instead of a table.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        path_flags: PathFlags,
    },
    /// Print the task format's JSON Schema (draft-07), or with `--sweep` the sweep format's.
    Schema {
        /// Print the sweep file format's schema (`schema/sweep.schema.json`).
        #[arg(long)]
        sweep: bool,
    },
    /// Compile a task with its assets and run its vector env: a scripted push (or random
    /// actions) for some control steps; prints episodes, successes, resets, reward, speed.
    Sim(SimArgs),
    /// Measure the runtime.
    Bench {
        #[command(subcommand)]
        what: BenchCommand,
    },
    /// Draw a task's scene from its camera (object, background, gripper at home, goal ghost)
    /// into a PNG.
    Render(RenderArgs),
    /// Learn a task from scratch with PPO and the contact action space; stops at the task's
    /// success threshold or the time limit; writes metrics, checkpoints and an evaluation.
    Train(TrainArgs),
    /// Evaluate a run: argmax contacts, mean actions, success rate with a 95% interval.
    Eval(EvalArgs),
    /// Run a sweep file's grid (tasks × variants × seeds, and its groups), resumably: compile,
    /// train, evaluate on the trained mesh and on the real-object stand-in; DIR/results.jsonl.
    Sweep(crate::commands::sweep::SweepArgs),
    /// The paper's figures and a Markdown summary of a sweep's results.
    Report(crate::commands::sweep::ReportArgs),
    /// Write a trained policy for a robot: the policy and value networks as ONNX, the trained
    /// mesh, and a manifest (observation layout, normaliser, action scaling, contact stages).
    Export(crate::commands::export::ExportArgs),
    /// Run a trained policy as a controller speaking JSON lines on stdin/stdout: tracked poses
    /// in, contact poses and end-effector deltas out (docs/deploy.md).
    Act(crate::commands::act::ActArgs),
}

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Physics throughput per task and thread count, random actions.
    Sim(BenchSimArgs),
    /// The scripted push timed in zerobot and written out for MuJoCo: the scene as MJCF and
    /// the palm's motion, which `scripts/mujoco_bench.sh` replays in MuJoCo side by side.
    Mujoco(crate::commands::bench::BenchMujocoArgs),
}

pub fn run(cli: Cli) -> ExitCode {
    match cli.command {
        Command::Validate {
            paths,
            format,
            path_flags,
        } => validate(&paths, format, &path_flags),
        Command::Compile {
            task,
            output,
            format,
            no_assets,
            path_flags,
        } => compile(&task, output.as_deref(), format, !no_assets, &path_flags),
        Command::Real2sim {
            task,
            output,
            json,
            path_flags,
        } => real2sim(&task, output.as_deref(), json, &path_flags),
        Command::Schema { sweep } => {
            if sweep {
                print!("{}", zerobot_spec::sweep::sweep_schema_text());
            } else {
                print!("{}", zerobot_spec::schema::task_schema_text());
            }
            ExitCode::SUCCESS
        }
        Command::Sim(args) => crate::commands::sim::sim(&args),
        Command::Bench {
            what: BenchCommand::Sim(args),
        } => crate::commands::bench::bench_sim(&args),
        Command::Bench {
            what: BenchCommand::Mujoco(args),
        } => crate::commands::bench::bench_mujoco(&args),
        Command::Render(args) => crate::commands::render::render(&args),
        Command::Train(args) => crate::commands::train::train(&args),
        Command::Eval(args) => crate::commands::train::eval(&args),
        Command::Sweep(args) => crate::commands::sweep::sweep(&args),
        Command::Export(args) => crate::commands::export::export(&args),
        Command::Act(args) => crate::commands::act::act(&args),
        Command::Report(args) => crate::commands::sweep::report(&args),
    }
}
