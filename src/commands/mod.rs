//! The runtime's commands: `sim`, `bench sim` and `render`. Each compiles its task with the
//! real2sim assets first (cached in the output directory), exactly as `zerobot compile` does.

pub mod bench;
pub mod render;
pub mod sim;
pub mod sweep;
pub mod train;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use zerobot_compiler::{Plan, write_plan};
use zerobot_runtime::EnvConfig;

use crate::cli::{Format, PathFlags, compile_with_assets, output_dir_for, report_failure};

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
