//! The zerobot task file format: raw serde types that mirror the YAML, their JSON Schema, and
//! loading with source spans. No meaning lives here; the compiler checks and lowers.
//!
//! Loading runs in two passes: the YAML is read into a generic tree with spans ([`node`]) and
//! checked against the schema, so that every structural problem (unknown, missing or mistyped
//! keys, duplicates) is reported at once; only then is it deserialised into [`TaskFile`].

// Diagnostics are plain values passed by the error path; boxing them would buy nothing.
#![allow(clippy::result_large_err)]

pub mod articulation;
pub mod baseline;
pub mod diagnostic;
pub mod goal;
pub mod load;
pub mod node;
pub mod object;
pub mod pose;
pub mod scene;
pub mod schema;
pub mod span;
pub mod sweep;
pub mod task;
pub mod training;
pub mod validate;

pub use baseline::Baseline;
pub use diagnostic::Diagnostic;
pub use goal::ContactType;

pub use load::{MAX_TASK_FILE_BYTES, load_task};
pub use span::{Sp, Span};
pub use sweep::{SweepFile, load_sweep};
pub use task::{FORMAT_VERSION, TaskFile};
