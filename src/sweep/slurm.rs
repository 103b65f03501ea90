//! The Slurm executor: a sweep's unfinished cells as one job array (`sbatch --array`), each array
//! task running one cell with the local executor's code path (`zerobot sweep run-one`), writing
//! into the same sweep directory on a shared filesystem.
//!
//! `DIR/slurm/` keeps what was submitted: `job-<k>.cells` (the cells of submission k, one id per
//! line, line i+1 for array task i), `job-<k>.sbatch` (the batch script) and `submissions.jsonl`
//! (one `{submission, job_id, cells}` per line). A resubmission asks Slurm (`squeue`) which of the
//! submitted array tasks are still pending or running and leaves those cells alone: no cell is
//! queued twice, and a cancelled or failed one is submitted again, resuming from its checkpoint.

use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde::{Deserialize, Serialize};

use crate::sweep::grid::{Cell, Executor};
use crate::sweep::run::run_dir;

/// One line of `DIR/slurm/submissions.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Submission {
    pub submission: usize,
    pub job_id: String,
    /// The cells, in array-task order.
    pub cells: Vec<String>,
}

/// What Slurm says of one array task.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TaskState {
    pub job_id: String,
    pub task: usize,
    /// `PENDING`, `RUNNING`, `COMPLETED`, `CANCELLED`, `FAILED`, `TIMEOUT`, ...
    pub state: String,
    /// The batch script the task runs (`squeue`'s command), where Slurm says it.
    pub script: Option<String>,
}

pub fn slurm_dir(dir: &Path) -> PathBuf {
    dir.join("slurm")
}

fn io_error(action: &str, path: &Path, e: impl std::fmt::Display) -> String {
    format!("cannot {action} {}: {e}", path.display())
}

/// Every submission made into `dir`, oldest first.
pub fn submissions(dir: &Path) -> Result<Vec<Submission>, String> {
    let path = slurm_dir(dir).join("submissions.jsonl");
    let text = match std::fs::read_to_string(&path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io_error("read", &path, e)),
    };
    Ok(text
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect())
}

/// Runs a Slurm command; its stdout, or why it failed.
fn run_slurm(program: &str, args: &[String]) -> Result<String, String> {
    let output = Command::new(program)
        .args(args)
        .output()
        .map_err(|e| format!("cannot run `{program}` (is Slurm installed here?): {e}"))?;
    if !output.status.success() {
        return Err(format!(
            "`{program} {}` failed ({}): {}",
            args.join(" "),
            output.status,
            String::from_utf8_lossy(&output.stderr).trim()
        ));
    }
    Ok(String::from_utf8_lossy(&output.stdout).into_owned())
}

/// The queued (pending or running) array tasks of `jobs`, from `squeue`, one per task (`-r`).
/// The whole queue is listed and filtered here: `squeue -j` refuses a list naming a job that has
/// left the queue.
pub fn queued(jobs: &[String]) -> Result<Vec<TaskState>, String> {
    if jobs.is_empty() {
        return Ok(Vec::new());
    }
    let out = run_slurm(
        "squeue",
        &["-h".into(), "-r".into(), "-o".into(), "%F %K %T %o".into()],
    )?;
    Ok(parse_queue(&out)
        .into_iter()
        .filter(|t| jobs.contains(&t.job_id))
        .collect())
}

/// `squeue -h -r -o '%F %K %T %o'`: job id, array task, state, then the command (the batch
/// script, which may hold spaces) to the end of the line.
pub fn parse_queue(text: &str) -> Vec<TaskState> {
    text.lines()
        .filter_map(|line| {
            let mut parts = line.trim().splitn(4, ' ');
            let job_id = parts.next()?.to_string();
            let task = parts.next()?.parse().ok()?;
            let state = parts.next()?.to_string();
            let script = parts.next().map(|s| s.trim().to_string());
            Some(TaskState {
                job_id,
                task,
                state,
                script,
            })
        })
        .collect()
}

