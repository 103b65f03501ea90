//! Bad input that must be refused cleanly: goals no policy can reach, runs that do not fit in
//! memory, plans of another version, and random training/goal/randomize values that must never
//! panic or abort `compile`, `train` or `sim`.
//!
//! Task variants are written next to the library's tasks as `tasks/_exp_test_*.yaml`
//! (`common::TaskCopy`) and removed afterwards.

mod common;

use std::process::Output;

use common::{TaskCopy, stderr, task, tiny_run, zerobot};
use proptest::prelude::*;

/// `zerobot compile` of `text` into a fresh directory: the exit code and stderr.
fn compile(name: &str, text: &str) -> (Option<i32>, String) {
    let copy = TaskCopy::new(name, text);
    let out = tempfile::TempDir::new().unwrap();
    let output = zerobot(
        &["compile", &copy.arg(), "-o", out.path().to_str().unwrap()],
        &[],
    );
    (output.status.code(), stderr(&output))
}

fn slide_bowl_with_goal(position: &str) -> String {
    let base = task("slide_bowl");
    let line = "  relative_pose: {position: [-0.15, 0.0, 0.0]}";
    assert!(base.contains(line));
    base.replace(line, &format!("  relative_pose: {{position: {position}}}"))
}

fn novel_poses_with_start(extent: &str) -> String {
    let base = task("novel_poses");
    let line = "  position_xy: [0.20, 0.20]";
    assert!(base.contains(line));
    base.replace(line, &format!("  position_xy: {extent}"))
}

/// The rendered diagnostics with the temporary file's name made stable.
/// The diagnostics of `text` as the snapshots hold them: the task's name replaced, and without
/// the real2sim progress lines (their times and order vary from run to run).
fn snapshot_text(text: &str, name: &str) -> String {
    let diagnostics: String = text
        .split_inclusive('\n')
        .filter(|line| !is_fit_progress(line))
        .collect();
    diagnostics.replace(&format!("_exp_test_{name}"), "TASK")
}

fn is_fit_progress(line: &str) -> bool {
    line.starts_with("real2sim: ") && line.contains(" fitted in ")
}

#[test]
fn a_goal_150_m_away_is_outside_the_workspace() {
    let (code, text) = compile("goal_far", &slide_bowl_with_goal("[-150, 0, 0]"));
    assert_eq!(code, Some(1), "{text}");
    insta::assert_snapshot!(snapshot_text(&text, "goal_far"));
}

#[test]
fn a_goal_half_a_metre_under_the_table_is_outside_the_workspace() {
    let (code, text) = compile("goal_deep", &slide_bowl_with_goal("[-0.15, 0, -0.5]"));
    assert_eq!(code, Some(1), "{text}");
    assert!(
        text.contains("compiler::goal_outside_workspace") && text.contains(":30:29]"),
        "{text}"
    );
}

#[test]
fn a_goal_inside_the_table_is_a_warning_and_the_compile_goes_on() {
    let (code, text) = compile("goal_in_table", &slide_bowl_with_goal("[-0.15, 0, -0.03]"));
    assert_eq!(code, Some(0), "{text}");
    // A first compile says which mesh sources it fitted, one line each, before the warnings.
    let fits: Vec<&str> = text.lines().filter(|l| is_fit_progress(l)).collect();
    for source in [
        "generated",
        "reference",
        "poisson_from_view",
        "nearest_in_library",
    ] {
        assert_eq!(
            fits.iter()
                .filter(|l| l.starts_with(&format!("real2sim: {source} fitted in ")))
                .count(),
            1,
            "{text}"
        );
    }
    insta::assert_snapshot!(snapshot_text(&text, "goal_in_table"));
}

#[test]
fn every_library_task_compiles_without_reach_warnings() {
    for name in [
        "grasp_handle",
        "multistage_book",
        "novel_poses",
        "open_microwave",
        "pull_from_shelf",
        "push_up_ramp",
        "slide_bowl",
    ] {
        let (code, text) = compile(&format!("library_{name}"), &task(name));
        assert_eq!(code, Some(0), "{name}: {text}");
        assert!(!text.contains('⚠'), "{name}: {text}");
    }
}

