//! The task format's JSON Schema (draft-07, which yaml-language-server supports).

use schemars::generate::SchemaSettings;

use crate::task::TaskFile;

/// The JSON Schema of a task file, generated from the serde types and their doc comments.
pub fn task_schema() -> serde_json::Value {
    let generator = SchemaSettings::draft07().into_generator();
    let schema = generator.into_root_schema_for::<TaskFile>();
    schema.to_value()
}

/// The schema as committed in `schema/task.schema.json`: pretty JSON with a final newline.
pub fn task_schema_text() -> String {
    let mut text = serde_json::to_string_pretty(&task_schema()).unwrap_or_default();
    text.push('\n');
    text
}
