//! Every command: `validate`, `compile`, `real2sim` (`compile.rs`), `sim`, `bench sim`,
//! `render`, `train`, `eval`, `sweep`, `report`, `export` and `act`. Those
//! that start from a task file compile it with the real2sim assets first (cached in the output
//! directory), exactly as `zerobot compile` does.

pub mod act;
pub mod bench;
pub mod compile;
pub mod export;
pub mod render;
pub mod rollout;
pub mod sim;
pub mod sweep;
pub mod train;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use zerobot_compiler::{Plan, write_plan};
use zerobot_runtime::EnvConfig;

use crate::cli::{Format, PathFlags};
use crate::commands::compile::{compile_with_assets, output_dir_for, report_failure};

/// A task compiled with its assets, its plan written, and one variant's env config.
pub struct Prepared {
    pub plan: Plan,
    pub plan_dir: PathBuf,
    pub config: EnvConfig,
    /// Wall time of the compile and asset build (short when the assets were cached).
    pub compile_seconds: f64,
}

/// Compiles `task` into `output` (default `build/<task stem>`) and picks `variant`. Problems
/// are printed here; the error is the exit status to return.
pub fn prepare(
    task: &Path,
    output: Option<&Path>,
    variant: &str,
    flags: &PathFlags,
) -> Result<Prepared, ExitCode> {
    prepare_with(task, output, variant, true, flags)
}

/// [`prepare`], optionally without the real2sim stage (an articulated scene builds without it).
pub fn prepare_with(
    task: &Path,
    output: Option<&Path>,
    variant: &str,
    assets: bool,
    flags: &PathFlags,
) -> Result<Prepared, ExitCode> {
    let plan_dir = output_dir_for(task, output);
    let file = task.display().to_string();
    let started = Instant::now();
    let (compiled, _) = compile_with_assets(task, &plan_dir, assets, flags).map_err(|error| {
        report_failure(&file, &error, Format::Text);
        ExitCode::FAILURE
    })?;
    if let Err(error) = write_plan(&compiled.plan, &plan_dir) {
        eprintln!(
            "error: cannot write the plan to {}: {error}",
            plan_dir.display()
        );
        return Err(ExitCode::FAILURE);
    }
    let config = EnvConfig::from_plan(&compiled.plan, &plan_dir, variant).map_err(|error| {
        eprintln!("error: {file}: {error}");
        ExitCode::FAILURE
    })?;
    Ok(Prepared {
        plan: compiled.plan,
        plan_dir,
        config,
        compile_seconds: started.elapsed().as_secs_f64(),
    })
}

/// The most parallel envs one process runs (the task format's bound on `training.envs` too).
pub const MAX_ENVS: usize = zerobot_spec::training::MAX_ENVS as usize;

/// `--envs`: a whole number from 1 to [`MAX_ENVS`].
pub(crate) fn envs_flag(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(n) if n > MAX_ENVS => Err(format!(
            "{n} envs is more than one process runs (at most {MAX_ENVS}); spread larger runs over a sweep's jobs"
        )),
        _ => count_flag(text, MAX_ENVS),
    }
}

/// A flag's whole number from 1 to `max`.
pub(crate) fn count_flag(text: &str, max: usize) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(n) if (1..=max).contains(&n) => Ok(n),
        _ => Err(format!(
            "must be a whole number from 1 to {max}, not `{text}`"
        )),
    }
}

/// Where a run's env count came from, for the message that refuses it.
pub(crate) enum EnvsFrom<'a> {
    /// A command-line flag (a usage error: exit status 2).
    Flag(&'static str),
    /// The task file's `training.envs` (or its default): a located diagnostic, exit status 1.
    Task(&'a Path),
    /// Somewhere else (a run directory, a sweep cell): a plain error.
    Other,
}

/// Refuses a run whose memory estimate exceeds what this machine (or its cgroup, or
/// `ZEROBOT_MEMORY_LIMIT`) gives it, before anything is allocated or written. Prints the
/// refusal; the error is the exit status.
pub(crate) fn check_memory(
    config: &EnvConfig,
    envs: usize,
    workload: zerobot_runtime::memory::Workload,
    from: EnvsFrom,
) -> Result<(), ExitCode> {
    use zerobot_runtime::memory;
    let limit = memory::limit().map_err(|message| {
        eprintln!("error: {message}");
        ExitCode::from(2)
    })?;
    let Err(too_large) = memory::check(memory::estimate(config, envs, workload), limit) else {
        return Ok(());
    };
    match from {
        EnvsFrom::Flag(flag) => {
            eprintln!("error: {flag} {envs}: {too_large}");
            Err(ExitCode::from(2))
        }
        EnvsFrom::Task(task) => {
            let file = task.display().to_string();
            let source = std::fs::read_to_string(task).unwrap_or_default();
            let span = zerobot_spec::load_task(&source)
                .ok()
                .and_then(|t| t.training.and_then(|t| t.envs).map(|e| e.span));
            let (message, help) = (too_large.summary(), too_large.advice());
            match span {
                Some(span) => {
                    let diagnostic = zerobot_spec::Diagnostic::new(
                        "cli::memory_limit",
                        span,
                        format!("this run does not fit in memory: {message}"),
                    )
                    .label("too many envs for this machine")
                    .help(help);
                    eprint!(
                        "{}",
                        crate::report::render_text(
                            &file,
                            &source,
                            &[diagnostic],
                            crate::commands::compile::color_stderr()
                        )
                    );
                }
                None => eprintln!(
                    "error: {file}: this run does not fit in memory: {message}\n  help: {help}"
                ),
            }
            Err(ExitCode::FAILURE)
        }
        EnvsFrom::Other => {
            eprintln!("error: this run does not fit in memory: {too_large}");
            Err(ExitCode::FAILURE)
        }
    }
}

/// The most threads (or jobs at once) one flag asks for.
pub const MAX_THREADS: usize = 1024;

/// `--threads`, `--jobs`: a whole number from 1 to [`MAX_THREADS`].
pub(crate) fn threads_flag(text: &str) -> Result<usize, String> {
    count_flag(text, MAX_THREADS)
}
