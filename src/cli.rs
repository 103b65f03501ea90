//! Commands: `validate`, `compile`, `schema`. Exit status: 0 success, 1 problems in the input,
//! 2 usage errors (clap).

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand, ValueEnum};
use zerobot_compiler::{CompileError, CompileOptions, Compiled, compile_file, write_plan};

use crate::report::{render_text, to_json};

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
        #[command(flatten)]
        path_flags: PathFlags,
    },
    /// Print the task format's JSON Schema (draft-07).
    Schema,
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
            path_flags,
        } => compile(&task, output.as_deref(), format, &path_flags),
        Command::Schema => {
            print!("{}", zerobot_spec::schema::task_schema_text());
            ExitCode::SUCCESS
        }
    }
}

fn color_stderr() -> bool {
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
fn report_failure(file: &str, error: &CompileError, format: Format) -> Vec<serde_json::Value> {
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

fn validate(paths: &[PathBuf], format: Format, flags: &PathFlags) -> ExitCode {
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

fn compile(task: &Path, output: Option<&Path>, format: Format, flags: &PathFlags) -> ExitCode {
    let root = flags
        .root
        .clone()
        .unwrap_or_else(|| task.parent().map(Path::to_path_buf).unwrap_or_default());
    // The plan's relative paths depend on where it goes, so the output is known before lowering;
    // the default `build/<name>` needs the name, so a first pass finds it.
    let output_dir = match output {
        Some(dir) => dir.to_path_buf(),
        None => {
            let stem = task
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "task".to_owned());
            PathBuf::from("build").join(stem)
        }
    };
    let file = task.display().to_string();
    let result = compile_file(task, &options_for(root, flags, Some(output_dir.clone())));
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
                    serde_json::to_string_pretty(&serde_json::json!({"ok": true, "plan": path.display().to_string(), "variants": variants, "diagnostics": []}))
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
