//! The diagnostic codes in the docs and in the code are the same set: every code a source file
//! raises (a string literal like `"compiler::quaternion_norm"`) is documented in
//! docs/task-format.md or docs/sweeps.md, and every code those pages name is raised somewhere.

mod common;

use std::collections::BTreeSet;
use std::path::Path;

use common::ROOT;

const PREFIXES: [&str; 5] = ["spec", "compiler", "cli", "sweep", "report"];

/// Every `prefix::name` in `text` that is preceded by `open` and followed by `close`.
fn codes_in(text: &str, open: char, close: char) -> BTreeSet<String> {
    let mut found = BTreeSet::new();
    for (at, _) in text.match_indices(open) {
        let rest = &text[at + open.len_utf8()..];
        let Some(end) = rest.find(close) else {
            continue;
        };
        let candidate = &rest[..end];
        let Some((prefix, name)) = candidate.split_once("::") else {
            continue;
        };
        let is_name = !name.is_empty()
            && name
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
        if PREFIXES.contains(&prefix) && is_name {
            found.insert(candidate.to_owned());
        }
    }
    found
}

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The source of `path` without its `#[cfg(test)] mod tests` (tests name codes to check them).
fn without_tests(text: &str) -> &str {
    text.find("#[cfg(test)]\nmod tests")
        .map_or(text, |at| &text[..at])
}

#[test]
fn every_code_raised_is_documented_and_every_documented_code_is_raised() {
    let root = Path::new(ROOT);
    let mut files = Vec::new();
    for dir in ["spec/src", "plan/src", "compiler/src", "runtime/src", "src"] {
        rust_files(&root.join(dir), &mut files);
    }
    let mut raised = BTreeSet::new();
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        raised.extend(codes_in(without_tests(&text), '"', '"'));
    }
    let mut documented = BTreeSet::new();
    for page in ["docs/task-format.md", "docs/sweeps.md"] {
        let text = std::fs::read_to_string(root.join(page)).unwrap();
        documented.extend(codes_in(&text, '`', '`'));
    }
    assert!(
        raised.len() > 50,
        "found only {} codes: {raised:?}",
        raised.len()
    );
    let undocumented: Vec<_> = raised.difference(&documented).collect();
    let unraised: Vec<_> = documented.difference(&raised).collect();
    assert!(
        undocumented.is_empty() && unraised.is_empty(),
        "raised but not in docs/task-format.md or docs/sweeps.md: {undocumented:?}\n\
         documented but raised nowhere: {unraised:?}"
    );
}

#[test]
fn codes_are_found_as_written() {
    let source = r#"Diagnostic::new("compiler::goal_outside_workspace", span, "x"); "not::a_code"; "spec::Bad""#;
    let found = codes_in(source, '"', '"');
    assert_eq!(
        found.into_iter().collect::<Vec<_>>(),
        vec!["compiler::goal_outside_workspace".to_owned()]
    );
}