#[test]
fn a_randomised_start_past_the_workspace_is_an_error() {
    let (code, text) = compile("start_wide", &novel_poses_with_start("[3.0, 0.2]"));
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("compiler::start_outside_workspace"), "{text}");
    assert!(text.contains(":40:16]"), "{text}");
}

#[test]
fn a_randomised_start_past_the_table_edge_is_a_warning() {
    let (code, text) = compile("start_off_table", &novel_poses_with_start("[1.3, 0.2]"));
    assert_eq!(code, Some(0), "{text}");
    insta::assert_snapshot!(snapshot_text(&text, "start_off_table"));
}

#[test]
fn json_output_carries_warnings_with_their_severity() {
    let copy = TaskCopy::new("goal_json", &slide_bowl_with_goal("[-0.15, 0, -0.03]"));
    let out = tempfile::TempDir::new().unwrap();
    let output = zerobot(
        &[
            "compile",
            &copy.arg(),
            "-o",
            out.path().to_str().unwrap(),
            "--format",
            "json",
        ],
        &[],
    );
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    let doc: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(doc["ok"], true);
    let warning = &doc["diagnostics"][0];
    assert_eq!(warning["severity"], "warning");
    assert_eq!(warning["code"], "compiler::goal_inside_background");
    assert_eq!(warning["line"], 30);
}

// Memory: refused before anything is allocated or written.

fn with_envs(envs: &str) -> String {
    let base = task("slide_bowl");
    assert!(base.contains("  envs: 64\n"));
    base.replace("  envs: 64\n", &format!("  envs: {envs}\n"))
}

#[test]
fn a_hundred_million_envs_are_refused_by_the_schema() {
    let (code, text) = compile("envs_huge", &with_envs("100000000"));
    assert_eq!(code, Some(1), "{text}");
    assert!(
        text.contains("training.envs") || text.contains("65536"),
        "{text}"
    );
    assert!(text.contains(":40:"), "located at the envs line: {text}");
}

#[test]
fn envs_over_the_memory_limit_are_refused_at_the_task_line_and_nothing_is_written() {
    let copy = TaskCopy::new("envs_memory", &with_envs("60000"));
    let out = tempfile::TempDir::new().unwrap();
    let run = out.path().join("run");
    let output = zerobot(
        &[
            "train",
            &copy.arg(),
            "-o",
            run.to_str().unwrap(),
            "--build-dir",
            out.path().join("build").to_str().unwrap(),
        ],
        &[("ZEROBOT_MEMORY_LIMIT", "1G")],
    );
    let text = stderr(&output);
    assert_eq!(output.status.code(), Some(1), "{text}");
    assert!(text.contains("cli::memory_limit"), "{text}");
    assert!(text.contains(":40:9]"), "at `training.envs`: {text}");
    assert!(text.contains("1.0 GiB (ZEROBOT_MEMORY_LIMIT)"), "{text}");
    assert!(!run.exists(), "nothing is written into the run directory");
}

#[test]
fn flags_over_the_bounds_or_the_memory_limit_are_usage_errors() {
    let out = tempfile::TempDir::new().unwrap();
    let run = out.path().join("run");
    let run_arg = run.to_str().unwrap();
    let limit = [("ZEROBOT_MEMORY_LIMIT", "1G")];
    for args in [
        vec![
            "train",
            "tasks/slide_bowl.yaml",
            "--envs",
            "100000000",
            "-o",
            run_arg,
        ],
        vec![
            "train",
            "tasks/slide_bowl.yaml",
            "--envs",
            "60000",
            "-o",
            run_arg,
        ],
        vec![
            "sim",
            "tasks/slide_bowl.yaml",
            "--envs",
            "60000",
            "--steps",
            "1",
        ],
        vec!["sim", "tasks/slide_bowl.yaml", "--envs", "0"],
        vec!["bench", "sim", "tasks/slide_bowl.yaml", "--envs", "60000"],
    ] {
        let output = zerobot(&args, &limit);
        let text = stderr(&output);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {text}");
        assert!(!text.contains("panicked"), "{text}");
        assert!(!run.exists(), "{args:?} wrote the run directory");
    }
    let output = zerobot(
        &[
            "sim",
            "tasks/slide_bowl.yaml",
            "--envs",
            "60000",
            "--steps",
            "1",
        ],
        &limit,
    );
    let text = stderr(&output);
    assert!(
        text.contains("60000 envs need about") && text.contains("use at most"),
        "{text}"
    );
}

