//! The runtime's commands end to end: `bench sim --json`, `render`, `sim`. Each compiles
//! slide_bowl with its assets into `<ZEROBOT_BUILD_DIR>/slide_bowl` (under cargo's target
//! directory, cached after the first build); the tests take turns so that a cold cache is built
//! once, not three times at once.

mod common;

use std::process::{Command, Output};
use std::sync::Mutex;

static BUILD_DIR: Mutex<()> = Mutex::new(());

fn zerobot(args: &[&str]) -> Output {
    let _turn = BUILD_DIR
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    Command::new(env!("CARGO_BIN_EXE_zerobot"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("ZEROBOT_BUILD_DIR", common::build_root())
        .output()
        .expect("zerobot runs")
}

fn assert_success(output: &Output) {
    assert_eq!(
        output.status.code(),
        Some(0),
        "stdout: {}\nstderr: {}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
}

#[test]
fn bench_sim_json_prints_one_line_with_the_six_keys() {
    let output = zerobot(&[
        "bench",
        "sim",
        "tasks/slide_bowl.yaml",
        "--threads",
        "1",
        "--envs",
        "4",
        "--steps",
        "5",
        "--json",
    ]);
    assert_success(&output);
    let stdout = String::from_utf8_lossy(&output.stdout);
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 1, "{stdout}");
    let row: serde_json::Value = serde_json::from_str(lines[0]).expect("a JSON line");
    let object = row.as_object().expect("a JSON object");
    let mut keys: Vec<&str> = object.keys().map(String::as_str).collect();
    keys.sort_unstable();
    assert_eq!(
        keys,
        [
            "control_steps_per_s",
            "envs",
            "physics_steps_per_s",
            "task",
            "threads",
            "us_per_world_step"
        ]
    );
    assert_eq!(row["task"], "slide_bowl");
    assert_eq!(row["threads"], 1);
    assert_eq!(row["envs"], 4);
    for key in [
        "physics_steps_per_s",
        "control_steps_per_s",
        "us_per_world_step",
    ] {
        let value = row[key].as_f64().expect("a number");
        assert!(value.is_finite() && value > 0.0, "{key} = {value}");
    }
}

#[test]
fn render_writes_a_png_of_twice_the_view_with_the_scene_in_the_middle() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("s.png");
    let path_text = path.to_string_lossy().into_owned();
    let output = zerobot(&["render", "tasks/slide_bowl.yaml", "-o", &path_text]);
    assert_success(&output);
    let picture = image::open(&path).expect("a PNG").to_rgb8();
    // The slide_bowl view is 320×240: small, so the picture is twice that.
    assert_eq!(picture.dimensions(), (640, 480));
    let corner = *picture.get_pixel(0, 0);
    let centre_differs = (280..360)
        .flat_map(|u| (200..280).map(move |v| (u, v)))
        .filter(|&(u, v)| *picture.get_pixel(u, v) != corner)
        .count();
    assert!(
        centre_differs > 3000,
        "{centre_differs} centre pixels differ from the corner"
    );
    // Nothing left behind but the picture.
    let entries = std::fs::read_dir(dir.path()).expect("read dir").count();
    assert_eq!(entries, 1);
}

#[test]
fn sim_runs_four_envs_for_twenty_steps_and_exits_0() {
    let output = zerobot(&[
        "sim",
        "tasks/slide_bowl.yaml",
        "--envs",
        "4",
        "--steps",
        "20",
    ]);
    assert_success(&output);
    let stdout = String::from_utf8_lossy(&output.stdout);
    for line in [
        "episodes finished",
        "success rate",
        "NaN resets",
        "physics steps/s",
    ] {
        assert!(stdout.contains(line), "no `{line}` in:\n{stdout}");
    }
}

fn metrics_rows(run: &std::path::Path) -> Vec<String> {
    let text = std::fs::read_to_string(run.join("metrics.csv")).expect("metrics.csv");
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let header = lines.remove(0);
    assert!(
        header.starts_with("iteration,wall_s,env_steps,episodes,success_rate,"),
        "{header}"
    );
    for column in [
        "mean_return",
        "candidates_sampled",
        "candidates_valid",
        "nan_resets",
    ] {
        assert!(
            header.split(',').any(|c| c == column),
            "no {column} in {header}"
        );
    }
    lines
}

#[test]
fn train_writes_a_run_resumes_it_and_eval_reads_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = dir.path().join("run");
    let run_arg = run.to_str().expect("utf-8 path");
    let output = zerobot(&[
        "train",
        "tasks/slide_bowl.yaml",
        "--seed",
        "3",
        "--envs",
        "2",
        "--max-iterations",
        "1",
        "--eval-episodes",
        "1",
        "-o",
        run_arg,
    ]);
    assert_success(&output);
    for file in [
        "run.json",
        "plan.json",
        "metrics.csv",
        "checkpoint/model.bpk",
        "checkpoint/optimizer.bpk",
        "checkpoint/state.json",
        "eval.json",
    ] {
        assert!(run.join(file).is_file(), "{file} missing");
    }
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("run.json")).expect("run.json"))
            .expect("JSON");
    assert_eq!(info["seed"], 3);
    assert_eq!(info["variant"], "zerobot");
    assert!(info["git_revision"].as_str().is_some_and(|r| !r.is_empty()));
    // Built in a git checkout, the binary names the commit it was built from, whatever
    // directory it runs in (build.rs).
    if let Some(built) = option_env!("ZEROBOT_BUILD_REVISION").filter(|r| !r.is_empty()) {
        assert_eq!(info["git_revision"], built);
        assert_eq!(built.len(), 40, "{built}");
    }
    assert_eq!(metrics_rows(&run).len(), 1);

    // A second train into the same directory is refused; --resume goes on from iteration 1.
    let again = zerobot(&["train", "tasks/slide_bowl.yaml", "-o", run_arg]);
    assert_eq!(again.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--resume"));
    let resumed = zerobot(&[
        "train",
        "--resume",
        run_arg,
        "--max-iterations",
        "2",
        "--eval-episodes",
        "0",
    ]);
    assert_success(&resumed);
    let rows = metrics_rows(&run);
    assert_eq!(rows.len(), 2, "{rows:?}");
    assert!(rows[0].starts_with("1,") && rows[1].starts_with("2,"));

    for world in [
        &[][..],
        &["--transfer"][..],
        &["--transfer", "--tracking-noise", "0.005,2"][..],
    ] {
        let mut args = vec!["eval", run_arg, "--envs", "2", "--episodes", "1", "--json"];
        args.extend_from_slice(world);
        let output = zerobot(&args);
        assert_success(&output);
        let result: serde_json::Value =
            serde_json::from_slice(&output.stdout).expect("one JSON object");
        assert_eq!(result["episodes"], 2);
        let rate = result["success_rate"].as_f64().expect("a rate");
        let low = result["ci95_low"].as_f64().expect("low");
        let high = result["ci95_high"].as_f64().expect("high");
        assert!((0.0..=1.0).contains(&rate) && low <= rate && rate <= high);
    }
    let missing = zerobot(&["eval", dir.path().to_str().expect("utf-8")]);
    assert_eq!(missing.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("run.json"));
}

