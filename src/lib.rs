//! The `zerobot` command line: a thin front end over the spec, compiler and runtime crates.

pub mod cli;
pub mod commands;
pub mod progress;
pub mod report;
pub mod sweep;
pub mod video;
