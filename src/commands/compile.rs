//! `zerobot validate`, `compile` and `real2sim`, and what every command that starts from a task
//! file shares: compiling it with its assets into a build directory, and reporting problems.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use zerobot_compiler::real2sim::stage::{MeshVariantReport, SourceProgress};
use zerobot_compiler::{
    CompileError, CompileOptions, Compiled, build_assets_with, compile_file, write_plan,
};

use crate::cli::{Format, PathFlags};
use crate::report::{render_text, to_json};

pub(crate) fn color_stderr() -> bool {
    std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none()
}

/// The task files named by the arguments, each with the root to check it against.
fn collect_tasks(paths: &[PathBuf], flags: &PathFlags) -> Result<Vec<(PathBuf, PathBuf)>, String> {
    let mut tasks = Vec::new();
    for path in paths {
        if path.is_dir() {
            let root = flags.root.clone().unwrap_or_else(|| path.clone());
            let mut found = Vec::new();
            find_yaml(path, &mut found, 0)
                .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            found.sort();
            if found.is_empty() {
                return Err(format!(
                    "{} holds no task files (*.yaml, *.yml)",
                    path.display()
                ));
            }
            tasks.extend(found.into_iter().map(|f| (f, root.clone())));
        } else {
            let root = flags
                .root
                .clone()
                .unwrap_or_else(|| path.parent().map(Path::to_path_buf).unwrap_or_default());
            tasks.push((path.clone(), root));
        }
    }
    Ok(tasks)
}

fn find_yaml(dir: &Path, found: &mut Vec<PathBuf>, depth: usize) -> std::io::Result<()> {
    if depth > 16 {
        return Ok(());
    }
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        if path.is_dir() {
            find_yaml(&path, found, depth + 1)?;
        } else if path.extension().is_some_and(|e| e == "yaml" || e == "yml") {
            found.push(path);
        }
    }
    Ok(())
}

fn options_for(root: PathBuf, flags: &PathFlags, plan_dir: Option<PathBuf>) -> CompileOptions {
    CompileOptions {
        root: Some(if root.as_os_str().is_empty() {
            PathBuf::from(".")
        } else {
            root
        }),
        allow_outside_root: flags.allow_outside_root,
        plan_dir,
    }
}

/// Prints a compile failure; returns the JSON diagnostics for `--format json`.
pub(crate) fn report_failure(
    file: &str,
    error: &CompileError,
    format: Format,
) -> Vec<serde_json::Value> {
    match error {
        CompileError::Unreadable { .. } => {
            if format == Format::Text {
                eprintln!("error: {error}");
            }
            vec![serde_json::json!({
                "file": file, "line": null, "column": null, "severity": "error",
                "code": "cli::unreadable", "message": error.to_string(), "label": "", "help": null,
            })]
        }
        CompileError::Invalid { text, diagnostics } => {
            if format == Format::Text {
                eprint!("{}", render_text(file, text, diagnostics, color_stderr()));
            }
            to_json(file, text, diagnostics)
        }
    }
}

/// Prints a sweep file's failure as [`report_failure`] prints a task's; returns the JSON.
fn report_sweep_failure(
    file: &str,
    error: &crate::sweep::grid::SweepError,
    format: Format,
) -> Vec<serde_json::Value> {
    use crate::sweep::grid::SweepError;
    match error {
        SweepError::Unreadable { .. } => {
            if format == Format::Text {
                eprintln!("error: {error}");
            }
            vec![serde_json::json!({
                "file": file, "line": null, "column": null, "severity": "error",
                "code": "cli::unreadable", "message": error.to_string(), "label": "", "help": null,
            })]
        }
        SweepError::Invalid { text, diagnostics } => {
            if format == Format::Text {
                eprint!("{}", render_text(file, text, diagnostics, color_stderr()));
            }
            to_json(file, text, diagnostics)
        }
    }
}