#[test]
fn eval_flags_and_foreign_plans_are_refused_with_what_to_do() {
    let dir = tempfile::TempDir::new().unwrap();
    let run = tiny_run("tasks/slide_bowl.yaml", dir.path());
    let run_arg = run.to_str().unwrap();
    let limit = [("ZEROBOT_MEMORY_LIMIT", "1G")];
    for args in [
        vec!["eval", run_arg, "--envs", "60000"],
        vec!["eval", run_arg, "--envs", "100000000"],
        vec!["eval", run_arg, "--episodes", "1000000000"],
    ] {
        let output = zerobot(&args, &limit);
        assert_eq!(
            output.status.code(),
            Some(2),
            "{args:?}: {}",
            stderr(&output)
        );
    }

    // An outcomes file in a folder that does not exist: refused before anything runs.
    let nowhere = dir.path().join("no/such/folder/outcomes.csv");
    let output = zerobot(
        &["eval", run_arg, "--outcomes", nowhere.to_str().unwrap()],
        &[],
    );
    let text = stderr(&output);
    assert_eq!(output.status.code(), Some(1), "{text}");
    assert!(
        text.contains("cannot write the outcomes to") && text.contains("no folder"),
        "{text}"
    );
    assert!(output.stdout.is_empty(), "no evaluation ran");

    // A plan of another version: who made it and how to remake it, before any field is parsed.
    let plan_path = run.join("plan.json");
    let plan = std::fs::read_to_string(&plan_path).unwrap();
    let old = plan.replacen("\"plan_version\": 2", "\"plan_version\": 1", 1);
    assert_ne!(old, plan);
    std::fs::write(&plan_path, old).unwrap();
    for args in [
        vec!["eval", run_arg, "--envs", "2", "--episodes", "1"],
        vec!["train", "--resume", run_arg],
    ] {
        let output = zerobot(&args, &[]);
        let text = stderr(&output);
        assert_eq!(output.status.code(), Some(1), "{args:?}: {text}");
        assert!(
            text.contains("with plan version 1; this zerobot (zerobot ")
                && text.contains("reads plan version 2")
                && text.contains("recompile it with `zerobot compile slide_bowl.yaml`")
                && text.contains("train the run again"),
            "{text}"
        );
    }
    std::fs::write(&plan_path, "{\"variants\": []}").unwrap();
    let output = zerobot(&["eval", run_arg], &[]);
    let text = stderr(&output);
    assert_eq!(output.status.code(), Some(1), "{text}");
    assert!(
        text.contains("is not a zerobot plan: it has no `plan_version`"),
        "{text}"
    );
}

// Random values: whatever they are, the commands exit with 0, 1 or 2 and never panic or abort.

/// A YAML value for a key: absent, a usual value, an edge, or nonsense.
fn number(usual: std::ops::Range<i64>) -> impl Strategy<Value = Option<String>> {
    prop_oneof![
        Just(None),
        usual.prop_map(|n| Some(n.to_string())),
        prop::sample::select(vec![
            "0",
            "-1",
            "4294967295",
            "4294967296",
            "100000000",
            "1e300",
            ".nan",
            "\"many\"",
            "[]",
            "2.5",
        ])
        .prop_map(|s| Some(s.to_owned())),
    ]
}

fn float(usual: std::ops::Range<f64>) -> impl Strategy<Value = String> {
    prop_oneof![
        4 => usual.prop_map(|x| format!("{x:.3}")),
        1 => prop::sample::select(vec!["1e9", "-1e9", ".nan", ".inf", "0"]).prop_map(str::to_owned),
    ]
}

