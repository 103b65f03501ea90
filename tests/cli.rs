//! The `zerobot` binary end to end: exit codes, the library table, plans, JSON diagnostics.

use std::path::Path;
use std::process::{Command, Output};

const TASKS: [&str; 7] = [
    "grasp_handle",
    "multistage_book",
    "novel_poses",
    "open_microwave",
    "pull_from_shelf",
    "push_up_ramp",
    "slide_bowl",
];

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

fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

#[test]
fn validate_the_library_lists_every_task_and_exits_0() {
    let output = zerobot(&["validate", "tasks/"]);
    assert_eq!(
        output.status.code(),
        Some(0),
        "stderr: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let table = stdout(&output);
    for task in TASKS {
        let row = table
            .lines()
            .find(|l| l.starts_with(&format!("tasks/{task}.yaml")))
            .unwrap_or_else(|| panic!("no row for {task} in\n{table}"));
        assert!(row.contains(" ok "), "{row}");
    }
    assert!(
        table.contains("7 task file(s): 7 ok, 0 with problems"),
        "{table}"
    );
}

#[test]
fn every_task_compiles_to_a_byte_identical_plan_twice() {
    let out = tempfile::TempDir::new().unwrap();
    for task in TASKS {
        let file = format!("tasks/{task}.yaml");
        let mut plans = Vec::new();
        for run in 0..2 {
            let dir = out.path().join(format!("{task}_{run}"));
            let output = zerobot(&["compile", &file, "--no-assets", "-o", dir.to_str().unwrap()]);
            assert_eq!(
                output.status.code(),
                Some(0),
                "{task}: {}",
                String::from_utf8_lossy(&output.stderr)
            );
            plans.push(std::fs::read(dir.join("plan.json")).unwrap());
        }
        assert_eq!(plans[0], plans[1], "{task}: two compiles differ");
        let plan: zerobot_compiler::Plan =
            serde_json::from_slice(&plans[0]).expect("the plan reads back");
        assert_eq!(plan.plan_version, zerobot_compiler::PLAN_VERSION);
        assert_eq!(plan.task.name, task);
        assert_eq!(plan.variants[0].name, "zerobot");
        // Every input's path, under base_dir, is the file whose hash the plan records.
        let base = out.path().join(format!("{task}_0")).join(&plan.base_dir);
        for input in &plan.inputs {
            let bytes = std::fs::read(base.join(&input.path)).expect("input exists");
            assert_eq!(
                blake3::hash(&bytes).to_hex().to_string(),
                input.blake3,
                "{}",
                input.path
            );
        }
    }
}

#[test]
fn the_multistage_book_plan_pushes_then_grasps_and_lifts() {
    let out = tempfile::TempDir::new().unwrap();
    let output = zerobot(&[
        "compile",
        "tasks/multistage_book.yaml",
        "--no-assets",
        "-o",
        out.path().to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(0));
    let plan: zerobot_compiler::Plan =
        serde_json::from_slice(&std::fs::read(out.path().join("plan.json")).unwrap()).unwrap();
    let names: Vec<&str> = plan.variants.iter().map(|v| v.name.as_str()).collect();
    assert_eq!(names, ["zerobot", "zb_noprior", "acdc_nn", "oracle_mesh"]);
    let method = &plan.variants[0];
    let stages: Vec<(&str, Vec<&str>)> = method
        .train
        .action_space
        .stages
        .iter()
        .map(|s| {
            (
                s.name.as_str(),
                s.contacts.iter().map(|c| c.name()).collect(),
            )
        })
        .collect();
    assert_eq!(stages, [("nudge", vec!["push"]), ("grasp", vec!["grasp"])]);
    assert_eq!(method.train.success.com_raised_at_least, Some(0.05));
    assert_eq!(method.train.episode_steps, 25);
    assert_eq!(method.sim.substeps, 10);
    assert_eq!(method.sim.background.len(), 2);

    // `grasp_base_waits` is off by default, and a plan leaves it out then (plans from before the
    // key read and hash as they did); true, it is written and read back.
    assert!(!method.train.action_space.grasp_base_waits);
    let text = std::fs::read_to_string(out.path().join("plan.json")).unwrap();
    assert!(!text.contains("grasp_base_waits"));
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["variants"][0]["train"]["action_space"]["grasp_base_waits"] = true.into();
    let waits: zerobot_compiler::Plan = serde_json::from_value(json).unwrap();
    assert!(waits.variants[0].train.action_space.grasp_base_waits);
    assert!(!waits.variants[1].train.action_space.grasp_base_waits);
    let written = serde_json::to_string(&waits).unwrap();
    assert_eq!(written.matches("\"grasp_base_waits\":true").count(), 1);

    // CCD is off by default and written so; a plan from before the key (when CCD was always on)
    // reads as on.
    assert!(plan.variants.iter().all(|v| !v.sim.ccd));
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    for variant in json["variants"].as_array_mut().unwrap() {
        assert_eq!(variant["sim"]["ccd"], false);
        variant["sim"].as_object_mut().unwrap().remove("ccd");
    }
    let older: zerobot_compiler::Plan = serde_json::from_value(json).unwrap();
    assert!(older.variants.iter().all(|v| v.sim.ccd));
}

#[test]
fn json_diagnostics_carry_file_line_column_code_and_help() {
    let dir = tempfile::TempDir::new().unwrap();
    let task = dir.path().join("bad.yaml");
    std::fs::write(&task, "version: 1\nname: x\nobjekt: {}\n").unwrap();
    let output = zerobot(&["validate", "--format", "json", task.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(1));
    let doc: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON on stdout");
    assert_eq!(doc["ok"], false);
    let diagnostics = doc["diagnostics"].as_array().unwrap();
    let unknown = diagnostics
        .iter()
        .find(|d| d["code"] == "spec::unknown_field")
        .expect("unknown key reported");
    assert_eq!(unknown["line"], 3);
    assert_eq!(unknown["column"], 1);
    assert_eq!(unknown["help"], "did you mean `object`?");
    assert_eq!(unknown["file"], task.to_str().unwrap());
    let codes: Vec<&str> = diagnostics
        .iter()
        .map(|d| d["code"].as_str().unwrap())
        .collect();
    assert_eq!(
        codes,
        [
            "spec::missing_field",
            "spec::missing_field",
            "spec::missing_field",
            "spec::unknown_field"
        ]
    );
}

#[test]
fn problems_exit_1_and_usage_errors_exit_2() {
    let dir = tempfile::TempDir::new().unwrap();
    let task = dir.path().join("broken.yaml");
    std::fs::write(&task, "version: [").unwrap();
    let output = zerobot(&[
        "compile",
        task.to_str().unwrap(),
        "-o",
        dir.path().join("out").to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&output.stderr).contains("spec::yaml_syntax"));
    assert!(
        !dir.path().join("out/plan.json").exists(),
        "no plan is written for a broken task"
    );
    assert_eq!(zerobot(&["compile"]).status.code(), Some(2));
    assert_eq!(zerobot(&["frobnicate"]).status.code(), Some(2));
    let missing = zerobot(&["validate", "no/such/task.yaml"]);
    assert_eq!(missing.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("cannot read the task file"));
}

#[test]
fn schema_command_prints_the_committed_schema() {
    let output = zerobot(&["schema"]);
    assert_eq!(output.status.code(), Some(0));
    let committed = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("schema/task.schema.json"),
    )
    .unwrap();
    assert_eq!(stdout(&output), committed);
}
