//! Source spans: where in the task file a value was written.

use schemars::JsonSchema;
use serde::{Deserialize, Deserializer};

/// A byte range in the task file's text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Span {
    /// Byte offset of the first character.
    pub offset: usize,
    /// Length in bytes (0 for a point, e.g. "at the end of the file").
    pub len: usize,
}

impl Span {
    pub const fn new(offset: usize, len: usize) -> Self {
        Self { offset, len }
    }

    /// The span of the whole file's first line, for problems with the file itself.
    pub const fn file_start() -> Self {
        Self { offset: 0, len: 0 }
    }

    /// The span of a parser location in `source`: its byte range where the parser knows it, else
    /// its line and column (a syntax error carries only those: taking the missing byte offset as
    /// 0 put every such error at 1:1).
    pub(crate) fn from_location(location: &serde_saphyr::Location, source: &str) -> Self {
        let span = location.span();
        if let (Some(offset), Some(len)) = (span.byte_offset(), span.byte_len()) {
            return Self {
                offset: usize::try_from(offset).unwrap_or(usize::MAX),
                len: usize::try_from(len).unwrap_or(0),
            };
        }
        let (line, column) = (location.line(), location.column());
        if line == 0 {
            return Self::default();
        }
        let Some(line_start) = source
            .split_inclusive('\n')
            .take(usize::try_from(line - 1).unwrap_or(usize::MAX))
            .map(str::len)
            .try_fold(0usize, |sum, len| sum.checked_add(len))
            .filter(|start| *start <= source.len())
        else {
            return Self::default();
        };
        let text = &source[line_start..];
        let line_text = text.split('\n').next().unwrap_or("");
        let skip = usize::try_from(column.saturating_sub(1)).unwrap_or(usize::MAX);
        let within: usize = line_text.chars().take(skip).map(char::len_utf8).sum();
        Self {
            offset: line_start + within,
            len: 0,
        }
    }
}

/// 1-based line and column (in characters) of a byte offset in `source`.
pub fn line_column(source: &str, offset: usize) -> (usize, usize) {
    let offset = floor_char_boundary(source, offset);
    let before = &source[..offset];
    let line = before.bytes().filter(|&b| b == b'\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = source[line_start..offset].chars().count() + 1;
    (line, column)
}

fn floor_char_boundary(source: &str, offset: usize) -> usize {
    let mut offset = offset.min(source.len());
    while !source.is_char_boundary(offset) {
        offset -= 1;
    }
    offset
}

/// A value together with the span of the YAML node it was read from.
///
/// Wraps [`serde_saphyr::Spanned`] so that the task types can also derive a JSON Schema (the
/// schema of `Sp<T>` is the schema of `T`).
#[derive(Debug, Clone, PartialEq)]
pub struct Sp<T> {
    pub value: T,
    pub span: Span,
}

impl<T> Sp<T> {
    pub const fn new(value: T, span: Span) -> Self {
        Self { value, span }
    }

    /// The wrapped value.
    pub fn get(&self) -> &T {
        &self.value
    }
}

impl<T> std::ops::Deref for Sp<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.value
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Sp<T> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let spanned = serde_saphyr::Spanned::<T>::deserialize(deserializer)?;
        // A value's location always carries its byte range (the text is not at hand here).
        let span = Span::from_location(&spanned.referenced, "");
        Ok(Self {
            value: spanned.value,
            span,
        })
    }
}

impl<T: JsonSchema> JsonSchema for Sp<T> {
    fn inline_schema() -> bool {
        T::inline_schema()
    }

    fn schema_name() -> std::borrow::Cow<'static, str> {
        T::schema_name()
    }

    fn schema_id() -> std::borrow::Cow<'static, str> {
        T::schema_id()
    }

    fn json_schema(generator: &mut schemars::SchemaGenerator) -> schemars::Schema {
        T::json_schema(generator)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_column_counts_characters_not_bytes() {
        let source = "a: 1\nbé: 2\n";
        assert_eq!(line_column(source, 0), (1, 1));
        assert_eq!(line_column(source, 5), (2, 1));
        // "2" sits after "bé: " (4 characters, 5 bytes).
        assert_eq!(line_column(source, 10), (2, 5));
        assert_eq!(line_column(source, 1_000), (3, 1));
    }
}
