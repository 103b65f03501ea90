//! `zerobot sim`: runs a vector env of one variant for a number of control steps with the
//! scripted pushing policy (or random actions) and reports what happened.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use zerobot_runtime::VecEnv;
use zerobot_runtime::scripted::PushPolicy;

use crate::cli::PathFlags;
use crate::commands::prepare_with;
use crate::progress::{CountProgress, Mode};

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Policy {
    /// Teleport behind the object and push it along the goal direction (random where the goal
    /// is not a push or the teleport is refused).
    Scripted,
    /// Uniformly random end-effector deltas and gripper commands.
    Random,
}

#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// The task file.
    pub task: PathBuf,
    /// The plan variant to simulate.
    #[arg(long, default_value = "zerobot")]
    pub variant: String,
    /// Parallel envs (1 to 65536, and what fits in memory).
    #[arg(long, default_value_t = 256, value_parser = crate::commands::envs_flag)]
    pub envs: usize,
    /// Control steps of every env.
    #[arg(long, default_value_t = 200)]
    pub steps: usize,
    /// Env `i` starts from seed `seed × envs + i`; the random actions are drawn from `seed`.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long, value_enum, default_value_t = Policy::Scripted)]
    pub policy: Policy,
    /// Output directory for the plan and assets. Default: build/<task name>.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Skip the real2sim stage: only an articulated scene built from its URDF's meshes
    /// (`articulation.geometry: urdf`) simulates then.
    #[arg(long)]
    pub no_assets: bool,
    /// No progress on stderr.
    #[arg(long, short)]
    pub quiet: bool,
    #[command(flatten)]
    pub path_flags: PathFlags,
}

#[derive(Debug, Default)]
struct Tally {
    episodes: usize,
    successes: usize,
    truncations: usize,
    nan_resets: usize,
    workspace_resets: usize,
    reward_sum: f64,
    rewards: usize,
}

pub fn sim(args: &SimArgs) -> ExitCode {
    let prepared = match prepare_with(
        &args.task,
        args.output.as_deref(),
        &args.variant,
        !args.no_assets,
        &args.path_flags,
    ) {
        Ok(prepared) => prepared,
        Err(code) => return code,
    };
    if let Err(code) = crate::commands::check_memory(
        &prepared.config,
        args.envs,
        zerobot_runtime::memory::Workload::Simulate,
        crate::commands::EnvsFrom::Flag("--envs"),
    ) {
        return code;
    }
    match run(args, &prepared.config) {
        Ok(report) => {
            println!(
                "{} ({}, variant {}): {} envs × {} control steps, {} policy; plan {}, compiled in {:.1} s",
                prepared.plan.task.name,
                display_path(&args.task),
                args.variant,
                args.envs,
                args.steps,
                match args.policy {
                    Policy::Scripted => "scripted push",
                    Policy::Random => "random",
                },
                prepared.plan_dir.join("plan.json").display(),
                prepared.compile_seconds
            );
            print!("{report}");
            ExitCode::SUCCESS
        }
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}

fn display_path(path: &Path) -> String {
    path.display().to_string()
}

fn run(args: &SimArgs, config: &zerobot_runtime::EnvConfig) -> Result<String, String> {
    let build_started = Instant::now();
    let mut vec_env = VecEnv::new(config, args.envs, None).map_err(|e| e.to_string())?;
    let seeds: Vec<u64> = (0..args.envs as u64)
        .map(|i| args.seed.wrapping_mul(args.envs as u64).wrapping_add(i))
        .collect();
    vec_env.reset(&seeds).map_err(|e| e.to_string())?;
    let build_seconds = build_started.elapsed().as_secs_f64();
    let mut policy = PushPolicy::new(&vec_env, args.policy == Policy::Scripted, args.seed);
    let mut tally = Tally::default();
    let started = Instant::now();
    let mut policy_seconds = 0.0;
    let mut progress = CountProgress::new(Mode::for_stderr(args.quiet), "sim", args.steps as u64);
    for step in 0..args.steps {
        let policy_started = Instant::now();
        let actions = policy.actions(&mut vec_env).map_err(|e| e.to_string())?;
        policy_seconds += policy_started.elapsed().as_secs_f64();
        let result = vec_env.step(&actions).map_err(|e| e.to_string())?;
        let info = &result.infos;
        tally.episodes += result.dones.iter().filter(|d| **d).count();
        tally.successes += info.successes.iter().filter(|d| **d).count();
        tally.truncations += info.truncations.iter().filter(|d| **d).count();
        tally.nan_resets += info.nan_resets.iter().filter(|d| **d).count();
        tally.workspace_resets += info.workspace_resets.iter().filter(|d| **d).count();
        tally.reward_sum += result.rewards.iter().map(|&r| f64::from(r)).sum::<f64>();
        tally.rewards += result.rewards.len();
        policy.episodes_ended(&result.dones);
        progress.report(
            step as u64 + 1,
            &format!(
                "control steps, {} episodes finished, {} successes",
                tally.episodes, tally.successes
            ),
        );
    }
    progress.finish();
    let seconds = started.elapsed().as_secs_f64().max(1e-9);
    let control = (args.envs * args.steps) as f64;
    let physics = control * f64::from(config.sim.substeps.max(1));
    let rate = if tally.episodes > 0 {
        format!(
            "{:.1} %",
            100.0 * tally.successes as f64 / tally.episodes as f64
        )
    } else {
        "- (no episode finished)".to_owned()
    };
    let stats = policy.stats;
    let mut out = String::new();
    out.push_str(&format!(
        "  episodes finished  {:>8}   (time limit {}, episode_steps {})\n",
        tally.episodes, tally.truncations, config.train.episode_steps
    ));
    out.push_str(&format!("  successes          {:>8}\n", tally.successes));
    out.push_str(&format!("  success rate       {rate:>8}\n"));
    out.push_str(&format!("  NaN resets         {:>8}\n", tally.nan_resets));
    out.push_str(&format!(
        "  workspace resets   {:>8}\n",
        tally.workspace_resets
    ));
    out.push_str(&format!(
        "  mean reward        {:>8.4}   (−mean goal flow, m, per env-step)\n",
        tally.reward_sum / tally.rewards.max(1) as f64
    ));
    if args.policy == Policy::Scripted {
        out.push_str(&format!(
            "  scripted episodes  {:>8}   (goal not a push: {}, teleport refused: {}; those ran random actions)\n",
            stats.pushes, stats.not_a_push, stats.refused
        ));
    }
    out.push_str(&format!(
        "  wall time          {:>8.2} s (+ {:.2} s building {} worlds; policy {:.2} s)\n",
        seconds, build_seconds, args.envs, policy_seconds
    ));
    out.push_str(&format!(
        "  physics steps/s    {:>8.0}   ({} substeps of {} ms per control step)\n",
        physics / seconds,
        config.sim.substeps,
        config.sim.physics_dt * 1e3
    ));
    Ok(out)
}
