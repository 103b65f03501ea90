//! The runtime's commands end to end: `bench sim --json`, `render`, `sim`. Each compiles
//! slide_bowl with its assets into build/slide_bowl (cached after the first build); the tests
//! take turns so that a cold cache is built once, not three times at once.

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
