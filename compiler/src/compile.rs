//! From a task file on disk to a plan on disk.

use std::path::{Path, PathBuf};

use zerobot_spec::{Diagnostic, Span};

use crate::files::{PathPolicy, relative_path};
use crate::lower::lower_task;
use crate::lower::variants::LowerInput;
use crate::plan::Plan;
use crate::real2sim::generator::{FoundSetting, GeneratorError, find_setting};
use crate::real2sim::stage::{MeshVariantReport, SourceProgress, StageInput, run_stage};

#[derive(Debug, Clone, Default)]
pub struct CompileOptions {
    /// The task library's root; paths must stay inside it. Default: the task file's directory.
    pub root: Option<PathBuf>,
    pub allow_outside_root: bool,
    /// Where `plan.json` will be written (for relative paths in the plan). Default: the task
    /// file's directory.
    pub plan_dir: Option<PathBuf>,
}

/// A compiled task: its plan, the text it came from, and what the asset stage needs.
#[derive(Debug, Clone)]
pub struct Compiled {
    pub plan: Plan,
    pub source: String,
    pub task: zerobot_spec::TaskFile,
    /// The task file's directory (absolute): plan paths are relative to it.
    pub task_dir: PathBuf,
    /// Problems that do not stop the compile, in file order (shown like errors, exit status 0).
    pub warnings: Vec<Diagnostic>,
}

/// Runs the real2sim stage into `out_dir` (the plan's directory) and fills the plan's assets;
/// the image-to-3D generator, when the task asks for one, as the environment and the config
/// file set it ([`find_setting`]).
pub fn build_assets(
    compiled: &mut Compiled,
    out_dir: &Path,
) -> Result<Vec<MeshVariantReport>, CompileError> {
    build_assets_with(compiled, out_dir, None, &find_setting())
}

/// [`build_assets`] with the generator setting given, and `progress` told of every mesh source
/// as its fit finishes.
pub fn build_assets_with(
    compiled: &mut Compiled,
    out_dir: &Path,
    progress: Option<&(dyn Fn(&SourceProgress) + Sync)>,
    generator: &Result<FoundSetting, GeneratorError>,
) -> Result<Vec<MeshVariantReport>, CompileError> {
    std::fs::create_dir_all(out_dir).map_err(|e| CompileError::Unreadable {
        path: out_dir.to_owned(),
        reason: format!("cannot create the output directory: {e}"),
    })?;
    let input = StageInput {
        task: &compiled.task,
        task_dir: &compiled.task_dir,
        out_dir,
        progress,
        generator,
    };
    let source = compiled.source.clone();
    let widen = move |diagnostics: &mut Vec<Diagnostic>| {
        for d in diagnostics.iter_mut() {
            d.span = zerobot_spec::load::widen_flow(&source, d.span);
        }
        zerobot_spec::diagnostic::sort_diagnostics(diagnostics);
    };
    let staged = run_stage(&mut compiled.plan, &input).map_err(|mut diagnostics| {
        widen(&mut diagnostics);
        CompileError::Invalid {
            text: compiled.source.clone(),
            diagnostics,
        }
    })?;
    compiled.warnings.extend(staged.warnings);
    widen(&mut compiled.warnings);
    Ok(staged.reports)
}

/// Why a task file did not compile.
#[derive(Debug, thiserror::Error)]
pub enum CompileError {
    /// The task file itself could not be read.
    #[error("cannot read the task file {path}: {reason}")]
    Unreadable { path: PathBuf, reason: String },
    /// The task file has problems; `text` is its content, for rendering them.
    #[error("the task file has {} problem(s)", diagnostics.len())]
    Invalid {
        text: String,
        diagnostics: Vec<Diagnostic>,
    },
}

