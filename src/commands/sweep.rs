//! `zerobot sweep` and `zerobot report`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::sweep::grid::Cell;
use crate::sweep::run::{
    LocalExecutor, SweepDirInfo, prepare_builds, run_cell, run_local, write_results,
};

#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    /// The sweep file.
    #[arg(required = true)]
    pub sweep: Option<PathBuf>,
    /// The sweep directory. Default: runs/sweeps/<sweep name>.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Runs at once (default: the sweep file's `executor.jobs`, else 1).
    #[arg(long, value_parser = crate::commands::threads_flag)]
    pub jobs: Option<usize>,
    /// Threads per run (default: the sweep file's `executor.threads_per_job`, else the
    /// machine's cores / jobs).
    #[arg(long, value_parser = crate::commands::threads_flag)]
    pub threads: Option<usize>,
    /// List the cells and what is done, run nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Where the runs go (default: the sweep file's `executor.kind`, else local).
    #[arg(long, value_enum)]
    pub executor: Option<ExecutorArg>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ExecutorArg {
    /// Child processes on this machine.
    Local,
    /// One Slurm job array of the unfinished cells (`sbatch --array`).
    Slurm,
}

#[derive(Debug, clap::Subcommand)]
pub enum SweepAction {
    /// Run one cell of a sweep directory (what `zerobot sweep` starts for each cell).
    RunOne {
        /// The sweep directory.
        dir: PathBuf,
        /// The cell's id, `<group>/<task>-<variant>-s<seed>`.
        #[arg(long)]
        cell: String,
        #[arg(long, value_parser = crate::commands::threads_flag)]
        threads: Option<usize>,
    },
    /// Done / running / pending / failed per cell (from the results, the locks and Slurm's
    /// squeue/sacct where Slurm is there); failed cells show the end of their log.
    Status {
        /// The sweep directory.
        dir: PathBuf,
    },
}

#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// A sweep directory (holding results.jsonl), or a results.jsonl file.
    pub dir: PathBuf,
    /// Where the figures and report.md go. Default: DIR/report.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

fn fail(message: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {message}");
    ExitCode::FAILURE
}

fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The sweep file's cells, or its diagnostics printed (exit 1).
fn load(sweep: &Path) -> Result<(String, crate::sweep::grid::Executor, Vec<Cell>), ExitCode> {
    crate::sweep::grid::load_cells(sweep).map_err(|()| ExitCode::FAILURE)
}

pub fn sweep(args: &SweepArgs) -> ExitCode {
    match &args.action {
        Some(SweepAction::RunOne { dir, cell, threads }) => return run_one(dir, cell, *threads),
        Some(SweepAction::Status { dir }) => return status(dir),
        None => {}
    }
    let Some(sweep) = &args.sweep else {
        return fail("give a sweep file");
    };
    let (name, executor, cells) = match load(sweep) {
        Ok(loaded) => loaded,
        Err(code) => return code,
    };
    let dir = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join("sweeps").join(&name));
    let slurm = match args.executor {
        Some(kind) => kind == ExecutorArg::Slurm,
        None => executor.slurm,
    };
    let jobs = args.jobs.or(executor.jobs).unwrap_or(1).max(1);
    let threads = args
        .threads
        .or(executor.threads_per_job)
        .unwrap_or_else(|| if slurm { 2 } else { (cores() / jobs).max(1) })
        .max(1);
    if !slurm && jobs * threads > cores() {
        eprintln!(
            "warning: {jobs} jobs × {threads} threads > {} cores: runs will share cores and their wall-clock times will not be comparable",
            cores()
        );
    }
    if args.dry_run {
        for cell in &cells {
            let done = dir.join(cell.id()).join("record.json").is_file();
            println!("{} {}", if done { "done   " } else { "pending" }, cell.id());
        }
        println!("{} cells", cells.len());
        return ExitCode::SUCCESS;
    }
    if let Err(e) = std::fs::create_dir_all(&dir) {
        return fail(format!("cannot create {}: {e}", dir.display()));
    }
    let absolute = std::fs::canonicalize(sweep).unwrap_or_else(|_| sweep.clone());
    let info_path = dir.join("sweep.json");
    if let Ok(text) = std::fs::read_to_string(&info_path)
        && let Ok(previous) = serde_json::from_str::<SweepDirInfo>(&text)
        && previous.name != name
    {
        return fail(format!(
            "{} runs the sweep `{}` ({}), not `{name}`: choose another -o",
            dir.display(),
            previous.name,
            previous.sweep_file.display(),
        ));
    }
    let info = SweepDirInfo {
        sweep_file: absolute,
        name: name.clone(),
    };
    let text = serde_json::to_string_pretty(&info).unwrap_or_default() + "\n";
    if let Err(e) = zerobot_runtime::learn::train::write_atomic(&info_path, text.as_bytes()) {
        return fail(e);
    }
    let mut out = std::io::stdout();
    if let Err(e) = prepare_builds(&dir, &cells, &mut out) {
        return fail(e);
    }
    if slurm {
        let mut settings = executor.clone();
        settings.jobs = args.jobs.or(executor.jobs);
        if let Err(e) = write_results(&dir, &cells) {
            return fail(e);
        }
        return match crate::sweep::slurm::submit(&dir, &name, &cells, &settings, threads, &mut out)
        {
            Ok(_) => {
                println!(
                    "follow it with `zerobot sweep status {}`; run this command again after a failure or a cancel to resubmit what is unfinished",
                    dir.display()
                );
                ExitCode::SUCCESS
            }
            Err(e) => fail(e),
        };
    }
    match run_local(
        &dir,
        &cells,
        LocalExecutor {
            jobs,
            threads_per_job: threads,
        },
        &mut out,
    ) {
        Ok(0) => ExitCode::SUCCESS,
        Ok(failed) => fail(format!("{failed} cell(s) failed; rerun to retry them")),
        Err(e) => fail(e),
    }
}

