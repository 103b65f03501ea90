//! `zerobot sweep`: runs every cell of a sweep's grid, resumably.
//!
//! # The sweep directory
//! - `sweep.json`: which sweep file it runs (its absolute path); a rerun re-reads that file, so
//!   seeds or variants added to it later run next time and nothing finished is redone.
//! - `build/<task>/`: each task compiled once with its real2sim assets, before any run starts
//!   (runs only read it); `mesh_times.json` there: the seconds each mesh variant's real2sim
//!   stage took in a fresh build (the mesh creation time of the paper's Fig. 5).
//! - `<group>/<task>-<variant>-s<seed>/`: one run directory per cell, as `zerobot train`
//!   writes it (`run.json`, `plan.json` with the group's overrides applied, `metrics.csv`,
//!   `checkpoint/`), plus `log.txt`, `eval_trained.json`, `eval_transfer.json`, the `lock` of
//!   the process running it, and `record.json` when it is done.
//! - `results.jsonl`: one [`RunRecord`] per finished cell, in grid order, rewritten (atomically)
//!   from the `record.json` files after each run finishes.
//!
//! A cell runs in a child process (`zerobot sweep run-one DIR --cell ID`), `jobs` at once, each
//! with its own thread budget. A killed sweep, run again, skips cells with a `record.json`,
//! resumes interrupted training from its checkpoint, and redoes only an unfinished evaluation.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use zerobot_compiler::Plan;
use zerobot_runtime::learn::eval::EvalResult;
use zerobot_runtime::learn::train::{AnyTrainer, EpisodeEnd, Stopping, TrainOptions, write_atomic};
use zerobot_runtime::transfer::TrackingNoise;

use crate::cli::PathFlags;
use crate::commands::compile::compile_with_assets;
use crate::commands::train::{
    EvalSpec, EvalWorld, RunInfo, SuccessAt, evaluate_run, git_revision, machine, read_run,
    run_env_config,
};
use crate::sweep::grid::{Cell, ContactEvery, StoppingRule};
use crate::sweep::results::{RESULTS_FORMAT, Rate, RunRecord, TransferRate};

/// `DIR/sweep.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SweepDirInfo {
    /// The sweep file this directory runs, absolute.
    pub sweep_file: PathBuf,
    pub name: String,
}

/// How a sweep runs on this machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LocalExecutor {
    pub jobs: usize,
    pub threads_per_job: usize,
}

/// The build directory of a task in the sweep directory.
pub fn build_dir(dir: &Path, cell: &Cell) -> PathBuf {
    dir.join("build").join(&cell.task_name)
}

pub fn run_dir(dir: &Path, cell: &Cell) -> PathBuf {
    dir.join(cell.id())
}

fn io_error(action: &str, path: &Path, e: impl std::fmt::Display) -> String {
    format!("cannot {action} {}: {e}", path.display())
}

fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), String> {
    let text = serde_json::to_string_pretty(value).map_err(|e| e.to_string())? + "\n";
    write_atomic(path, text.as_bytes()).map_err(|e| e.to_string())
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<Option<T>, String> {
    match std::fs::read_to_string(path) {
        Ok(text) => serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| format!("{}: {e}", path.display())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(io_error("read", path, e)),
    }
}

/// Compiles every task of `cells` once into `DIR/build/<task>` with its assets. A task whose
/// `mesh_times.json` is missing is built from scratch (its previous build removed) so that the
/// mesh creation times are those of a fresh build, not of a cache hit.
pub fn prepare_builds(dir: &Path, cells: &[Cell], log: &mut dyn Write) -> Result<(), String> {
    let mut seen = BTreeMap::new();
    for cell in cells {
        seen.entry(cell.task_name.clone())
            .or_insert_with(|| cell.clone());
    }
    for cell in seen.values() {
        let build = build_dir(dir, cell);
        let times_path = build.join("mesh_times.json");
        let fresh = !times_path.is_file();
        if fresh && build.exists() {
            std::fs::remove_dir_all(&build).map_err(|e| io_error("remove", &build, e))?;
        }
        let started = Instant::now();
        let flags = PathFlags {
            root: None,
            allow_outside_root: false,
        };
        let (compiled, reports) = compile_with_assets(&cell.task_file, &build, true, &flags)
            .map_err(|e| match e {
                zerobot_compiler::CompileError::Unreadable { .. } => e.to_string(),
                zerobot_compiler::CompileError::Invalid { diagnostics, .. } => format!(
                    "{} does not compile ({} problem(s); run `zerobot validate {}`)",
                    cell.task_file.display(),
                    diagnostics.len(),
                    cell.task_file.display()
                ),
            })?;
        zerobot_compiler::write_plan(&compiled.plan, &build)
            .map_err(|e| io_error("write the plan into", &build, e))?;
        if fresh {
            let mut times = BTreeMap::new();
            for report in &reports {
                for variant in &report.variants {
                    times.insert(variant.clone(), report.seconds);
                }
            }
            write_json(&times_path, &times)?;
        }
        let _ = writeln!(
            log,
            "built {} in {:.1} s{}",
            cell.task_name,
            started.elapsed().as_secs_f64(),
            if fresh { "" } else { " (cached)" }
        );
    }
    Ok(())
}

/// The plan a cell trains: the task's plan with the group's training overrides applied to the
/// cell's variant.
pub fn cell_plan(plan: &Plan, cell: &Cell) -> Result<Plan, String> {
    let mut plan = plan.clone();
    let variant = plan
        .variants
        .iter_mut()
        .find(|v| v.name == cell.variant)
        .ok_or_else(|| format!("task {} has no variant `{}`", cell.task_name, cell.variant))?;
    let o = &cell.training;
    if let Some((min, max)) = o.workspace {
        variant.sim.workspace = zerobot_compiler::plan::Aabb { min, max };
    }
    let train = &mut variant.train;
    if let Some(waits) = o.grasp_base_waits {
        train.action_space.grasp_base_waits = waits;
    }
    o.contact_sampler.apply(&mut train.action_space.sampler);
    if !o.ppo.is_empty() {
        let ppo = train.ppo.as_mut().ok_or_else(|| {
            format!(
                "group `{}` sets PPO keys, but variant `{}` does not train with PPO (it learns \
                 an open-loop sequence with CEM): give the group variants that use PPO",
                cell.group, cell.variant
            )
        })?;
        o.ppo.apply(ppo);
    }
    if let Some(envs) = o.envs {
        train.envs = envs;
    }
    if let Some(steps) = o.episode_steps {
        train.episode_steps = steps;
    }
    if let Some(time_limit) = cell.time_limit_s {
        train.time_limit_s = time_limit;
    }
    if let Some(every) = o.contact_every {
        let horizon = if train.episode_steps > 0 {
            train.episode_steps
        } else {
            train
                .action_space
                .stages
                .iter()
                .map(|s| s.policy_steps.max(1))
                .sum()
        };
        let stages = &mut train.action_space.stages;
        let earlier: u32 = stages
            .iter()
            .rev()
            .skip(1)
            .map(|s| s.policy_steps.max(1))
            .sum();
        if let Some(last) = stages.last_mut() {
            last.policy_steps = match every {
                // One contact per stage: the last stage runs to the episode's end.
                ContactEvery::Episode => horizon.saturating_sub(earlier).max(1),
                ContactEvery::Steps(n) => n.max(1),
            };
        }
    }
    Ok(plan)
}

fn stopping_of(cell: &Cell) -> Stopping {
    match cell.training.stopping {
        None => Stopping::default(),
        Some(StoppingRule::GreedyWindow) => Stopping::GreedyWindow,
        Some(StoppingRule::Confirmed { episodes }) => Stopping::Confirmed {
            episodes: episodes as usize,
        },
        Some(StoppingRule::CheckpointEval { envs, episodes }) => Stopping::CheckpointEval {
            envs: envs as usize,
            episodes: episodes as usize,
        },
    }
}

/// A lock on a run directory: the pid of the process running it. A lock whose process is gone
/// (a killed sweep) is taken over.
struct RunLock {
    path: PathBuf,
}

impl RunLock {
    fn take(run_dir: &Path) -> Result<RunLock, String> {
        let path = run_dir.join("lock");
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut file) => {
                    let _ = write!(file, "{}", std::process::id());
                    return Ok(RunLock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let pid = std::fs::read_to_string(&path).unwrap_or_default();
                    let pid = pid.trim();
                    let alive = !pid.is_empty() && Path::new("/proc").join(pid).exists();
                    if alive && pid != std::process::id().to_string() {
                        return Err(format!(
                            "{} is being run by process {pid}",
                            run_dir.display()
                        ));
                    }
                    let _ = std::fs::remove_file(&path);
                }
                Err(e) => return Err(io_error("create", &path, e)),
            }
        }
        Err(format!("cannot take the lock {}", path.display()))
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Runs one cell to its record: trains (or resumes), evaluates where the sweep asks, writes
/// `record.json`. A cell that has one already returns it.
pub fn run_cell(
    dir: &Path,
    cell: &Cell,
    sweep_name: &str,
    threads: Option<usize>,
) -> Result<RunRecord, String> {
    let run = run_dir(dir, cell);
    let record_path = run.join("record.json");
    if let Some(record) = read_json::<RunRecord>(&record_path)? {
        return Ok(record);
    }
    std::fs::create_dir_all(&run).map_err(|e| io_error("create", &run, e))?;
    let _lock = RunLock::take(&run)?;
    let build = build_dir(dir, cell);
    let plan_dir = std::fs::canonicalize(&build).map_err(|e| {
        io_error(
            "find the task's build (run `zerobot sweep` first, it builds every task)",
            &build,
            e,
        )
    })?;
    let started_fresh = !run.join("run.json").is_file();
    if started_fresh {
        let plan = zerobot_compiler::plan::read_plan(&plan_dir.join("plan.json"))
            .map_err(|e| e.to_string())?;
        let plan = cell_plan(&plan, cell)?;
        let variant = plan
            .variants
            .iter()
            .find(|v| v.name == cell.variant)
            .map(|v| v.train.time_limit_s)
            .unwrap_or(400.0);
        let info = RunInfo {
            task: cell.task_file.display().to_string(),
            variant: cell.variant.clone(),
            seed: cell.seed,
            git_revision: git_revision(),
            plan_dir: plan_dir.clone(),
            time_limit_s: variant,
            envs: None,
            to_horizon: cell.training.to_horizon,
            settle: cell.training.settle,
            stopping: stopping_of(cell),
            machine: Some(machine()),
        };
        write_atomic(
            &run.join("plan.json"),
            zerobot_compiler::plan_json(&plan).as_bytes(),
        )
        .map_err(|e| e.to_string())?;
        write_json(&run.join("run.json"), &info)?;
    }
    let (mut info, plan) = read_run(&run)?;
    // A sweep directory that moved (a fresh checkout of committed results) resumes against
    // its own build.
    let moved = info.plan_dir != plan_dir;
    if moved {
        info.plan_dir = plan_dir.clone();
    }
    let resumed_elsewhere = info.note_machine();
    if moved || resumed_elsewhere {
        write_json(&run.join("run.json"), &info)?;
    }
    let config = run_env_config(&plan, &info)?;
    {
        use zerobot_runtime::memory::{Workload, check, estimate, limit};
        let limit = limit()?;
        let envs = info.envs.unwrap_or(config.train.envs as usize);
        let episodes = cell.evaluation.episodes as usize;
        for (envs, workload) in [
            (envs, Workload::Train),
            (
                cell.evaluation.envs as usize,
                Workload::Evaluate { episodes },
            ),
        ] {
            check(estimate(&config, envs, workload), limit.clone())
                .map_err(|e| format!("this cell does not fit in memory: {e}"))?;
        }
    }
    let progress = crate::progress::TrainProgress::new(crate::progress::Mode::Lines(
        std::time::Duration::from_secs(10),
    ));
    let options = TrainOptions {
        seed: info.seed,
        time_limit_s: info.time_limit_s,
        max_iterations: None,
        envs: info.envs,
        threads,
        // Into the cell's log: a line every 10 s.
        progress: progress.sink(),
        // The run's own rule (a run begun by an older zerobot keeps the greedy window it ran).
        stopping: info.stopping,
        episode_end: EpisodeEnd::of(info.to_horizon, info.settle),
    };
    let resume = run.join("checkpoint").exists();
    let trained_marker = run.join("trained.json");
    if !trained_marker.is_file() {
        let mut trainer = AnyTrainer::start(&config, &info.variant, &run, &options, resume)
            .map_err(|e| e.to_string())?;
        eprintln!(
            "training {} ({}), seed {}, {} envs, {} s budget{}",
            plan.task.name,
            info.variant,
            info.seed,
            trainer.num_envs(),
            info.time_limit_s,
            if resume { ", resumed" } else { "" }
        );
        let outcome = trainer.run(&options).map_err(|e| e.to_string());
        progress.finish();
        let outcome = outcome?;
        eprintln!(
            "trained: reached {} after {} iterations, {:.1} s",
            outcome.reached_threshold, outcome.iterations, outcome.wall_s
        );
        write_json(
            &trained_marker,
            &serde_json::json!({
                "iterations": outcome.iterations,
                "env_steps": outcome.env_steps,
                "wall_s": outcome.wall_s,
                "reached": outcome.reached_threshold,
            }),
        )?;
    }
    let trained: serde_json::Value = read_json(&trained_marker)?.unwrap_or_default();
    let evaluation = &cell.evaluation;
    let eval = |world: EvalWorld, name: &str| -> Result<Option<EvalResult>, String> {
        let path = run.join(name);
        if let Some(done) = read_json::<EvalResult>(&path)? {
            return Ok(Some(done));
        }
        let spec = EvalSpec {
            envs: evaluation.envs as usize,
            episodes: evaluation.episodes as usize,
            sampling: zerobot_runtime::learn::episodes::Sampling::GREEDY,
            world,
            success_at: SuccessAt::End,
            seed: 0,
        };
        let result = evaluate_run(&run, &spec)?;
        eprintln!(
            "{name}: {:.1} % of {}",
            result.success_rate * 100.0,
            result.episodes
        );
        write_json(&path, &result)?;
        Ok(Some(result))
    };
    let self_eval = if evaluation.on_trained {
        eval(EvalWorld::Trained, "eval_trained.json")?
    } else {
        None
    };
    let noise = TrackingNoise {
        position_m: evaluation.tracking_noise.position_m as f32,
        rotation_rad: evaluation.tracking_noise.rotation_deg.to_radians() as f32,
    };
    let transfer_eval = if evaluation.on_transfer {
        eval(EvalWorld::Transfer(noise), "eval_transfer.json")?
    } else {
        None
    };
    let threshold = config.train.success_threshold;
    let curve = read_curve(&run.join("metrics.csv"))?;
    let time_to_threshold_s = curve
        .iter()
        .find(|[_, rate]| *rate >= threshold)
        .map(|[wall, _]| *wall);
    let mesh_times: BTreeMap<String, f64> =
        read_json(&plan_dir.join("mesh_times.json"))?.unwrap_or_default();
    let plan_text = std::fs::read(run.join("plan.json")).map_err(|e| e.to_string())?;
    let rate = |r: &EvalResult| Rate {
        success_rate: r.success_rate,
        ci95_low: r.ci95_low,
        ci95_high: r.ci95_high,
        episodes: r.episodes,
        successes: r.successes,
    };
    let record = RunRecord {
        format: RESULTS_FORMAT,
        sweep: sweep_name.to_string(),
        group: cell.group.clone(),
        task: plan.task.name.clone(),
        task_file: cell.task_file.display().to_string(),
        variant: cell.variant.clone(),
        seed: cell.seed,
        run_dir: cell.id(),
        git_revision: info.git_revision.clone(),
        machine: info.machine.clone(),
        plan_hash: blake3::hash(&plan_text).to_hex().to_string(),
        mesh_time_s: mesh_times.get(&cell.variant).copied().unwrap_or(0.0),
        time_to_threshold_s,
        reached: time_to_threshold_s.is_some(),
        stopping: info.stopping.name().to_owned(),
        time_limit_s: info.time_limit_s,
        train_wall_s: trained["wall_s"].as_f64().unwrap_or(0.0),
        env_steps: trained["env_steps"].as_u64().unwrap_or(0),
        iterations: trained["iterations"].as_u64().unwrap_or(0),
        self_eval: self_eval.as_ref().map(rate),
        transfer_eval: transfer_eval.as_ref().map(|r| TransferRate {
            rate: rate(r),
            contacts_refused: r.contacts_refused,
            contacts_chosen: r.contacts_chosen,
        }),
        curve,
    };
    write_json(&record_path, &record)?;
    Ok(record)
}

/// The stopping rule's success rate against training wall-clock seconds, from `metrics.csv`:
/// at each evaluation, the confirmation's rate where one ran (the confirmed rule's deciding
/// figure), else the greedy window's or the checkpoint evaluation's (`eval_success_rate`).
pub fn read_curve(path: &Path) -> Result<Vec<[f64; 2]>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| io_error("read", path, e))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name);
    let (Some(wall), Some(rate)) = (column("wall_s"), column("eval_success_rate")) else {
        return Err(format!(
            "{}: no wall_s / eval_success_rate columns",
            path.display()
        ));
    };
    let confirm = column("confirm_success_rate");
    Ok(lines
        .filter_map(|line| {
            let fields: Vec<&str> = line.split(',').collect();
            let w = fields.get(wall)?.parse::<f64>().ok()?;
            let confirmed = confirm.and_then(|c| fields.get(c)?.parse::<f64>().ok());
            let r = match confirmed {
                Some(r) => r,
                None => fields.get(rate)?.parse::<f64>().ok()?,
            };
            Some([w, r])
        })
        .collect())
}