#[test]
fn the_trajopt_baseline_trains_an_open_loop_sequence_resumes_and_evaluates() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = dir.path().join("run");
    let run_arg = run.to_str().expect("utf-8 path");
    let output = zerobot(&[
        "train",
        "tasks/slide_bowl.yaml",
        "--variant",
        "trajopt_rew",
        "--envs",
        "4",
        "--max-iterations",
        "2",
        "--eval-episodes",
        "1",
        "-o",
        run_arg,
    ]);
    assert_success(&output);
    let state: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(run.join("checkpoint/cem.json")).expect("cem.json"),
    )
    .expect("JSON");
    assert_eq!(state["iteration"], 2);
    assert_eq!(state["action_size"], 7);
    let steps = state["steps"].as_u64().expect("steps") as usize;
    assert_eq!(state["mean"].as_array().expect("mean").len(), steps * 7);
    assert!(run.join("eval.json").is_file());
    let resumed = zerobot(&[
        "train",
        "--resume",
        run_arg,
        "--max-iterations",
        "3",
        "--eval-episodes",
        "0",
    ]);
    assert_success(&resumed);
    let rows = metrics_rows(&run);
    assert_eq!(rows.len(), 3, "{rows:?}");
    let eval = zerobot(&["eval", run_arg, "--envs", "2", "--episodes", "1", "--json"]);
    assert_success(&eval);
    let result: serde_json::Value = serde_json::from_slice(&eval.stdout).expect("one JSON object");
    assert_eq!(result["episodes"], 2);
}

