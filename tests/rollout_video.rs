//! Rollout videos: `zerobot render RUN --rollout` and `zerobot eval RUN --video DIR`.

mod common;

use std::path::Path;

use common::{stderr, tiny_run, zerobot};

/// The frames of a GIF and its size.
fn decode_gif(path: &Path) -> (u16, u16, usize) {
    let file = std::fs::File::open(path).expect("the GIF exists");
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options.read_info(file).expect("a GIF header");
    let (width, height) = (decoder.width(), decoder.height());
    let mut frames = 0;
    while decoder.read_next_frame().expect("a GIF frame").is_some() {
        frames += 1;
    }
    (width, height, frames)
}

/// The number before ` frames` in `text`.
fn frames_said(text: &str) -> usize {
    let at = text.find(" frames").expect("the frame count");
    let digits: String = text[..at]
        .chars()
        .rev()
        .take_while(char::is_ascii_digit)
        .collect();
    digits.chars().rev().collect::<String>().parse().unwrap()
}

#[test]
fn a_rollout_video_shows_the_evaluations_episodes_and_is_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let run = tiny_run("tasks/slide_bowl.yaml", dir.path());
    let run_arg = run.to_str().unwrap();
    let gif_a = dir.path().join("a.gif");
    let gif_b = dir.path().join("b.gif");
    let render = |path: &Path| {
        zerobot(
            &[
                "render",
                run_arg,
                "--rollout",
                "--envs",
                "2",
                "--width",
                "96",
                "-o",
                path.to_str().unwrap(),
            ],
            &[],
        )
    };
    let first = render(&gif_a);
    assert_eq!(first.status.code(), Some(0), "{}", stderr(&first));
    let said = String::from_utf8_lossy(&first.stdout).into_owned();
    assert_eq!(render(&gif_b).status.code(), Some(0));
    assert_eq!(
        std::fs::read(&gif_a).unwrap(),
        std::fs::read(&gif_b).unwrap(),
        "the same seed gives the same video"
    );
    let (width, height, frames) = decode_gif(&gif_a);
    // Two tiles side by side, 96 px each, 4 px gaps; slide_bowl's 20 control steps, the start
    // and at least one contact frame.
    assert_eq!(width, 2 * 96 + 3 * 4);
    assert!(height > 72, "{height}");
    assert_eq!(frames, frames_said(&said), "{said}");
    assert!(frames >= 22, "{frames} frames");

    // The episodes are the evaluation's: the same successes as `zerobot eval` on the same seeds.
    let eval = zerobot(
        &["eval", run_arg, "--envs", "2", "--episodes", "1", "--json"],
        &[],
    );
    assert_eq!(eval.status.code(), Some(0), "{}", stderr(&eval));
    let result: serde_json::Value = serde_json::from_slice(&eval.stdout).unwrap();
    let successes = result["successes"].as_u64().unwrap();
    assert!(
        said.contains(&format!("; {successes} of 2 succeeded")),
        "{said} vs eval {result}"
    );

    // `eval --video` writes the video and evaluates exactly as without it.
    let videos = dir.path().join("videos");
    let with_video = zerobot(
        &[
            "eval",
            run_arg,
            "--envs",
            "2",
            "--episodes",
            "1",
            "--json",
            "--video",
            videos.to_str().unwrap(),
            "--video-envs",
            "1",
        ],
        &[],
    );
    assert_eq!(with_video.status.code(), Some(0), "{}", stderr(&with_video));
    assert_eq!(with_video.stdout, eval.stdout);
    let (width, _, frames) = decode_gif(&videos.join("eval.gif"));
    assert_eq!(width, 320 + 2 * 4);
    assert_eq!(frames, frames_said(&stderr(&with_video)));
}

#[test]
fn a_video_format_that_cannot_be_written_is_refused_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rollout.avi");
    // No run directory is read before the path is checked.
    let output = zerobot(
        &[
            "render",
            "no/such/run",
            "--rollout",
            "-o",
            path.to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(output.status.code(), Some(1));
    assert!(
        stderr(&output).contains("cannot write a `.avi` video; give a path ending in .gif or .mp4"),
        "{}",
        stderr(&output)
    );
    assert!(!path.exists());
    let missing = zerobot(&["render", "no/such/run", "--rollout", "-o", "x.gif"], &[]);
    assert_eq!(missing.status.code(), Some(1));
    assert!(
        stderr(&missing).contains("no/such/run/run.json"),
        "{}",
        stderr(&missing)
    );
}

#[test]
fn eval_outcomes_say_where_every_episode_ended_and_agree_with_its_success() {
    let dir = tempfile::tempdir().unwrap();
    let run = tiny_run("tasks/slide_bowl.yaml", dir.path());
    let run_arg = run.to_str().unwrap();
    let args = ["eval", run_arg, "--envs", "3", "--episodes", "2", "--json"];
    let plain = zerobot(&args, &[]);
    assert_eq!(plain.status.code(), Some(0), "{}", stderr(&plain));
    let csv_path = dir.path().join("outcomes.csv");
    let mut with = args.to_vec();
    with.extend(["--outcomes", csv_path.to_str().unwrap()]);
    let output = zerobot(&with, &[]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    // Writing the outcomes changes nothing in the evaluation.
    assert_eq!(output.stdout, plain.stdout);
    let result: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();

    let text = std::fs::read_to_string(&csv_path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    assert_eq!(rows.len(), 6, "one row per episode:\n{text}");
    let number = |row: &[String], name: &str| row[column(name)].parse::<f64>().unwrap();
    let mut successes = 0;
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row.len(), header.len(), "{text}");
        // Rounds of 3 envs, in order.
        assert_eq!(
            (number(row, "round"), number(row, "env")),
            ((k / 3) as f64, (k % 3) as f64)
        );
        let (x, y, z) = (
            number(row, "error_x_m"),
            number(row, "error_y_m"),
            number(row, "error_z_m"),
        );
        let distance = number(row, "distance_m");
        assert!(
            (distance - (x * x + y * y + z * z).sqrt()).abs() < 1e-5,
            "{row:?}"
        );
        // slide_bowl's goal is 15 cm along −x: the error along it is −x.
        assert!((number(row, "along_goal_m") + x).abs() < 1e-5, "{row:?}");
        // Its only criterion: within 3 cm of the goal.
        let success = number(row, "success") == 1.0;
        successes += usize::from(success);
        if success {
            assert!(distance <= 0.03 + 1e-5, "{row:?}");
        } else {
            assert!(distance > 0.03 - 1e-5, "{row:?}");
        }
        assert!(row[column("joint_value")].is_empty(), "no articulation");
    }
    assert_eq!(successes as u64, result["successes"].as_u64().unwrap());
    let said = stderr(&output);
    assert!(
        said.contains(&format!("6 episode outcomes → {}", csv_path.display())),
        "{said}"
    );
}