/// Rewrites `DIR/results.jsonl` from the cells' `record.json` files, in grid order.
pub fn write_results(dir: &Path, cells: &[Cell]) -> Result<usize, String> {
    let mut text = String::new();
    let mut count = 0;
    for cell in cells {
        if let Some(record) = read_json::<RunRecord>(&run_dir(dir, cell).join("record.json"))? {
            text.push_str(&serde_json::to_string(&record).map_err(|e| e.to_string())?);
            text.push('\n');
            count += 1;
        }
    }
    write_atomic(&dir.join("results.jsonl"), text.as_bytes()).map_err(|e| e.to_string())?;
    Ok(count)
}

fn seconds(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    if s >= 3600 {
        format!("{}h{:02}m", s / 3600, (s % 3600) / 60)
    } else if s >= 60 {
        format!("{}m{:02}s", s / 60, s % 60)
    } else {
        format!("{s}s")
    }
}

fn summary(record: &RunRecord) -> String {
    let rate = |r: Option<&Rate>| {
        r.map_or("–".to_string(), |r| {
            format!("{:.1}%", r.success_rate * 100.0)
        })
    };
    format!(
        "{}, self {}, transfer {}",
        record.time_to_threshold_s.map_or(
            format!("not reached in {:.0} s", record.time_limit_s),
            |t| format!("reached at {t:.1} s")
        ),
        rate(record.self_eval.as_ref()),
        rate(record.transfer_eval.as_ref().map(|t| &t.rate)),
    )
}

