//! Error snapshots for sweep files: each bad input next to the exact diagnostic zerobot prints.
//!
//! Every case starts from a valid sweep written as `sweeps/sweep.yaml` in a temporary directory
//! whose `tasks` links to the repository's task library (so `../tasks/slide_bowl.yaml` is the
//! real task) and breaks one thing. The snapshot's description is the input; its body is the
//! rendered report (no colour), with the temporary directory written `[LIB]`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use zerobot::sweep::grid::{SweepError, load_sweep_file};

const VALID: &str = r#"# yaml-language-server: $schema=../schema/sweep.schema.json
version: 1
sweep: real2sim
description: Generated vs partial meshes on SlideBowl.
tasks: [../tasks/slide_bowl.yaml]
variants: [zerobot, zb_noprior]
seeds: 3
time_limit_s: 400
evaluation:
  envs: 256
  episodes: 10
  on: [trained, transfer]
executor: {jobs: 1, threads_per_job: 2}
groups:
  - name: paper_protocol
    variants: [zerobot]
    seeds: 2
    training:
      envs: 256
      contact_every: episode
      stopping: {rule: checkpoint_eval, envs: 256, episodes: 10}
"#;

/// A temporary directory with `sweeps/`, `tasks` (a link to the task library) and `broken/`
/// (a task file that does not compile).
struct Library {
    dir: tempfile::TempDir,
}

impl Library {
    fn new() -> Self {
        let dir = tempfile::TempDir::new().expect("temp dir");
        std::fs::create_dir_all(dir.path().join("sweeps")).unwrap();
        std::fs::create_dir_all(dir.path().join("broken")).unwrap();
        let tasks = Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks");
        std::os::unix::fs::symlink(tasks, dir.path().join("tasks")).unwrap();
        std::fs::write(
            dir.path().join("broken/bad.yaml"),
            "version: 1\nname: Bad-Name\nobject: {name: x}\ngoal: {}\nstages: []\n",
        )
        .unwrap();
        Self { dir }
    }

    fn sweep_path(&self) -> PathBuf {
        self.dir.path().join("sweeps/sweep.yaml")
    }

    /// Loads, expands and checks `text` as `sweeps/sweep.yaml`; renders what zerobot reports.
    fn report(&self, text: &str) -> String {
        let path = self.sweep_path();
        std::fs::write(&path, text).unwrap();
        let rendered = match load_sweep_file(&path) {
            Ok(loaded) => format!("{} cells", loaded.cells.len()),
            Err(SweepError::Invalid { text, diagnostics }) => {
                zerobot::report::render_text("sweep.yaml", &text, &diagnostics, false)
            }
            Err(other) => format!("error: {other}"),
        };
        let real = self.dir.path().canonicalize().unwrap();
        rendered
            .replace(&self.dir.path().display().to_string(), "[LIB]")
            .replace(&real.display().to_string(), "[LIB]")
    }
}

fn edit(from: &str, to: &str) -> String {
    assert!(VALID.contains(from), "the base sweep has no `{from}`");
    VALID.replacen(from, to, 1)
}

macro_rules! case {
    ($name:ident, $input:expr) => {
        #[test]
        fn $name() {
            let library = Library::new();
            let input: String = $input;
            let report = library.report(&input);
            insta::with_settings!({ description => input.clone(), omit_expression => true }, {
                insta::assert_snapshot!(report);
            });
        }
    };
}

#[test]
fn the_base_sweep_is_valid() {
    // 1 task × 2 variants × 3 seeds, and the group's 1 × 1 × 2.
    assert_eq!(Library::new().report(VALID), "8 cells");
}

