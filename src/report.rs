//! Rendering diagnostics for people (miette, with the file snippet) and for tools (JSON).

use std::fmt;

use miette::{GraphicalReportHandler, GraphicalTheme, LabeledSpan, NamedSource, SourceCode};
use zerobot_spec::Diagnostic;

/// One diagnostic bound to its file, as miette wants it.
struct Located<'a> {
    diagnostic: &'a Diagnostic,
    source: NamedSource<String>,
}

impl fmt::Debug for Located<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.diagnostic.message)
    }
}

impl fmt::Display for Located<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.diagnostic.message)
    }
}

impl std::error::Error for Located<'_> {}

impl miette::Diagnostic for Located<'_> {
    fn code<'b>(&'b self) -> Option<Box<dyn fmt::Display + 'b>> {
        Some(Box::new(self.diagnostic.code))
    }

    fn severity(&self) -> Option<miette::Severity> {
        Some(match self.diagnostic.severity {
            zerobot_spec::diagnostic::Severity::Error => miette::Severity::Error,
            zerobot_spec::diagnostic::Severity::Warning => miette::Severity::Warning,
        })
    }

    fn help<'b>(&'b self) -> Option<Box<dyn fmt::Display + 'b>> {
        self.diagnostic
            .help
            .as_ref()
            .map(|h| Box::new(h) as Box<dyn fmt::Display>)
    }

    fn source_code(&self) -> Option<&dyn SourceCode> {
        Some(&self.source)
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
        let text_len = self.source.inner().len();
        let clamp = |span: zerobot_spec::Span| {
            let offset = span.offset.min(text_len);
            let len = span.len.min(text_len - offset);
            (offset, len)
        };
        let (offset, len) = clamp(self.diagnostic.span);
        let label = (!self.diagnostic.label.is_empty()).then(|| self.diagnostic.label.clone());
        let mut labels = vec![LabeledSpan::new_primary_with_span(label, (offset, len))];
        for (span, text) in &self.diagnostic.related {
            let (offset, len) = clamp(*span);
            labels.push(LabeledSpan::new_with_span(
                Some(text.clone()),
                (offset, len),
            ));
        }
        Some(Box::new(labels.into_iter()))
    }
}

/// The diagnostics of one file as text, with snippets: `[file:line:col]`, the code, the
/// labelled source and the help line. `color` picks ANSI colours.
pub fn render_text(file: &str, source: &str, diagnostics: &[Diagnostic], color: bool) -> String {
    let theme = if color {
        GraphicalTheme::unicode()
    } else {
        GraphicalTheme::unicode_nocolor()
    };
    let handler = GraphicalReportHandler::new_themed(theme)
        .with_width(100)
        .with_links(false);
    let mut out = String::new();
    for diagnostic in diagnostics {
        let located = Located {
            diagnostic,
            source: NamedSource::new(file, source.to_owned()),
        };
        if handler.render_report(&mut out, &located).is_err() {
            let (line, column) = diagnostic.line_column(source);
            out.push_str(&format!(
                "{file}:{line}:{column}: {}: {}\n",
                diagnostic.code, diagnostic.message
            ));
        }
    }
    out
}

/// The diagnostics of one file as JSON values: file, line, column, end position, code,
/// message, label, help.
pub fn to_json(file: &str, source: &str, diagnostics: &[Diagnostic]) -> Vec<serde_json::Value> {
    diagnostics
        .iter()
        .map(|d| {
            let (line, column) = d.line_column(source);
            let (end_line, end_column) =
                zerobot_spec::span::line_column(source, d.span.offset + d.span.len);
            serde_json::json!({
                "file": file,
                "line": line,
                "column": column,
                "end_line": end_line,
                "end_column": end_column,
                "severity": d.severity.as_str(),
                "code": d.code,
                "message": d.message,
                "label": d.label,
                "help": d.help,
            })
        })
        .collect()
}