/// The final states of `jobs`' array tasks from `sacct`, where Slurm keeps accounting; empty
/// when it does not.
pub fn accounted(jobs: &[String]) -> Vec<TaskState> {
    if jobs.is_empty() {
        return Vec::new();
    }
    let Ok(out) = run_slurm(
        "sacct",
        &[
            "-n".into(),
            "-P".into(),
            "-X".into(),
            "-j".into(),
            jobs.join(","),
            "-o".into(),
            "JobID,State".into(),
        ],
    ) else {
        return Vec::new();
    };
    out.lines()
        .filter_map(|line| {
            let (id, state) = line.split_once('|')?;
            let (job_id, task) = id.split_once('_')?;
            Some(TaskState {
                job_id: job_id.to_string(),
                task: task.parse().ok()?,
                state: state.split_whitespace().next()?.to_string(),
                script: None,
            })
        })
        .collect()
}

/// The cells of `dir` that Slurm still has queued, by id, with their state.
pub fn queued_cells(dir: &Path) -> Result<BTreeMap<String, String>, String> {
    let submitted = submissions(dir)?;
    let jobs: Vec<String> = submitted.iter().map(|s| s.job_id.clone()).collect();
    Ok(cells_in_queue(dir, &submitted, &queued(&jobs)?))
}

/// The cells of `submitted` among the queued `states`. A queued task is a submission's only when
/// it runs that submission's batch script too: a Slurm whose saved state was wiped numbers its
/// jobs from 1 again, and a job of someone else's that meets a recorded id is not this sweep's.
pub fn cells_in_queue(
    dir: &Path,
    submitted: &[Submission],
    states: &[TaskState],
) -> BTreeMap<String, String> {
    let canonical = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let mut cells = BTreeMap::new();
    for state in states {
        let Some(submission) = submitted.iter().find(|s| s.job_id == state.job_id) else {
            continue;
        };
        let script = slurm_dir(dir).join(format!("job-{}.sbatch", submission.submission));
        if let Some(runs) = &state.script
            && canonical(Path::new(runs)) != canonical(&script)
        {
            continue;
        }
        if let Some(cell) = submission.cells.get(state.task) {
            cells.insert(cell.clone(), state.state.clone());
        }
    }
    cells
}

/// Slurm's `--time` for a run: the sweep's `time_per_run_min`, else the training budget plus 30
/// minutes (building the envs, two evaluations, a resumed start).
fn time_minutes(executor: &Executor, cells: &[&Cell]) -> u32 {
    executor.time_per_run_min.unwrap_or_else(|| {
        let budget = cells
            .iter()
            .map(|c| c.time_limit_s.unwrap_or(400.0))
            .fold(0.0f64, f64::max);
        (budget / 60.0).ceil() as u32 + 30
    })
}

/// One submission's job array.
pub struct BatchJob<'a> {
    /// The sweep directory (absolute) and the `zerobot` binary the tasks run.
    pub dir: &'a Path,
    pub exe: &'a Path,
    /// The sweep's name.
    pub name: &'a str,
    pub submission: usize,
    /// Array tasks, CPUs each, minutes each.
    pub count: usize,
    pub threads: usize,
    pub minutes: u32,
}

/// The batch script of one submission.
pub fn batch_script(job: &BatchJob, executor: &Executor) -> String {
    let BatchJob {
        dir,
        exe,
        name,
        submission,
        count,
        threads,
        minutes,
    } = *job;
    let slurm = slurm_dir(dir);
    let cells = slurm.join(format!("job-{submission}.cells"));
    let throttle = executor.jobs.map_or(String::new(), |j| format!("%{j}"));
    let mut script = format!(
        "#!/bin/bash\n\
         # zerobot sweep `{name}`, submission {submission}: one array task per cell of {cells}.\n\
         #SBATCH --job-name=zerobot-{name}\n\
         #SBATCH --array=0-{last}{throttle}\n\
         #SBATCH --cpus-per-task={threads}\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --time={minutes}\n\
         #SBATCH --output={out}/job-{submission}-%a.out\n",
        cells = cells.display(),
        last = count.saturating_sub(1),
        out = slurm.display(),
    );
    if let Some(partition) = &executor.partition {
        script.push_str(&format!("#SBATCH --partition={partition}\n"));
    }
    if let Some(account) = &executor.account {
        script.push_str(&format!("#SBATCH --account={account}\n"));
    }
    for option in &executor.sbatch_options {
        script.push_str(&format!("#SBATCH {option}\n"));
    }
    script.push_str(&format!(
        "set -euo pipefail\n\
         cell=$(sed -n \"$((SLURM_ARRAY_TASK_ID + 1))p\" '{cells}')\n\
         mkdir -p '{dir}'/\"$cell\"\n\
         export RAYON_NUM_THREADS={threads}\n\
         exec '{exe}' sweep run-one '{dir}' --cell \"$cell\" --threads {threads} >> '{dir}'/\"$cell\"/log.txt 2>&1\n",
        cells = cells.display(),
        dir = dir.display(),
        exe = exe.display(),
    ));
    script
}