/// Reads, checks and lowers a task file.
pub fn compile_file(path: &Path, options: &CompileOptions) -> Result<Compiled, CompileError> {
    let unreadable = |reason: String| CompileError::Unreadable {
        path: path.to_owned(),
        reason,
    };
    let metadata = std::fs::metadata(path).map_err(|e| unreadable(e.to_string()))?;
    if metadata.is_dir() {
        return Err(unreadable("it is a directory".to_owned()));
    }
    if metadata.len() > zerobot_spec::MAX_TASK_FILE_BYTES as u64 {
        let diagnostic = Diagnostic::new(
            "spec::file_too_large",
            Span::file_start(),
            format!(
                "the task file is {} bytes; task files are limited to {} bytes",
                metadata.len(),
                zerobot_spec::MAX_TASK_FILE_BYTES
            ),
        )
        .label("file starts here")
        .help("a task file is a short YAML document; put meshes and images in their own files");
        return Err(CompileError::Invalid {
            text: String::new(),
            diagnostics: vec![diagnostic],
        });
    }
    let bytes = std::fs::read(path).map_err(|e| unreadable(e.to_string()))?;
    let source = match zerobot_spec::load::decode_task_text(&bytes) {
        Ok(text) => text.to_owned(),
        Err(diagnostic) => {
            return Err(CompileError::Invalid {
                text: String::from_utf8_lossy(&bytes).replace('\0', " "),
                diagnostics: vec![diagnostic],
            });
        }
    };
    let invalid = |source: &str, diagnostics| CompileError::Invalid {
        text: source.to_owned(),
        diagnostics,
    };
    let task = zerobot_spec::load_task(&source).map_err(|d| invalid(&source, d))?;

    let absolute = path.canonicalize().map_err(|e| unreadable(e.to_string()))?;
    let task_dir = absolute
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("/"));
    let root = match &options.root {
        Some(root) => root
            .canonicalize()
            .map_err(|e| unreadable(format!("the library root {}: {e}", root.display())))?,
        None => task_dir.clone(),
    };
    let plan_dir = match &options.plan_dir {
        Some(dir) => absolute_dir(dir)
            .map_err(|e| unreadable(format!("the output directory {}: {e}", dir.display())))?,
        None => task_dir.clone(),
    };
    let paths = PathPolicy {
        task_dir: task_dir.clone(),
        root,
        allow_outside_root: options.allow_outside_root,
    };
    let source_name = absolute
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let input = LowerInput {
        task: &task,
        source: &source,
        source_name,
        paths: &paths,
        base_dir: relative_path(&plan_dir, &task_dir),
    };
    let plan = lower_task(&input).map_err(|d| invalid(&source, d))?;
    Ok(Compiled {
        plan,
        source,
        task,
        task_dir,
        warnings: Vec::new(),
    })
}

/// The directory's absolute, canonical path; it need not exist yet (its parent must).
fn absolute_dir(dir: &Path) -> std::io::Result<PathBuf> {
    if let Ok(canonical) = dir.canonicalize() {
        return Ok(canonical);
    }
    let absolute = if dir.is_absolute() {
        dir.to_path_buf()
    } else {
        std::env::current_dir()?.join(dir)
    };
    let mut existing = absolute.as_path();
    let mut rest = Vec::new();
    while !existing.exists() {
        rest.push(
            existing
                .file_name()
                .map(|n| n.to_owned())
                .unwrap_or_default(),
        );
        existing = existing
            .parent()
            .ok_or_else(|| std::io::Error::other("no existing parent"))?;
    }
    let mut result = existing.canonicalize()?;
    for part in rest.into_iter().rev() {
        result.push(part);
    }
    Ok(result)
}

/// The plan as written to disk: pretty JSON with a final newline (byte-identical for the same
/// inputs).
pub fn plan_json(plan: &Plan) -> String {
    let mut text = serde_json::to_string_pretty(plan).unwrap_or_default();
    text.push('\n');
    text
}

/// Writes `DIR/plan.json` atomically (a temporary file in DIR, then a rename).
pub fn write_plan(plan: &Plan, dir: &Path) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    let target = dir.join("plan.json");
    zerobot_plan::files::write_atomic(&target, plan_json(plan).as_bytes())?;
    Ok(target)
}
