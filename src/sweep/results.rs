//! `DIR/results.jsonl`: one JSON object per finished run of a sweep, appended as each run
//! finishes (a line is written whole, with one `write` of the line and its newline, so a killed
//! sweep leaves at most a missing line, never half of one).

use std::io::{BufRead, Write};
use std::path::Path;

use serde::{Deserialize, Serialize};

/// The version of the record's format, written into every record.
pub const RESULTS_FORMAT: u32 = 1;

/// A success rate measured over `episodes` episodes, with its Wilson 95 % interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rate {
    pub success_rate: f64,
    pub ci95_low: f64,
    pub ci95_high: f64,
    pub episodes: usize,
    pub successes: usize,
}

/// The evaluation on the real-object stand-in (`zerobot eval --transfer`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TransferRate {
    #[serde(flatten)]
    pub rate: Rate,
    /// Contacts chosen on the trained mesh that the real world refused (the gripper would have
    /// been teleported into the real object), and all contacts chosen.
    pub contacts_refused: usize,
    pub contacts_chosen: usize,
}

/// One finished run of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    pub format: u32,
    /// The sweep's name (from the sweep file).
    pub sweep: String,
    /// The group of cells the run belongs to (`default` when the sweep has no groups).
    pub group: String,
    /// The task's name and its file.
    pub task: String,
    pub task_file: String,
    /// The plan variant (method) trained: `zerobot`, `zb_noprior`, `acdc_nn`, ...
    pub variant: String,
    pub seed: u64,
    /// The run's directory, relative to the sweep's directory.
    pub run_dir: String,
    pub git_revision: String,
    /// The machine the run trained on (CPU model and cores, `A then B` if resumed on another);
    /// absent in records written before the field.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub machine: Option<String>,
    /// blake3 of the run's `plan.json` (after the group's overrides).
    pub plan_hash: String,
    /// Wall-clock seconds of compiling the task and building its meshes (real2sim) for this run:
    /// the "mesh creation" time of the paper's Fig. 5. Measured with the stage's caches off.
    pub mesh_time_s: f64,
    /// Training wall-clock seconds at which the stopping rule's success rate first reached the
    /// task's threshold; `None` when it did not within the budget.
    pub time_to_threshold_s: Option<f64>,
    pub reached: bool,
    /// The stopping rule the run trained under (`confirmed`, `greedy_window`,
    /// `checkpoint_eval`); records written before the field were all `greedy_window` or the
    /// sweep file's rule.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub stopping: String,
    pub time_limit_s: f64,
    /// Training wall-clock seconds used and environment steps taken.
    pub train_wall_s: f64,
    pub env_steps: u64,
    pub iterations: u64,
    /// Evaluation in the world the policy trained in (success at the episode's end).
    pub self_eval: Option<Rate>,
    /// Evaluation on the real-object stand-in (success at the episode's end).
    pub transfer_eval: Option<TransferRate>,
    /// The greedy success rate of the stopping rule against training wall-clock seconds, one
    /// point per evaluation during training: `[wall_s, success_rate]`.
    pub curve: Vec<[f64; 2]>,
}

/// A line of a results file that was skipped: its number and why.
pub type Skipped = (usize, String);

/// Appends one record as one line.
pub fn append(path: &Path, record: &RunRecord) -> std::io::Result<()> {
    let mut line = serde_json::to_string(record).map_err(std::io::Error::other)?;
    line.push('\n');
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)?;
    file.write_all(line.as_bytes())?;
    file.sync_data()
}

/// Every record of `path` (none when it does not exist). A line that does not parse (the torn
/// last line of a killed sweep, or a record of another format) is skipped and reported in the
/// second value as `(line number, reason)`.
pub fn read(path: &Path) -> std::io::Result<(Vec<RunRecord>, Vec<Skipped>)> {
    let file = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((Vec::new(), Vec::new())),
        Err(e) => return Err(e),
    };
    let mut records = Vec::new();
    let mut skipped = Vec::new();
    for (n, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<RunRecord>(&line) {
            Ok(r) if r.format == RESULTS_FORMAT => records.push(r),
            Ok(r) => skipped.push((
                n + 1,
                format!("format {} (this build reads {RESULTS_FORMAT})", r.format),
            )),
            Err(e) => skipped.push((n + 1, e.to_string())),
        }
    }
    Ok((records, skipped))
}