/// Checks task files and sweep files (a YAML file whose top level has the key `sweep`); a sweep
/// row shows the sweep's name and its number of cells.
pub(crate) fn validate(paths: &[PathBuf], format: Format, flags: &PathFlags) -> ExitCode {
    let tasks = match collect_tasks(paths, flags) {
        Ok(tasks) => tasks,
        Err(message) => {
            eprintln!("error: {message}");
            return ExitCode::from(2);
        }
    };
    let started = Instant::now();
    let mut rows = Vec::new();
    let mut all_json = Vec::new();
    let mut failed = 0usize;
    for (task, root) in &tasks {
        let file = task.display().to_string();
        let one = Instant::now();
        if crate::sweep::grid::is_sweep_file(task) {
            let row = match crate::sweep::grid::load_sweep_file(task) {
                Ok(loaded) => (
                    file,
                    "ok".to_owned(),
                    loaded.sweep.sweep.value,
                    loaded.cells.len(),
                    0,
                ),
                Err(error) => {
                    failed += 1;
                    let json = report_sweep_failure(&file, &error, format);
                    let problems = json.len();
                    all_json.extend(json);
                    (file, "error".to_owned(), "-".to_owned(), 0, problems)
                }
            };
            let elapsed_ms = one.elapsed().as_secs_f64() * 1e3;
            rows.push((row.0, row.1, row.2, row.3, row.4, elapsed_ms));
            continue;
        }
        let result = compile_file(task, &options_for(root.clone(), flags, None));
        let elapsed_ms = one.elapsed().as_secs_f64() * 1e3;
        match result {
            Ok(Compiled { plan, .. }) => {
                let variants: Vec<&str> = plan.variants.iter().map(|v| v.name.as_str()).collect();
                rows.push((
                    file,
                    "ok".to_owned(),
                    plan.task.name.clone(),
                    variants.len(),
                    0,
                    elapsed_ms,
                ));
            }
            Err(error) => {
                failed += 1;
                let json = report_failure(&file, &error, format);
                rows.push((
                    file,
                    "error".to_owned(),
                    "-".to_owned(),
                    0,
                    json.len(),
                    elapsed_ms,
                ));
                all_json.extend(json);
            }
        }
    }
    let total_ms = started.elapsed().as_secs_f64() * 1e3;
    match format {
        Format::Text => {
            let width = rows.iter().map(|r| r.0.len()).max().unwrap_or(4).max(4);
            let mut out = String::new();
            out.push_str(&format!(
                "{:<width$}  {:<6} {:<18} {:>8} {:>8} {:>9}\n",
                "FILE", "STATUS", "TASK", "VARIANTS", "PROBLEMS", "TIME"
            ));
            for (file, status, name, variants, problems, ms) in &rows {
                out.push_str(&format!("{file:<width$}  {status:<6} {name:<18} {variants:>8} {problems:>8} {ms:>7.1}ms\n"));
            }
            out.push_str(&format!(
                "{} task file(s): {} ok, {} with problems, in {:.1} ms\n",
                rows.len(),
                rows.len() - failed,
                failed,
                total_ms
            ));
            print!("{out}");
        }
        Format::Json => {
            let files: Vec<_> = rows
                .iter()
                .map(|(file, status, name, variants, problems, _)| {
                    serde_json::json!({"file": file, "ok": status == "ok", "task": name, "variants": variants, "problems": problems})
                })
                .collect();
            let doc =
                serde_json::json!({"ok": failed == 0, "files": files, "diagnostics": all_json});
            println!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
        }
    }
    let _ = std::io::stdout().flush();
    if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

/// `build/<task file stem>` unless an output directory is given.
pub(crate) fn output_dir_for(task: &Path, output: Option<&Path>) -> PathBuf {
    match output {
        Some(dir) => dir.to_path_buf(),
        None => {
            let stem = task
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "task".to_owned());
            build_root().join(stem)
        }
    }
}

/// Where a task's plan and assets go when no directory is given: `$ZEROBOT_BUILD_DIR`, else
/// `build/` in the working directory.
pub(crate) fn build_root() -> PathBuf {
    std::env::var_os("ZEROBOT_BUILD_DIR")
        .filter(|d| !d.is_empty())
        .map_or_else(|| PathBuf::from("build"), PathBuf::from)
}

/// Checks, lowers and (with `assets`) builds the real2sim assets of a task. The plan's relative
/// paths depend on where it goes, so the output directory is known before lowering.
pub(crate) fn compile_with_assets(
    task: &Path,
    output_dir: &Path,
    assets: bool,
    flags: &PathFlags,
) -> Result<(Compiled, Vec<MeshVariantReport>), CompileError> {
    let root = flags
        .root
        .clone()
        .unwrap_or_else(|| task.parent().map(Path::to_path_buf).unwrap_or_default());
    let options = options_for(root, flags, Some(output_dir.to_path_buf()));
    let mut compiled = compile_file(task, &options)?;
    let reports = if assets {
        // One line per mesh source actually fitted (cached ones take milliseconds): the slow
        // part of a first compile, in a log as on a terminal.
        let report = |p: &SourceProgress| {
            if !p.cached && !p.failed {
                eprintln!(
                    "real2sim: {} fitted in {:.1} s ({}/{})",
                    p.source, p.seconds, p.done, p.total
                );
            }
        };
        // The generator setting is read here, at the edge, from the environment and the config
        // file; the compiler is handed it.
        let generator = zerobot_compiler::real2sim::generator::find_setting();
        build_assets_with(&mut compiled, output_dir, Some(&report), &generator)?
    } else {
        Vec::new()
    };
    // Warnings go to stderr with their snippets whatever the format (stdout stays parseable).
    if !compiled.warnings.is_empty() {
        eprint!(
            "{}",
            render_text(
                &task.display().to_string(),
                &compiled.source,
                &compiled.warnings,
                color_stderr()
            )
        );
    }
    Ok((compiled, reports))
}

