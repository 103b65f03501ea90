//! The `zerobot` command line: a thin front end over the spec and compiler crates.

pub mod cli;
pub mod report;