#[test]
fn train_refuses_a_budget_or_env_count_that_is_not_positive_before_writing_anything() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = dir.path().join("run");
    let run_arg = run.to_str().expect("utf-8 path");
    for (flag, value, says) in [
        (
            "--time-limit",
            "nan",
            "finite number of seconds above 0, not nan",
        ),
        (
            "--time-limit",
            "-3",
            "finite number of seconds above 0, not -3",
        ),
        (
            "--time-limit",
            "0",
            "finite number of seconds above 0, not 0",
        ),
        (
            "--time-limit",
            "inf",
            "finite number of seconds above 0, not inf",
        ),
        ("--time-limit", "soon", "`soon` is not a number of seconds"),
        ("--envs", "0", "from 1 to 65536, not `0`"),
    ] {
        let output = zerobot(&["train", "tasks/slide_bowl.yaml", flag, value, "-o", run_arg]);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{flag} {value}: {stderr}");
        assert!(stderr.contains(says), "{flag} {value}: {stderr}");
        assert!(!run.exists(), "{flag} {value} wrote {}", run.display());
    }
}

#[test]
fn a_run_whose_build_directory_was_cleaned_says_how_to_rebuild_it_and_works_after() {
    let dir = tempfile::tempdir().expect("tempdir");
    let build = dir.path().join("build");
    let run = common::tiny_run("tasks/slide_bowl.yaml", dir.path());
    let (build_arg, run_arg) = (build.to_str().expect("utf-8"), run.to_str().expect("utf-8"));
    std::fs::remove_dir_all(build.join("real2sim")).expect("clean the assets");
    let eval = ["eval", run_arg, "--envs", "2", "--episodes", "1", "--json"];
    let refused = zerobot(&eval);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains(&format!(
            "rebuild them with `zerobot compile tasks/slide_bowl.yaml -o {build_arg}`"
        )),
        "{stderr}"
    );
    let resumed = zerobot(&["train", "--resume", run_arg, "--max-iterations", "2"]);
    assert_eq!(resumed.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&resumed.stderr).contains("is missing"));
    // Nothing of the run was lost: the same compile rebuilds the same assets and it evaluates.
    assert_success(&zerobot(&[
        "compile",
        "tasks/slide_bowl.yaml",
        "-o",
        build_arg,
    ]));
    assert_success(&zerobot(&eval));
}

#[test]
fn the_articulated_microwave_simulates_from_its_fitted_parts_and_not_without_them() {
    let dir = tempfile::tempdir().expect("tempdir");
    let without = zerobot(&[
        "sim",
        "tasks/open_microwave.yaml",
        "--no-assets",
        "--envs",
        "2",
        "--steps",
        "1",
        "-o",
        dir.path().to_str().expect("utf-8"),
    ]);
    let stderr = String::from_utf8_lossy(&without.stderr);
    assert_eq!(without.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("`geometry: urdf`"), "{stderr}");
    let output = zerobot(&[
        "sim",
        "tasks/open_microwave.yaml",
        "--envs",
        "2",
        "--steps",
        "31",
        "-o",
        dir.path().to_str().expect("utf-8"),
    ]);
    assert_success(&output);
    let stdout = String::from_utf8_lossy(&output.stdout);
    // 31 control steps of 30-step episodes: each of the two envs finished one episode.
    let finished = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("episodes finished"))
        .unwrap_or_else(|| panic!("no episode count in\n{stdout}"));
    assert_eq!(finished.split_whitespace().nth(2), Some("2"), "{finished}");
    assert!(stdout.contains("NaN resets                0"), "{stdout}");
}

#[test]
fn the_seven_paper_tasks_build_from_their_plans_and_step() {
    // All seven compile with their real2sim assets (cached in the build root); the articulated
    // microwave's links are its fitted mesh cut by the task's segmentation.
    for (task, assets) in [
        ("multistage_book", true),
        ("push_up_ramp", true),
        ("slide_bowl", true),
        ("novel_poses", true),
        ("pull_from_shelf", true),
        ("grasp_handle", true),
        ("open_microwave", true),
    ] {
        let file = format!("tasks/{task}.yaml");
        let mut args = vec!["sim", file.as_str(), "--envs", "2", "--steps", "3"];
        if !assets {
            args.push("--no-assets");
        }
        let output = zerobot(&args);
        assert_success(&output);
        let stdout = String::from_utf8_lossy(&output.stdout);
        assert!(
            stdout.starts_with(&format!("{task} ("))
                && stdout.contains("NaN resets                0"),
            "{task}:\n{stdout}"
        );
    }
}
