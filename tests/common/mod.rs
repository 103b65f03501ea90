//! Helpers of the binary's end-to-end tests: running `zerobot`, task variants written next to
//! the library's tasks, a tiny trained run.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The keys of one `results.jsonl` record, sorted: the local sweep test and the Slurm test both
/// check their records against this one list, so a format change fails the plain test command
/// (and is seen before the Slurm test, which only CI runs).
pub const SWEEP_RECORD_KEYS: &[&str] = &[
    "curve",
    "env_steps",
    "format",
    "git_revision",
    "group",
    "iterations",
    "machine",
    "mesh_time_s",
    "plan_hash",
    "reached",
    "run_dir",
    "seed",
    "self_eval",
    "stopping",
    "sweep",
    "task",
    "task_file",
    "time_limit_s",
    "time_to_threshold_s",
    "train_wall_s",
    "transfer_eval",
    "variant",
];

/// The sorted keys of a JSON object.
pub fn sorted_keys(value: &serde_json::Value) -> Vec<&str> {
    let mut keys: Vec<&str> = value
        .as_object()
        .expect("a JSON object")
        .keys()
        .map(String::as_str)
        .collect();
    keys.sort_unstable();
    keys
}

/// A task file written for one test next to the library's tasks (their asset paths are relative
/// to the task file) as `tasks/_exp_test_<name>.yaml` (ignored by git), removed when dropped.
pub struct TaskCopy(pub PathBuf);

impl TaskCopy {
    pub fn new(name: &str, text: &str) -> Self {
        let path = Path::new(ROOT)
            .join("tasks")
            .join(format!("_exp_test_{name}.yaml"));
        std::fs::write(&path, text).unwrap();
        TaskCopy(path)
    }

    /// The path to give `zerobot`, relative to the repository root.
    pub fn arg(&self) -> String {
        format!("tasks/{}", self.0.file_name().unwrap().to_string_lossy())
    }
}

impl Drop for TaskCopy {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// `zerobot ARGS` in the repository root, with extra environment variables.
pub fn zerobot(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_zerobot"));
    command
        .args(args)
        .current_dir(ROOT)
        .env("ZEROBOT_BUILD_DIR", build_root());
    for (key, value) in env {
        command.env(key, value);
    }
    command.output().expect("zerobot runs")
}

/// Where the tests' default builds go (`ZEROBOT_BUILD_DIR`): under cargo's target directory,
/// never the checkout's own `build/`.
pub fn build_root() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("build")
}

pub fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// The text of the library's `tasks/<name>.yaml`.
pub fn task(name: &str) -> String {
    std::fs::read_to_string(Path::new(ROOT).join("tasks").join(format!("{name}.yaml"))).unwrap()
}

/// A run of `task_file` trained for one iteration on two envs into `dir/run` (its build in
/// `dir/build`), for the tests of readers of a run directory.
pub fn tiny_run(task_file: &str, dir: &Path) -> PathBuf {
    let run = dir.join("run");
    let output = zerobot(
        &[
            "train",
            task_file,
            "--envs",
            "2",
            "--max-iterations",
            "1",
            "--eval-episodes",
            "0",
            "-o",
            run.to_str().unwrap(),
            "--build-dir",
            dir.join("build").to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    run
}