// The file as a whole.
case!(empty_file, String::new());
case!(not_a_mapping, "- sweep: x\n- version: 1\n".to_owned());
case!(
    yaml_syntax,
    edit("[zerobot, zb_noprior]", "[zerobot, zb_noprior")
);
// Structure, from the schema.
case!(
    unknown_key_with_suggestion,
    edit("time_limit_s: 400", "time_limt_s: 400")
);
case!(
    wrong_type_string_for_number,
    edit("time_limit_s: 400", "time_limit_s: \"400\"")
);
case!(wrong_type_for_seeds, edit("seeds: 3", "seeds: three"));
case!(
    missing_tasks,
    edit("tasks: [../tasks/slide_bowl.yaml]\n", "")
);
case!(seeds_zero, edit("seeds: 3", "seeds: 0"));
case!(
    negative_time_limit,
    edit("time_limit_s: 400", "time_limit_s: -5")
);
case!(
    duplicate_key,
    edit("  episodes: 10\n", "  episodes: 10\n  episodes: 20\n")
);
case!(
    bad_contact_every,
    edit("contact_every: episode", "contact_every: sometimes")
);
case!(
    zero_contact_every,
    edit("contact_every: episode", "contact_every: 0")
);
case!(
    unknown_contact_sampler_key,
    edit(
        "      contact_every: episode\n",
        "      contact_every: episode\n      contact_sampler: {warmup_episode: 50}\n"
    )
);
case!(
    contact_sampler_value_out_of_range,
    edit(
        "      contact_every: episode\n",
        "      contact_every: episode\n      contact_sampler: {warmup_episodes: 50, uniform_k: 1.5}\n"
    )
);
case!(
    bad_stopping_rule,
    edit("rule: checkpoint_eval", "rule: checkpoint")
);
case!(
    unknown_evaluation_world,
    edit("on: [trained, transfer]", "on: [trained, real]")
);
case!(
    several_errors_at_once,
    edit("time_limit_s: 400", "time_limt_s: 400")
        .replace("seeds: 3", "seeds: 0")
        .replace("rule: checkpoint_eval", "rule: checkpoint")
        .replace("  episodes: 10\n", "  episodes: 0.5\n")
);
// Meaning, from the sweep's own checks.
case!(unsupported_version, edit("version: 1", "version: 2"));
case!(
    invalid_sweep_name,
    edit("sweep: real2sim", "sweep: Real2Sim")
);
case!(
    empty_task_list,
    edit("tasks: [../tasks/slide_bowl.yaml]", "tasks: []")
);
case!(duplicate_seed, edit("seeds: 3", "seeds: [0, 1, 0]"));
case!(
    duplicate_variant,
    edit("[zerobot, zb_noprior]", "[zerobot, zb_noprior, zerobot]")
);
case!(
    duplicate_evaluation_world,
    edit("on: [trained, transfer]", "on: [transfer, transfer]")
);
case!(
    duplicate_group_name,
    format!("{VALID}  - name: paper_protocol\n    seeds: 1\n")
);
case!(
    group_named_default,
    edit("name: paper_protocol", "name: default")
);
case!(
    stopping_option_of_another_rule,
    edit("rule: checkpoint_eval", "rule: greedy_window")
);
case!(
    several_meaning_errors_at_once,
    edit("sweep: real2sim", "sweep: Real2Sim")
        .replace("seeds: 3", "seeds: [2, 2]")
        .replace("name: paper_protocol", "name: default")
);
// The grid: task files and variants.
case!(
    glob_matching_nothing,
    edit(
        "tasks: [../tasks/slide_bowl.yaml]",
        "tasks: [../tasks/slide_bowl.yaml, \"../tasks/*.yml\"]"
    )
);
case!(
    path_naming_no_file,
    edit("../tasks/slide_bowl.yaml", "../tasks/slide_bowel.yaml")
);
case!(
    path_naming_a_directory,
    edit("../tasks/slide_bowl.yaml", "../tasks")
);
case!(
    invalid_glob,
    edit("../tasks/slide_bowl.yaml", "\"../tasks/[slide.yaml\"")
);
case!(
    unknown_variant,
    edit("[zerobot, zb_noprior]", "[zerobot, oracle]")
);
case!(
    task_that_does_not_compile,
    edit(
        "tasks: [../tasks/slide_bowl.yaml]",
        "tasks: [../tasks/slide_bowl.yaml, ../broken/bad.yaml]"
    )
);

fn zerobot(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_zerobot"))
        .env(
            "ZEROBOT_BUILD_DIR",
            std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("build"),
        )
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("zerobot runs")
}

#[test]
fn validate_prints_a_sweep_row_with_its_cells() {
    let library = Library::new();
    std::fs::write(library.sweep_path(), VALID).unwrap();
    let path = library.sweep_path().display().to_string();
    let output = zerobot(&["validate", &path, "--format", "json"]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(0), "stderr: {stderr}");
    let doc: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON");
    assert_eq!(doc["ok"], true);
    assert_eq!(doc["files"][0]["task"], "real2sim");
    assert_eq!(doc["files"][0]["variants"], 8);

    let output = zerobot(&["validate", &path]);
    let table = String::from_utf8_lossy(&output.stdout);
    let row = table
        .lines()
        .find(|l| l.starts_with(&path))
        .unwrap_or_else(|| panic!("no row for the sweep in\n{table}"));
    let columns: Vec<&str> = row[path.len()..].split_whitespace().collect();
    assert_eq!(columns[..4], ["ok", "real2sim", "8", "0"], "{row}");
}

#[test]
fn validate_reports_a_sweep_file_problems_located() {
    let library = Library::new();
    std::fs::write(library.sweep_path(), edit("seeds: 3", "seeds: 0")).unwrap();
    let path = library.sweep_path().display().to_string();
    let output = zerobot(&["validate", &path, "--format", "json"]);
    assert_eq!(output.status.code(), Some(1));
    let doc: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON");
    assert_eq!(doc["ok"], false);
    assert_eq!(doc["files"][0]["problems"], 1);
    let diagnostic = &doc["diagnostics"][0];
    assert_eq!(diagnostic["code"], "spec::out_of_range");
    assert_eq!(diagnostic["line"], 7);
    assert_eq!(diagnostic["column"], 8);

    let output = zerobot(&["validate", &path]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("`seeds` must be at least 1, found 0"),
        "{stderr}"
    );
    assert!(stderr.contains("sweep.yaml:7:8"), "{stderr}");
}

#[test]
fn validate_still_reads_the_task_library_as_task_files() {
    let output = zerobot(&["validate", "tasks/"]);
    let table = String::from_utf8_lossy(&output.stdout);
    assert_eq!(output.status.code(), Some(0), "{table}");
    assert!(
        table.contains("7 task file(s): 7 ok, 0 with problems"),
        "{table}"
    );
}

#[test]
fn schema_sweep_prints_the_committed_sweep_schema() {
    let output = zerobot(&["schema", "--sweep"]);
    assert_eq!(output.status.code(), Some(0));
    let committed = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("schema/sweep.schema.json"),
    )
    .expect("schema/sweep.schema.json");
    assert_eq!(String::from_utf8_lossy(&output.stdout), committed);
}

#[test]
fn every_sweep_file_of_the_repository_is_valid() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return;
    };
    for entry in entries {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "yaml") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.starts_with("# yaml-language-server: $schema=../schema/sweep.schema.json\n"),
            "{} lacks the modeline",
            path.display()
        );
        if let Err(error) = load_sweep_file(&path) {
            let report = match &error {
                SweepError::Invalid { text, diagnostics } => zerobot::report::render_text(
                    &path.display().to_string(),
                    text,
                    diagnostics,
                    false,
                ),
                other => other.to_string(),
            };
            panic!("{} is not a valid sweep:\n{report}", path.display());
        }
    }
}
