//! The zerobot compiler: checks a task file (every problem located, all at once), resolves its
//! defaults and lowers it into the plan the runtime executes.

// Diagnostics are plain values passed by the error path; boxing them would buy nothing.
#![allow(clippy::result_large_err)]

pub mod compile;
pub mod defaults;
pub mod files;
pub mod inputs;
pub mod lower;
pub mod math;
pub mod plan;
pub mod real2sim;

pub use compile::{
    CompileError, CompileOptions, Compiled, build_assets, build_assets_with, compile_file,
    plan_json, write_plan,
};
pub use plan::{PLAN_VERSION, Plan};