/// Runs every unfinished cell with `executor.jobs` child processes at once; prints a line per
/// finished run with an ETA. Returns how many cells failed.
pub fn run_local(
    dir: &Path,
    cells: &[Cell],
    executor: LocalExecutor,
    out: &mut dyn Write,
) -> Result<usize, String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this program: {e}"))?;
    let done = |cell: &Cell| run_dir(dir, cell).join("record.json").is_file();
    let pending: Vec<&Cell> = cells.iter().filter(|c| !done(c)).collect();
    let total = cells.len();
    let mut finished = total - pending.len();
    let _ = writeln!(
        out,
        "{} cells: {} done, {} to run ({} at once, {} thread(s) each) → {}",
        total,
        finished,
        pending.len(),
        executor.jobs,
        executor.threads_per_job,
        dir.display()
    );
    write_results(dir, cells)?;
    let started = Instant::now();
    let mut queue = pending.into_iter();
    let mut running: Vec<(Child, &Cell, Instant)> = Vec::new();
    let mut failed = 0usize;
    let mut ran = 0usize;
    loop {
        while running.len() < executor.jobs.max(1) {
            let Some(cell) = queue.next() else { break };
            let run = run_dir(dir, cell);
            std::fs::create_dir_all(&run).map_err(|e| io_error("create", &run, e))?;
            let log_path = run.join("log.txt");
            let log = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&log_path)
                .map_err(|e| io_error("open", &log_path, e))?;
            let err = log
                .try_clone()
                .map_err(|e| io_error("open", &log_path, e))?;
            let child = Command::new(&exe)
                .args(["sweep", "run-one"])
                .arg(dir)
                .args(["--cell", &cell.id()])
                .args(["--threads", &executor.threads_per_job.to_string()])
                .env("RAYON_NUM_THREADS", executor.threads_per_job.to_string())
                .stdin(Stdio::null())
                .stdout(log)
                .stderr(err)
                .spawn()
                .map_err(|e| format!("cannot start {}: {e}", exe.display()))?;
            running.push((child, cell, Instant::now()));
        }
        if running.is_empty() {
            break;
        }
        std::thread::sleep(Duration::from_millis(500));
        let mut k = 0;
        while k < running.len() {
            let status = running[k].0.try_wait().map_err(|e| e.to_string())?;
            let Some(status) = status else {
                k += 1;
                continue;
            };
            let (_, cell, began) = running.swap_remove(k);
            finished += 1;
            ran += 1;
            let took = began.elapsed().as_secs_f64();
            let record = read_json::<RunRecord>(&run_dir(dir, cell).join("record.json"))
                .ok()
                .flatten();
            let line = match (&record, status.success()) {
                (Some(record), true) => summary(record),
                _ => {
                    failed += 1;
                    format!(
                        "FAILED ({status}); see {}",
                        run_dir(dir, cell).join("log.txt").display()
                    )
                }
            };
            write_results(dir, cells)?;
            let per_run = started.elapsed().as_secs_f64() / ran as f64;
            let left = total - finished;
            let eta = per_run * left as f64;
            let _ = writeln!(
                out,
                "[{finished}/{total}] {} ({}): {line}; elapsed {}, ETA {}",
                cell.id(),
                seconds(took),
                seconds(started.elapsed().as_secs_f64()),
                if left == 0 {
                    "done".to_string()
                } else {
                    seconds(eta)
                },
            );
            let _ = out.flush();
        }
    }
    let count = write_results(dir, cells)?;
    let _ = writeln!(
        out,
        "{count} of {total} cells have results in {}{}",
        dir.join("results.jsonl").display(),
        if failed > 0 {
            format!("; {failed} failed")
        } else {
            String::new()
        }
    );
    Ok(failed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::grid::{Evaluation, PpoOverrides, SamplerOverrides, TrainingOverrides};
    use zerobot_compiler::{CompileOptions, compile_file};

    /// The repository's slide_bowl task (zerobot and every baseline, TrajOpt-Rew's CEM among
    /// them), compiled without its assets.
    fn slide_bowl() -> (Plan, PathBuf) {
        let tasks = Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks");
        let file = tasks.join("slide_bowl.yaml");
        let options = CompileOptions {
            root: Some(tasks),
            allow_outside_root: false,
            plan_dir: None,
        };
        let compiled = compile_file(&file, &options).expect("the task compiles");
        (compiled.plan, file)
    }

    fn cell(file: PathBuf, training: TrainingOverrides) -> Cell {
        Cell {
            group: "warmup".to_owned(),
            task_file: file,
            task_name: "slide_bowl".to_owned(),
            variant: "zerobot".to_owned(),
            seed: 0,
            time_limit_s: None,
            training,
            evaluation: Evaluation::default(),
        }
    }

    #[test]
    fn a_group_replaces_only_the_sampler_keys_it_names() {
        let (plan, file) = slide_bowl();
        let sampler = |plan: &Plan| {
            let variant = plan.variants.iter().find(|v| v.name == "zerobot");
            variant
                .expect("zerobot variant")
                .train
                .action_space
                .sampler
                .clone()
        };
        let before = sampler(&plan);
        let training = TrainingOverrides {
            contact_sampler: SamplerOverrides {
                warmup_episodes: Some(before.warmup_episodes + 30),
                temperature: Some(before.temperature * 2.0),
                ..SamplerOverrides::default()
            },
            ..TrainingOverrides::default()
        };
        let after = sampler(&cell_plan(&plan, &cell(file.clone(), training)).expect("plan"));
        let zerobot = |plan: &Plan| {
            let variant = plan.variants.iter().find(|v| v.name == "zerobot");
            variant
                .expect("zerobot variant")
                .train
                .ppo
                .clone()
                .expect("PPO")
        };
        let ppo_before = zerobot(&plan);
        let training = TrainingOverrides {
            ppo: PpoOverrides {
                learning_rate: Some(ppo_before.learning_rate / 2.0),
                hidden: Some(vec![32]),
                ..PpoOverrides::default()
            },
            ..TrainingOverrides::default()
        };
        let changed = cell_plan(&plan, &cell(file.clone(), training.clone())).expect("plan");
        let ppo_after = zerobot(&changed);
        assert_eq!(ppo_after.learning_rate, ppo_before.learning_rate / 2.0);
        assert_eq!(ppo_after.hidden, [32]);
        assert_eq!(
            (ppo_after.epochs, ppo_after.clip, ppo_after.gamma),
            (ppo_before.epochs, ppo_before.clip, ppo_before.gamma)
        );
        // A CEM variant has no PPO to override: the cell says so instead of ignoring the keys.
        let cem = Cell {
            variant: "trajopt_rew".to_owned(),
            ..cell(file.clone(), training)
        };
        let refused = cell_plan(&plan, &cem).expect_err("refused");
        assert!(refused.contains("does not train with PPO"), "{refused}");
        assert_eq!(after.warmup_episodes, before.warmup_episodes + 30);
        assert_eq!(after.temperature, before.temperature * 2.0);
        let kept = |s: &zerobot_compiler::plan::SamplerConfig| {
            (s.candidates, s.uniform_k, s.warmup_k, s.contact_margin)
        };
        assert_eq!(kept(&after), kept(&before));
        // No override: the cell trains the task's own plan.
        let untouched = cell_plan(&plan, &cell(file, TrainingOverrides::default())).expect("plan");
        assert_eq!(untouched, plan);
    }
}