/// Submits the cells of `cells` that are neither done nor queued as one job array; returns the
/// submission, or `None` when there is nothing to submit.
pub fn submit(
    dir: &Path,
    name: &str,
    cells: &[Cell],
    executor: &Executor,
    threads: usize,
    out: &mut dyn Write,
) -> Result<Option<Submission>, String> {
    let dir = std::fs::canonicalize(dir).map_err(|e| io_error("find", dir, e))?;
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this program: {e}"))?;
    let queued = queued_cells(&dir)?;
    let done = |c: &Cell| run_dir(&dir, c).join("record.json").is_file();
    let todo: Vec<&Cell> = cells
        .iter()
        .filter(|c| !done(c) && !queued.contains_key(&c.id()))
        .collect();
    let finished = cells.iter().filter(|c| done(c)).count();
    let _ = writeln!(
        out,
        "{} cells: {} done, {} queued in Slurm, {} to submit",
        cells.len(),
        finished,
        queued.len(),
        todo.len()
    );
    if todo.is_empty() {
        return Ok(None);
    }
    let slurm = slurm_dir(&dir);
    std::fs::create_dir_all(&slurm).map_err(|e| io_error("create", &slurm, e))?;
    let number = submissions(&dir)?.len();
    let ids: Vec<String> = todo.iter().map(|c| c.id()).collect();
    let cells_path = slurm.join(format!("job-{number}.cells"));
    std::fs::write(&cells_path, ids.join("\n") + "\n")
        .map_err(|e| io_error("write", &cells_path, e))?;
    let script = batch_script(
        &BatchJob {
            dir: &dir,
            exe: &exe,
            name,
            submission: number,
            count: ids.len(),
            threads,
            minutes: time_minutes(executor, &todo),
        },
        executor,
    );
    let script_path = slurm.join(format!("job-{number}.sbatch"));
    std::fs::write(&script_path, script).map_err(|e| io_error("write", &script_path, e))?;
    let job_id = run_slurm(
        "sbatch",
        &["--parsable".into(), script_path.display().to_string()],
    )?
    .trim()
    .split(';')
    .next()
    .unwrap_or_default()
    .to_string();
    if job_id.is_empty() {
        return Err("sbatch printed no job id".into());
    }
    let submission = Submission {
        submission: number,
        job_id: job_id.clone(),
        cells: ids,
    };
    let ledger = slurm.join("submissions.jsonl");
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&ledger)
        .map_err(|e| io_error("open", &ledger, e))?;
    let line = serde_json::to_string(&submission).map_err(|e| e.to_string())? + "\n";
    file.write_all(line.as_bytes())
        .map_err(|e| io_error("write", &ledger, e))?;
    let _ = writeln!(
        out,
        "submitted job array {job_id} ({} task(s), {threads} CPU(s) each; script {})",
        submission.cells.len(),
        script_path.display()
    );
    Ok(Some(submission))
}

/// Where a cell stands, for `zerobot sweep status`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum CellState {
    Done,
    Running,
    Pending,
    Failed,
    NotStarted,
}

impl CellState {
    pub fn as_str(self) -> &'static str {
        match self {
            CellState::Done => "done",
            CellState::Running => "running",
            CellState::Pending => "pending",
            CellState::Failed => "failed",
            CellState::NotStarted => "not started",
        }
    }
}

