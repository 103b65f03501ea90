//! Lowering: a parsed task file → checked, defaults resolved → the plan. Every check reports
//! into one list, so a file's problems are all found in one run.

mod articulation;
mod goal;
mod object;
mod pose;
mod scene;
mod training;
pub mod variants;

use zerobot_spec::{Diagnostic, Sp, TaskFile};

use crate::files::{PathPolicy, ResolvedFile, input_entry};
use crate::plan::InputFile;

pub use variants::lower_task;

/// Collects problems and input files while a task is lowered.
pub(crate) struct Lowerer<'a> {
    pub source: &'a str,
    pub paths: &'a PathPolicy,
    pub problems: Vec<Diagnostic>,
    pub inputs: Vec<InputFile>,
}

impl<'a> Lowerer<'a> {
    pub fn new(source: &'a str, paths: &'a PathPolicy) -> Self {
        Self {
            source,
            paths,
            problems: Vec::new(),
            inputs: Vec::new(),
        }
    }

    pub fn report(&mut self, diagnostic: Diagnostic) {
        let span = zerobot_spec::load::widen_flow(self.source, diagnostic.span);
        self.problems.push(Diagnostic { span, ..diagnostic });
    }

    /// Resolves a file the task names and records it (with its hash) as a plan input.
    pub fn file(&mut self, role: &str, path: &Sp<String>) -> Option<ResolvedFile> {
        let resolved = match self.paths.resolve(role, path) {
            Ok(resolved) => resolved,
            Err(problem) => {
                self.report(problem);
                return None;
            }
        };
        match input_entry(role, &resolved, path.span) {
            Ok(entry) => {
                if !self.inputs.iter().any(|i| i.role == entry.role) {
                    self.inputs.push(entry);
                }
                Some(resolved)
            }
            Err(problem) => {
                self.report(problem);
                None
            }
        }
    }

    /// A value with its default, checking nothing (the schema checked ranges already).
    pub fn or<T: Copy>(value: &Option<Sp<T>>, default: T) -> T {
        value.as_ref().map_or(default, |v| v.value)
    }
}

/// Names are identifiers: they end up in file names and plan keys.
pub(crate) fn check_name(lowerer: &mut Lowerer, what: &str, name: &Sp<String>) {
    let valid = !name.value.is_empty()
        && name.value.len() <= 64
        && name
            .value
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        && name
            .value
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_lowercase());
    if !valid {
        lowerer.report(
            Diagnostic::new(
                "compiler::invalid_name",
                name.span,
                format!("{what} `{}` is not a valid name", name.value),
            )
            .label("not an identifier")
            .help("use lowercase letters, digits and `_`, starting with a letter (at most 64 characters), e.g. `slide_bowl`"),
        );
    }
}

/// Reports names that occur twice in a list.
pub(crate) fn check_unique_names<'n>(
    lowerer: &mut Lowerer,
    what: &str,
    names: impl IntoIterator<Item = &'n Sp<String>>,
) {
    let mut seen: Vec<&Sp<String>> = Vec::new();
    for name in names {
        if let Some(first) = seen.iter().find(|n| n.value == name.value) {
            lowerer.report(
                Diagnostic::new(
                    "compiler::duplicate_name",
                    name.span,
                    format!("two {what}s are named `{}`", name.value),
                )
                .label("used again here")
                .related(first.span, "first used here")
                .help(format!("give each {what} its own name")),
            );
        } else {
            seen.push(name);
        }
    }
}

pub(crate) fn check_version(lowerer: &mut Lowerer, task: &TaskFile) {
    if task.version.value != zerobot_spec::FORMAT_VERSION {
        lowerer.report(
            Diagnostic::new(
                "compiler::unsupported_version",
                task.version.span,
                format!(
                    "task format version {} is not supported; this zerobot reads version {}",
                    task.version.value,
                    zerobot_spec::FORMAT_VERSION
                ),
            )
            .label("unknown version")
            .help(format!(
                "write `version: {}` and check the file against docs/task-format.md",
                zerobot_spec::FORMAT_VERSION
            )),
        );
    }
}