#[derive(Debug, Clone)]
struct Random {
    training: Vec<(&'static str, Option<String>)>,
    goal: [String; 3],
    yaw: Option<[String; 2]>,
    randomize_xy: Option<[String; 2]>,
}

fn random_task() -> impl Strategy<Value = Random> {
    (
        (
            number(1..48),
            number(1..24),
            number(1..800),
            number(1..64),
            number(1..5),
        ),
        [float(-0.3..0.3), float(-0.3..0.3), float(-0.1..0.2)],
        prop::option::of([float(-200.0..200.0), float(-200.0..200.0)]),
        prop::option::of([float(0.0..1.5), float(0.0..1.5)]),
    )
        .prop_map(
            |((envs, episode_steps, flow_points, candidates, epochs), goal, yaw, xy)| Random {
                training: vec![
                    ("envs", envs),
                    ("episode_steps", episode_steps),
                    ("flow_points", flow_points),
                    ("time_limit_s", Some("3".to_owned())),
                    (
                        "contact_sampler",
                        candidates.map(|c| format!("{{candidates: {c}}}")),
                    ),
                    (
                        "ppo",
                        epochs.map(|e| format!("{{epochs: {e}, hidden: [16]}}")),
                    ),
                ],
                goal,
                yaw,
                randomize_xy: xy,
            },
        )
}

fn random_text(random: &Random) -> String {
    let base = task("slide_bowl");
    let start = base.find("training:\n").unwrap();
    let end = base.find("baselines:").unwrap();
    let mut training = String::from("training:\n");
    for (key, value) in &random.training {
        if let Some(value) = value {
            training.push_str(&format!("  {key}: {value}\n"));
        }
    }
    if let (Some(xy), Some(yaw)) = (&random.randomize_xy, &random.yaw) {
        training.push_str(&format!(
            "\nrandomize:\n  position_xy: [{}, {}]\n  yaw_deg: [{}, {}]\n",
            xy[0], xy[1], yaw[0], yaw[1]
        ));
    }
    training.push('\n');
    let text = format!("{}{}{}", &base[..start], training, &base[end..]);
    let [x, y, z] = &random.goal;
    text.replace(
        "  relative_pose: {position: [-0.15, 0.0, 0.0]}",
        &format!("  relative_pose: {{position: [{x}, {y}, {z}]}}"),
    )
}

fn clean_exit(output: &Output, what: &str) -> Result<(), TestCaseError> {
    let text = stderr(output);
    prop_assert!(
        matches!(output.status.code(), Some(0..=2)),
        "{what}: killed or unexpected status {:?}\n{text}",
        output.status
    );
    prop_assert!(!text.contains("panicked"), "{what}: {text}");
    prop_assert!(!text.contains("memory allocation of"), "{what}: {text}");
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 10,
        failure_persistence: None,
        // The same cases on every run, unless PROPTEST_RNG_SEED asks for others.
        rng_seed: if std::env::var_os("PROPTEST_RNG_SEED").is_some() {
            ProptestConfig::default().rng_seed
        } else {
            proptest::test_runner::RngSeed::Fixed(0x2026_1216)
        },
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_training_goal_and_randomize_values_never_panic(random in random_task()) {
        let text = random_text(&random);
        let copy = TaskCopy::new(&format!("random_{}", std::process::id()), &text);
        let dir = tempfile::TempDir::new().unwrap();
        let build = dir.path().join("build");
        let build_arg = build.to_str().unwrap();
        let limit = [("ZEROBOT_MEMORY_LIMIT", "256M")];
        let output = zerobot(&["compile", &copy.arg(), "-o", build_arg], &limit);
        clean_exit(&output, "compile")?;
        if output.status.code() != Some(0) {
            // Refused: located, not a crash.
            prop_assert!(stderr(&output).contains(&format!("{}:", copy.arg())), "{}", stderr(&output));
            return Ok(());
        }
        let run = dir.path().join("run");
        let output = zerobot(
            &[
                "train", &copy.arg(), "--build-dir", build_arg, "-o", run.to_str().unwrap(),
                "--max-iterations", "1", "--eval-episodes", "1",
            ],
            &limit,
        );
        clean_exit(&output, "train")?;
        let output = zerobot(
            &["sim", &copy.arg(), "-o", build_arg, "--envs", "4", "--steps", "3"],
            &limit,
        );
        clean_exit(&output, "sim")?;
    }
}