/// The state of every cell: done from its `record.json`; running or pending from Slurm's queue
/// (or, for the local executor, from a lock whose process is alive); failed when it has a log but
/// neither a record nor a place in a queue (with Slurm's final state where `sacct` knows it).
pub fn cell_states(dir: &Path, cells: &[Cell]) -> Vec<(CellState, Option<String>)> {
    let queued = queued_cells(dir).unwrap_or_default();
    let submitted = submissions(dir).unwrap_or_default();
    let jobs: Vec<String> = submitted.iter().map(|s| s.job_id.clone()).collect();
    let finals = accounted(&jobs);
    let last_final = |id: &str| -> Option<String> {
        submitted.iter().rev().find_map(|s| {
            let task = s.cells.iter().position(|c| c == id)?;
            finals
                .iter()
                .find(|f| f.job_id == s.job_id && f.task == task)
                .map(|f| f.state.clone())
        })
    };
    let alive = |run: &Path| {
        std::fs::read_to_string(run.join("lock"))
            .ok()
            .map(|pid| pid.trim().to_string())
            .is_some_and(|pid| !pid.is_empty() && Path::new("/proc").join(pid).exists())
    };
    cells
        .iter()
        .map(|cell| {
            let run = run_dir(dir, cell);
            if run.join("record.json").is_file() {
                return (CellState::Done, None);
            }
            match queued.get(&cell.id()).map(String::as_str) {
                Some("RUNNING" | "COMPLETING") => return (CellState::Running, None),
                Some(state) => return (CellState::Pending, Some(state.to_string())),
                None => {}
            }
            if alive(&run) {
                return (CellState::Running, None);
            }
            if run.join("log.txt").is_file() {
                (CellState::Failed, last_final(&cell.id()))
            } else {
                (CellState::NotStarted, None)
            }
        })
        .collect()
}

/// The last `lines` lines of a cell's log.
pub fn log_tail(dir: &Path, cell: &Cell, lines: usize) -> String {
    let text = std::fs::read_to_string(run_dir(dir, cell).join("log.txt")).unwrap_or_default();
    let all: Vec<&str> = text.lines().collect();
    all[all.len().saturating_sub(lines)..].join("\n")
}

/// The distinct job ids submitted into `dir`.
pub fn job_ids(dir: &Path) -> BTreeSet<String> {
    submissions(dir)
        .unwrap_or_default()
        .into_iter()
        .map(|s| s.job_id)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep_dir(root: &Path) -> PathBuf {
        let dir = root.join("a sweep");
        std::fs::create_dir_all(slurm_dir(&dir)).expect("mkdir");
        std::fs::write(slurm_dir(&dir).join("job-1.sbatch"), "#!/bin/bash\n").expect("write");
        dir
    }

    fn submitted() -> Vec<Submission> {
        vec![Submission {
            submission: 1,
            job_id: "7".into(),
            cells: vec!["default/a-zerobot-s0".into(), "default/b-zerobot-s0".into()],
        }]
    }

    #[test]
    fn a_queued_task_counts_for_the_submission_whose_script_it_runs() {
        let root = tempfile::tempdir().expect("tempdir");
        let dir = sweep_dir(root.path());
        let script = slurm_dir(&dir).join("job-1.sbatch");
        let listing = format!(
            "7 0 RUNNING {s}\n7 1 PENDING {s}\n8 0 RUNNING /x/job-1.sbatch\n",
            s = script.display()
        );
        let states = parse_queue(&listing);
        assert_eq!(
            states[1].script.as_deref(),
            Some(&*script.display().to_string())
        );
        let cells = cells_in_queue(&dir, &submitted(), &states);
        let expected: BTreeMap<String, String> = [
            ("default/a-zerobot-s0".to_string(), "RUNNING".to_string()),
            ("default/b-zerobot-s0".to_string(), "PENDING".to_string()),
        ]
        .into();
        assert_eq!(cells, expected);

        // The same directory reached through a symlink is the same sweep.
        let link = root.path().join("link");
        std::os::unix::fs::symlink(&dir, &link).expect("symlink");
        assert_eq!(cells_in_queue(&link, &submitted(), &states), expected);
    }

    #[test]
    fn a_job_that_reuses_a_recorded_id_with_another_script_is_not_the_sweeps() {
        let root = tempfile::tempdir().expect("tempdir");
        let dir = sweep_dir(root.path());
        // A Slurm whose state was wiped numbers from 1 again: job 7 is now another sweep's.
        let listing = "7 0 RUNNING /elsewhere/sweep/slurm/job-1.sbatch\n7 1 PENDING /elsewhere/sweep/slurm/job-1.sbatch\n";
        let cells = cells_in_queue(&dir, &submitted(), &parse_queue(listing));
        assert!(cells.is_empty(), "{cells:?}");
    }
}