pub(crate) fn compile(
    task: &Path,
    output: Option<&Path>,
    format: Format,
    assets: bool,
    flags: &PathFlags,
) -> ExitCode {
    let output_dir = output_dir_for(task, output);
    let file = task.display().to_string();
    let result =
        compile_with_assets(task, &output_dir, assets, flags).map(|(compiled, _)| compiled);
    let compiled = match result {
        Ok(compiled) => compiled,
        Err(error) => {
            let json = report_failure(&file, &error, format);
            if format == Format::Json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(
                        &serde_json::json!({"ok": false, "diagnostics": json})
                    )
                    .unwrap_or_default()
                );
            }
            return ExitCode::FAILURE;
        }
    };
    match write_plan(&compiled.plan, &output_dir) {
        Ok(path) => {
            let variants: Vec<&str> = compiled
                .plan
                .variants
                .iter()
                .map(|v| v.name.as_str())
                .collect();
            match format {
                Format::Text => println!(
                    "compiled {} → {} ({} variant(s): {})",
                    file,
                    path.display(),
                    variants.len(),
                    variants.join(", ")
                ),
                Format::Json => println!(
                    "{}",
                    serde_json::to_string_pretty(&serde_json::json!({"ok": true, "plan": path.display().to_string(), "variants": variants, "diagnostics": to_json(&file, &compiled.source, &compiled.warnings)}))
                        .unwrap_or_default()
                ),
            }
            ExitCode::SUCCESS
        }
        Err(error) => {
            eprintln!(
                "error: cannot write the plan to {}: {error}",
                output_dir.display()
            );
            ExitCode::FAILURE
        }
    }
}

pub(crate) fn real2sim(
    task: &Path,
    output: Option<&Path>,
    json: bool,
    flags: &PathFlags,
) -> ExitCode {
    let output_dir = output_dir_for(task, output);
    let file = task.display().to_string();
    let format = if json { Format::Json } else { Format::Text };
    let (compiled, reports) = match compile_with_assets(task, &output_dir, true, flags) {
        Ok(done) => done,
        Err(error) => {
            let diagnostics = report_failure(&file, &error, format);
            if json {
                println!(
                    "{}",
                    serde_json::json!({"ok": false, "diagnostics": diagnostics})
                );
            }
            return ExitCode::FAILURE;
        }
    };
    let report_path = output_dir.join("real2sim").join("report.json");
    let text = serde_json::to_string_pretty(&reports).unwrap_or_default() + "\n";
    if let Err(error) = std::fs::write(&report_path, text) {
        eprintln!("error: cannot write {}: {error}", report_path.display());
        return ExitCode::FAILURE;
    }
    if json {
        for report in &reports {
            let variant = report
                .variants
                .first()
                .cloned()
                .unwrap_or_else(|| "reference".to_owned());
            let line = serde_json::json!({
                "variant": variant,
                "variants": report.variants,
                "source": report.source,
                "scale": report.scale,
                "world_from_object": report.world_from_object,
                "fitness": report.fitness,
                "rmse": report.rmse,
                "runner_up_gap": report.runner_up_gap,
                "scale_error_rel": report.scale_error_rel,
                "chamfer_m": report.chamfer_m,
                "hulls": report.hulls,
                "triangles": report.triangles,
                "input_mesh": report.input_mesh,
                "mesh": report.mesh,
                "report_png": report.report_png,
                "cached": report.cached,
                "seconds": report.seconds,
            });
            println!("{line}");
        }
    } else {
        println!(
            "{:<30} {:>8} {:>8} {:>8} {:>6} {:>9} {:>11} {:>6} {:>9}",
            "SOURCE",
            "SCALE",
            "FITNESS",
            "RMSE mm",
            "GAP",
            "SIZE ERR",
            "CHAMFER mm",
            "HULLS",
            "TIME"
        );
        for r in &reports {
            let opt =
                |v: Option<f64>, k: f64| v.map_or("-".to_owned(), |x| format!("{:.2}", x * k));
            println!(
                "{:<30} {:>8.4} {:>8.3} {:>8.2} {:>6} {:>8}% {:>11} {:>6} {:>7.0}ms{}",
                r.source,
                r.scale,
                r.fitness,
                r.rmse * 1e3,
                opt(r.runner_up_gap, 1.0),
                opt(r.scale_error_rel, 100.0),
                opt(r.chamfer_m, 1e3),
                r.hulls,
                r.seconds * 1e3,
                if r.cached { " (cached)" } else { "" }
            );
        }
        println!(
            "report and pictures: {}",
            output_dir.join("real2sim").display()
        );
    }
    if let Err(error) = write_plan(&compiled.plan, &output_dir) {
        eprintln!(
            "error: cannot write the plan to {}: {error}",
            output_dir.display()
        );
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}
