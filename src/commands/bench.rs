//! `zerobot bench sim`: simulation throughput per task and thread count (random actions, the
//! runtime's `bench_sim`); `zerobot bench mujoco`: the scripted push timed and written out for a
//! side-by-side run in MuJoCo.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::cli::PathFlags;
use crate::commands::prepare;

#[derive(Debug, clap::Args)]
pub struct BenchSimArgs {
    /// Task files. Default: every tasks/*.yaml.
    pub tasks: Vec<PathBuf>,
    /// Thread counts to measure, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2", value_parser = crate::commands::threads_flag)]
    pub threads: Vec<usize>,
    #[arg(long, default_value_t = 256, value_parser = crate::commands::envs_flag)]
    pub envs: usize,
    /// Control steps of every env per measurement.
    #[arg(long, default_value_t = 100)]
    pub steps: usize,
    /// The plan variant to simulate.
    #[arg(long, default_value = "zerobot")]
    pub variant: String,
    /// One JSON object per line: task, threads, envs, physics_steps_per_s,
    /// control_steps_per_s, us_per_world_step.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub path_flags: PathFlags,
}

/// Whether `envs` envs of `config` fit in memory (the check says why not, on stderr).
fn simulation_fits(config: &zerobot_runtime::EnvConfig, envs: usize) -> bool {
    crate::commands::check_memory(
        config,
        envs,
        zerobot_runtime::memory::Workload::Simulate,
        crate::commands::EnvsFrom::Flag("--envs"),
    )
    .is_ok()
}

/// `tasks/*.yaml`, sorted.
fn default_tasks() -> Result<Vec<PathBuf>, String> {
    let dir = Path::new("tasks");
    let entries =
        std::fs::read_dir(dir).map_err(|e| format!("cannot read {}: {e}", dir.display()))?;
    let mut tasks: Vec<PathBuf> = entries
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "yaml"))
        .collect();
    tasks.sort();
    if tasks.is_empty() {
        return Err("tasks/ holds no *.yaml task files: name the tasks to bench".into());
    }
    Ok(tasks)
}

pub fn bench_sim(args: &BenchSimArgs) -> ExitCode {
    if args.envs == 0 || args.steps == 0 || args.threads.contains(&0) {
        eprintln!("error: --envs, --steps and every --threads value must be at least 1");
        return ExitCode::from(2);
    }
    let tasks = if args.tasks.is_empty() {
        match default_tasks() {
            Ok(tasks) => tasks,
            Err(message) => {
                eprintln!("error: {message}");
                return ExitCode::from(2);
            }
        }
    } else {
        args.tasks.clone()
    };
    if !args.json {
        println!(
            "{:<18} {:>7} {:>6} {:>16} {:>16} {:>14}",
            "TASK", "THREADS", "ENVS", "PHYSICS STEPS/s", "CONTROL STEPS/s", "µs/WORLD STEP"
        );
    }
    let mut failed = 0usize;
    for task in &tasks {
        let prepared = match prepare(task, None, &args.variant, &args.path_flags) {
            Ok(prepared) => prepared,
            Err(_) => {
                failed += 1;
                continue;
            }
        };
        let name = task.file_stem().map_or_else(
            || prepared.plan.task.name.clone(),
            |s| s.to_string_lossy().into_owned(),
        );
        if !simulation_fits(&prepared.config, args.envs) {
            return ExitCode::from(2);
        }
        for &threads in &args.threads {
            match zerobot_runtime::bench_sim(&prepared.config, args.envs, threads, args.steps) {
                Ok(r) if args.json => println!(
                    "{}",
                    serde_json::json!({
                        "task": name,
                        "threads": r.threads,
                        "envs": r.envs,
                        "physics_steps_per_s": r.physics_steps_per_s,
                        "control_steps_per_s": r.control_steps_per_s,
                        "us_per_world_step": r.us_per_world_step,
                    })
                ),
                Ok(r) => println!(
                    "{:<18} {:>7} {:>6} {:>16.0} {:>16.0} {:>14.2}",
                    name,
                    r.threads,
                    r.envs,
                    r.physics_steps_per_s,
                    r.control_steps_per_s,
                    r.us_per_world_step
                ),
                Err(error) => {
                    eprintln!("error: {}: {error}", task.display());
                    failed += 1;
                    break;
                }
            }
        }
    }
    if failed == 0 {
        ExitCode::SUCCESS
    } else {
        eprintln!("{failed} of {} task(s) could not be benched", tasks.len());
        ExitCode::FAILURE
    }
}

