//! Paths a task file names: resolved against the task file, kept inside the library root, and
//! hashed into the plan's input list.

use std::path::{Component, Path, PathBuf};

use zerobot_spec::{Diagnostic, Sp};

use crate::inputs::content_hash;
use crate::plan::InputFile;

/// How paths in a task file are resolved.
#[derive(Debug, Clone)]
pub struct PathPolicy {
    /// The directory of the task file; relative paths start here.
    pub task_dir: PathBuf,
    /// Paths must stay inside this directory (canonical), unless `allow_outside_root`.
    pub root: PathBuf,
    pub allow_outside_root: bool,
}

/// A file named by the task, found on disk.
#[derive(Debug, Clone)]
pub struct ResolvedFile {
    /// The path as written in the task file, normalised (`./` and `a/../` folded).
    pub written: String,
    /// The path on disk.
    pub disk: PathBuf,
}

impl PathPolicy {
    /// Resolves a path written in the task file. Reports missing files, absolute paths and
    /// paths that leave the root at the path's span.
    pub fn resolve(&self, role: &str, path: &Sp<String>) -> Result<ResolvedFile, Diagnostic> {
        let written = path.value.trim();
        if written.is_empty() {
            return Err(Diagnostic::new(
                "compiler::empty_path",
                path.span,
                format!("`{role}` is an empty path"),
            )
            .label("empty")
            .help(
                "write a path relative to the task file, e.g. `assets/objects/bowl/generated.obj`",
            ));
        }
        let as_path = Path::new(written);
        if as_path.is_absolute() && !self.allow_outside_root {
            return Err(Diagnostic::new(
                "compiler::absolute_path",
                path.span,
                format!("`{role}` is an absolute path: `{written}`"),
            )
            .label("absolute")
            .help("write the path relative to the task file so the task library can move; or pass --allow-outside-root"));
        }
        let joined = self.task_dir.join(as_path);
        let disk = match joined.canonicalize() {
            Ok(disk) => disk,
            Err(error) => {
                let (code, what) = match error.kind() {
                    std::io::ErrorKind::NotFound => {
                        ("compiler::file_missing", "does not exist".to_owned())
                    }
                    _ => (
                        "compiler::file_unreadable",
                        format!("cannot be read: {error}"),
                    ),
                };
                return Err(Diagnostic::new(
                    code,
                    path.span,
                    format!("`{role}`: the file `{written}` {what}"),
                )
                .label(format!("looked for {}", joined.display()))
                .help("paths are relative to the task file's directory; check the spelling and that the file was generated (`cargo run --release -p zerobot-assetgen -- tasks/assets`)"));
            }
        };
        if !self.allow_outside_root && !disk.starts_with(&self.root) {
            return Err(Diagnostic::new(
                "compiler::path_outside_root",
                path.span,
                format!("`{role}`: `{written}` leaves the task library's root `{}`", self.root.display()),
            )
            .label("outside the library")
            .help("keep task assets inside the library (a task file must not reach other files), or pass --allow-outside-root"));
        }
        if disk.is_dir() {
            return Err(Diagnostic::new(
                "compiler::file_unreadable",
                path.span,
                format!("`{role}`: `{written}` is a directory, not a file"),
            )
            .label("a directory")
            .help("name the file itself"));
        }
        Ok(ResolvedFile {
            written: normalise(written),
            disk,
        })
    }
}

/// The file's entry in the plan's input list.
pub fn input_entry(
    role: &str,
    file: &ResolvedFile,
    span: zerobot_spec::Span,
) -> Result<InputFile, Diagnostic> {
    let unreadable = |error: std::io::Error| {
        Diagnostic::new(
            "compiler::file_unreadable",
            span,
            format!("`{role}`: cannot read `{}`: {error}", file.written),
        )
        .label("unreadable")
        .help("check the file's permissions")
    };
    let bytes = std::fs::metadata(&file.disk).map_err(unreadable)?.len();
    let blake3 = content_hash(&file.disk).map_err(unreadable)?;
    Ok(InputFile {
        role: role.to_owned(),
        path: file.written.clone(),
        bytes,
        blake3,
    })
}

/// Folds `.` and `dir/..` and uses `/` separators, so one file has one spelling in the plan.
pub fn normalise(path: &str) -> String {
    let mut parts: Vec<String> = Vec::new();
    for component in Path::new(path).components() {
        match component {
            Component::CurDir => {}
            Component::ParentDir => {
                if parts.last().is_some_and(|p| p != "..") {
                    parts.pop();
                } else {
                    parts.push("..".to_owned());
                }
            }
            Component::RootDir => parts.push(String::new()),
            Component::Prefix(p) => parts.push(p.as_os_str().to_string_lossy().into_owned()),
            Component::Normal(n) => parts.push(n.to_string_lossy().into_owned()),
        }
    }
    if parts.is_empty() {
        ".".to_owned()
    } else {
        parts.join("/")
    }
}

/// `to` relative to `from` (both absolute, canonical), with `/` separators.
pub fn relative_path(from: &Path, to: &Path) -> String {
    let from: Vec<_> = from.components().collect();
    let to: Vec<_> = to.components().collect();
    let common = from.iter().zip(&to).take_while(|(a, b)| a == b).count();
    let mut parts: Vec<String> = vec!["..".to_owned(); from.len() - common];
    parts.extend(
        to[common..]
            .iter()
            .map(|c| c.as_os_str().to_string_lossy().into_owned()),
    );
    if parts.is_empty() {
        ".".to_owned()
    } else {
        parts.join("/")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalise_folds_dots() {
        assert_eq!(normalise("./assets/../assets/a.obj"), "assets/a.obj");
        assert_eq!(normalise("../x/./y"), "../x/y");
    }

    #[test]
    fn relative_path_climbs_and_descends() {
        assert_eq!(
            relative_path(Path::new("/w/build/task"), Path::new("/w/tasks")),
            "../../tasks"
        );
        assert_eq!(
            relative_path(Path::new("/w/tasks"), Path::new("/w/tasks")),
            "."
        );
    }
}
