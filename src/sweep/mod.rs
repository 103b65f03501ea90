//! Sweeps: the paper's experiments as declared grids of runs (`zerobot sweep`), their results
//! file and their report (`zerobot report`).

pub mod grid;
pub mod report;
pub mod results;
pub mod run;
pub mod slurm;