#[derive(Debug, clap::Args)]
pub struct BenchMujocoArgs {
    /// The task file.
    pub task: PathBuf,
    /// The plan variant to simulate.
    #[arg(long, default_value = "zerobot")]
    pub variant: String,
    #[arg(long, default_value_t = 256, value_parser = crate::commands::envs_flag)]
    pub envs: usize,
    /// Control steps of the scripted push.
    #[arg(long, default_value_t = 40)]
    pub steps: usize,
    #[arg(long, default_value_t = 2, value_parser = crate::commands::threads_flag)]
    pub threads: usize,
    /// Timed pushes (each in freshly built worlds); the best rate counts, as on MuJoCo's side
    /// (`scripts/mujoco_side_by_side.py --repeats`, default 3).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub repeats: u32,
    /// The push's forward step per control step, metres (default: the plan's step limit). A
    /// slow push keeps the object against the fingers: the agreement check's motion.
    #[arg(long, value_parser = push_step_flag)]
    pub push_step: Option<f32>,
    /// Push with the fingers closed, as `zerobot sim` does. By default they are open: two
    /// contacts, a push that stays stable; closed fingers touch a round object at one point, and
    /// it slides off to a side that the smallest difference decides, so the engines cannot agree.
    #[arg(long)]
    pub closed_fingers: bool,
    /// Where `scene.xml` and `motion.json` go. Default: runs/mujoco/<task>.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    #[command(flatten)]
    pub path_flags: PathFlags,
}

/// `zerobot bench mujoco`: the scripted push in zerobot, timed; the scene's MJCF and env 0's
/// motion written for MuJoCo to replay (`scripts/mujoco_side_by_side.py`).
pub fn bench_mujoco(args: &BenchMujocoArgs) -> ExitCode {
    let Ok(prepared) = prepare(&args.task, None, &args.variant, &args.path_flags) else {
        return ExitCode::FAILURE;
    };
    if !simulation_fits(&prepared.config, args.envs) {
        return ExitCode::from(2);
    }
    let task_name = prepared.plan.task.name.clone();
    let out = args
        .output
        .clone()
        .unwrap_or_else(|| Path::new("runs").join("mujoco").join(&task_name));
    let fail = |message: String| {
        eprintln!("error: {}: {message}", args.task.display());
        ExitCode::FAILURE
    };
    let name = format!("{task_name} ({})", args.variant);
    let notes = match crate::commands::export::write_mjcf(
        &prepared.config,
        &name,
        &out.join("scene.xml"),
    ) {
        Ok(notes) => notes,
        Err(message) => return fail(message),
    };
    for note in notes {
        eprintln!("note: {note}");
    }
    let push = || {
        zerobot_runtime::bench::bench_push(
            &prepared.config,
            args.envs,
            args.threads,
            args.steps,
            zerobot_runtime::bench::PushStyle {
                step: args.push_step,
                open_fingers: !args.closed_fingers,
            },
        )
    };
    let mut recording = match push() {
        Ok(r) => r,
        Err(e) => return fail(e.to_string()),
    };
    if !recording.pushed {
        return fail(
            "the scripted policy found no push for this task (its goal is not a horizontal \
             displacement, or every placement collided): nothing contact-rich to compare"
                .to_owned(),
        );
    }
    // The best of `repeats` timed pushes, as MuJoCo's side counts its best rollout: on a shared
    // or throttled machine one run's rate varies by tens of percent. Every push is the same
    // motion from the same start, so each must end where the first did.
    let mut rates = vec![recording.physics_steps_per_s];
    for _ in 1..args.repeats {
        let again = match push() {
            Ok(r) => r,
            Err(e) => return fail(e.to_string()),
        };
        if again.object_end.position != recording.object_end.position {
            return fail(format!(
                "a repeated push ended elsewhere ({:?} against {:?}): the simulation is not deterministic",
                again.object_end.position, recording.object_end.position
            ));
        }
        rates.push(again.physics_steps_per_s);
    }
    recording.physics_steps_per_s = rates.iter().copied().fold(0.0, f64::max);
    let json = serde_json::to_string(&recording).unwrap_or_default() + "\n";
    if let Err(e) =
        zerobot_runtime::learn::train::write_atomic(&out.join("motion.json"), json.as_bytes())
    {
        return fail(e.to_string());
    }
    let moved = {
        let (a, b) = (
            recording.object_start.position,
            recording.object_end.position,
        );
        ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt()
    };
    let all_rates = rates
        .iter()
        .map(|r| format!("{r:.0}"))
        .collect::<Vec<_>>()
        .join(", ");
    println!(
        "zerobot  {task_name}: {} envs × {} control steps ({} physics steps each), {} threads: {:.0} physics steps/s (best of {}: {all_rates}); object pushed {:.1} mm (envs agree within {:.2} mm)",
        recording.envs,
        recording.control_steps,
        recording.motion.len(),
        recording.threads,
        recording.physics_steps_per_s,
        rates.len(),
        moved * 1e3,
        recording.end_spread_m * 1e3
    );
    println!(
        "wrote {} and {}",
        out.join("scene.xml").display(),
        out.join("motion.json").display()
    );
    ExitCode::SUCCESS
}

/// `--push-step`: a positive, finite length in metres.
fn push_step_flag(text: &str) -> Result<f32, String> {
    match text.parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("`{text}` is not a positive length in metres")),
    }
}