/// `DIR/sweep.json`: which sweep file a sweep directory runs.
fn read_dir_info(dir: &Path) -> Result<SweepDirInfo, String> {
    let path = dir.join("sweep.json");
    std::fs::read_to_string(&path)
        .map_err(|e| e.to_string())
        .and_then(|t| serde_json::from_str(&t).map_err(|e| e.to_string()))
        .map_err(|e| format!("{}: {e} (is this a sweep directory?)", path.display()))
}

fn run_one(dir: &Path, id: &str, threads: Option<usize>) -> ExitCode {
    let info = match read_dir_info(dir) {
        Ok(info) => info,
        Err(e) => return fail(e),
    };
    let (name, _, cells) = match load(&info.sweep_file) {
        Ok(loaded) => loaded,
        Err(code) => return code,
    };
    let Some(cell) = cells.iter().find(|c| c.id() == id) else {
        return fail(format!("{} has no cell `{id}`", info.sweep_file.display()));
    };
    match run_cell(dir, cell, &name, threads) {
        Ok(record) => {
            // Under Slurm no parent process collects the records: each run brings the results
            // file up to date (an atomic rewrite from every cell's record).
            if let Err(e) = write_results(dir, &cells) {
                eprintln!("warning: {e}");
            }
            println!(
                "{}: {}",
                cell.id(),
                serde_json::to_string(&record).unwrap_or_default()
            );
            ExitCode::SUCCESS
        }
        Err(e) => fail(e),
    }
}

pub fn report(args: &ReportArgs) -> ExitCode {
    let (dir, results) = if args.dir.is_file() {
        (
            args.dir.parent().map(Path::to_path_buf).unwrap_or_default(),
            args.dir.clone(),
        )
    } else {
        (args.dir.clone(), args.dir.join("results.jsonl"))
    };
    if !results.is_file() {
        return fail(format!(
            "{} does not exist (a sweep writes it as its runs finish)",
            results.display()
        ));
    }
    // A sweep directory's results are first brought up to date with its finished runs.
    if let Ok(info) = read_dir_info(&dir)
        && let Ok((_, _, cells)) = crate::sweep::grid::load_cells(&info.sweep_file)
    {
        let _ = write_results(&dir, &cells);
    }
    let (records, skipped) = match crate::sweep::results::read(&results) {
        Ok(read) => read,
        Err(e) => return fail(format!("cannot read {}: {e}", results.display())),
    };
    for (line, reason) in &skipped {
        eprintln!("warning: {}:{line}: skipped: {reason}", results.display());
    }
    let out = args.output.clone().unwrap_or_else(|| dir.join("report"));
    match crate::sweep::report::write_report(&records, skipped.len(), &out) {
        Ok(summary) => {
            println!(
                "{} run(s) → {} ({})",
                records.len(),
                out.display(),
                summary
                    .files
                    .iter()
                    .map(|f| f
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            ExitCode::SUCCESS
        }
        Err(e) => fail(e),
    }
}

fn status(dir: &Path) -> ExitCode {
    let info = match read_dir_info(dir) {
        Ok(info) => info,
        Err(e) => return fail(e),
    };
    let (_, _, cells) = match load(&info.sweep_file) {
        Ok(loaded) => loaded,
        Err(code) => return code,
    };
    let _ = write_results(dir, &cells);
    let states = crate::sweep::slurm::cell_states(dir, &cells);
    let mut counts = std::collections::BTreeMap::new();
    for (cell, (state, detail)) in cells.iter().zip(&states) {
        *counts.entry(*state).or_insert(0usize) += 1;
        println!(
            "{:<12} {}{}",
            state.as_str(),
            cell.id(),
            detail.as_ref().map_or(String::new(), |d| format!(" ({d})"))
        );
        if *state == crate::sweep::slurm::CellState::Failed {
            for line in crate::sweep::slurm::log_tail(dir, cell, 5).lines() {
                println!("             | {line}");
            }
        }
    }
    let summary: Vec<String> = counts
        .iter()
        .map(|(state, n)| format!("{n} {}", state.as_str()))
        .collect();
    println!("{} cells: {}", cells.len(), summary.join(", "));
    ExitCode::SUCCESS
}
