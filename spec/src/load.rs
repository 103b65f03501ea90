//! Loading a task file: bytes → text → YAML tree (checked against the schema) → [`TaskFile`].

use crate::diagnostic::{Diagnostic, sort_diagnostics};
use crate::node::{Node, NodeKind};
use crate::schema::task_schema;
use crate::span::Span;
use crate::task::TaskFile;
use crate::validate::validate;

/// Task files are short; anything larger is refused before it is parsed.
pub const MAX_TASK_FILE_BYTES: usize = 1024 * 1024;

/// Decodes the bytes of a task file as UTF-8 text, refusing huge or binary files.
pub fn decode_task_text(bytes: &[u8]) -> Result<&str, Diagnostic> {
    if bytes.len() > MAX_TASK_FILE_BYTES {
        return Err(Diagnostic::new(
            "spec::file_too_large",
            Span::file_start(),
            format!(
                "the task file is {} bytes; task files are limited to {} bytes",
                bytes.len(),
                MAX_TASK_FILE_BYTES
            ),
        )
        .label("file starts here")
        .help("a task file is a short YAML document; put meshes and images in their own files"));
    }
    match std::str::from_utf8(bytes) {
        Ok(text) => match text.find('\0') {
            Some(at) => Err(Diagnostic::new(
                "spec::not_text",
                Span::new(at, 1),
                "the task file contains a NUL byte: it is not a text file",
            )
            .label("NUL byte")
            .help("task files are UTF-8 YAML text")),
            None => Ok(text),
        },
        Err(error) => Err(Diagnostic::new(
            "spec::not_text",
            Span::new(error.valid_up_to(), 0),
            format!(
                "the task file is not UTF-8 text (invalid byte at offset {})",
                error.valid_up_to()
            ),
        )
        .label("invalid UTF-8 here")
        .help("save the task file as UTF-8 YAML text")),
    }
}

fn options() -> serde_saphyr::Options {
    serde_saphyr::options! {
        // Duplicates reach the tree, and the validator reports each of them with both places.
        duplicate_keys: serde_saphyr::options::DuplicateKeyPolicy::PassThrough,
        // `.nan` reaches the validator, which says which key holds it.
        non_finite_float_policy: serde_saphyr::options::NonFiniteFloatPolicy::PassThrough,
        with_snippet: false,
    }
}

/// Parses and checks a task file. On failure returns every problem found, in file order.
pub fn load_task(source: &str) -> Result<TaskFile, Vec<Diagnostic>> {
    let tree = parse_tree(source).map_err(|d| vec![d])?;
    if matches!(tree.kind, NodeKind::Null) {
        return Err(vec![
            Diagnostic::new(
                "spec::empty_file",
                Span::file_start(),
                "the task file is empty",
            )
            .label("nothing here")
            .help("start from one of the files in tasks/, e.g. tasks/slide_bowl.yaml"),
        ]);
    }
    let mut problems = validate(&tree, &task_schema());
    if !problems.is_empty() {
        for problem in &mut problems {
            problem.span = widen_flow(source, problem.span);
        }
        sort_diagnostics(&mut problems);
        return Err(problems);
    }
    serde_saphyr::from_str_with_options::<TaskFile>(source, options())
        .map_err(|error| vec![from_yaml_error(source, &error, "spec::invalid")])
}

/// The generic YAML tree of `source`, or the syntax error that prevents it.
pub fn parse_tree(source: &str) -> Result<Node, Diagnostic> {
    serde_saphyr::from_str_with_options::<Node>(source, options())
        .map_err(|error| from_yaml_error(source, &error, "spec::yaml_syntax"))
}

fn from_yaml_error(
    source: &str,
    error: &serde_saphyr::Error,
    default_code: &'static str,
) -> Diagnostic {
    let span = error
        .location()
        .map(|location| Span::from_location(&location, source))
        .filter(|span| span.offset <= source.len())
        .unwrap_or_default();
    let text = error.to_string();
    let first_line = text.lines().next().unwrap_or("invalid YAML").trim();
    // The location is shown by the renderer; drop the parser's own "at line L, column C …".
    let mut message = match first_line.find(" at line ") {
        Some(cut) => first_line[..cut].to_owned(),
        None => first_line.to_owned(),
    };
    let resource = message.starts_with("budget breached") || message.contains("recursion limit");
    if message.contains("recursive references") {
        message = "an alias refers to the node that contains it (a recursive alias)".to_owned();
    }
    let (code, help) = match error {
        _ if resource => (
            "spec::resource_limit",
            "the file is too deeply nested or expands too many aliases for a task file; write it out plainly",
        ),
        serde_saphyr::Error::MultipleDocuments { .. } => {
            message = "the file holds more than one YAML document".to_owned();
            (
                "spec::multiple_documents",
                "a task file holds one YAML document: remove the extra `---` section or split it into its own file",
            )
        }
        _ if default_code == "spec::yaml_syntax" => (
            "spec::yaml_syntax",
            "fix the YAML syntax here (indentation, a missing `:` or an unclosed bracket or quote)",
        ),
        _ => ("spec::invalid", "fix this value"),
    };
    // YAML indents with spaces only. The parser reports a tab in the indentation where it gave
    // up, often a line later or at the start of the next token: point at the tab itself.
    let mut span = span;
    if code == "spec::yaml_syntax" {
        if let Some(tab) = indentation_tab(source, span.offset) {
            span = tab;
            message = "a tab in the indentation: YAML indents with spaces only".to_owned();
        } else if message.contains("tab") {
            span = nearest_tab(source, span.offset).unwrap_or(span);
        }
    }
    let help = if message.starts_with("a tab in the indentation") {
        "replace the tab with spaces (indent nested keys by two spaces)"
    } else {
        help
    };
    let span = if span.len == 0 && span.offset < source.len() {
        Span::new(span.offset, next_char_len(source, span.offset))
    } else {
        span
    };
    Diagnostic::new(code, span, message)
        .label("here")
        .help(help)
}

/// The first tab in the leading whitespace of a line with content, on the lines up to the one
/// after `offset`'s (the parser stops at the token after the tab).
fn indentation_tab(source: &str, offset: usize) -> Option<Span> {
    let last_line = source[..offset.min(source.len())].matches('\n').count() + 1;
    let mut start = 0usize;
    for line in source.split_inclusive('\n').take(last_line + 1) {
        let content = line.trim_start_matches([' ', '\t']);
        let indent = &line[..line.len() - content.len()];
        let blank = content.trim().is_empty() || content.starts_with('#');
        if !blank && let Some(at) = indent.find('\t') {
            return Some(Span::new(start + at, 1));
        }
        start += line.len();
    }
    None
}

/// The first tab at or after the start of `offset`'s line, within three lines.
fn nearest_tab(source: &str, offset: usize) -> Option<Span> {
    let offset = offset.min(source.len());
    let line_start = source[..offset].rfind('\n').map_or(0, |i| i + 1);
    let window: usize = source[line_start..]
        .split_inclusive('\n')
        .take(3)
        .map(str::len)
        .sum();
    source[line_start..line_start + window]
        .find('\t')
        .map(|at| Span::new(line_start + at, 1))
}

fn next_char_len(source: &str, offset: usize) -> usize {
    source[offset..].chars().next().map_or(0, char::len_utf8)
}

/// A span on the opening `[` or `{` of a flow collection, widened to its closing bracket, so a
/// label underlines the whole `[1, 2, 3]`. Other spans are returned unchanged.
pub fn widen_flow(source: &str, span: Span) -> Span {
    let bytes = source.as_bytes();
    let Some(&open) = bytes.get(span.offset) else {
        return span;
    };
    if span.len > 1 || (open != b'[' && open != b'{') {
        return span;
    }
    let mut depth = 0usize;
    let mut quote: Option<u8> = None;
    for (i, &b) in bytes.iter().enumerate().skip(span.offset) {
        match quote {
            Some(q) if b == q => quote = None,
            Some(_) => {}
            None => match b {
                b'"' | b'\'' => quote = Some(b),
                b'[' | b'{' => depth += 1,
                b']' | b'}' => {
                    depth = depth.saturating_sub(1);
                    if depth == 0 {
                        return Span::new(span.offset, i + 1 - span.offset);
                    }
                }
                b'\n' if i - span.offset > 4096 => return span,
                _ => {}
            },
        }
    }
    span
}
