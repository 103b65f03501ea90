//! `zerobot sweep` and `zerobot report` end to end on a tiny sweep (slide_bowl, a few seconds of
//! training per run): the results file's schema, a rerun that redoes nothing, a killed sweep that
//! resumes only its unfinished run, and the report of what finished.

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn zerobot() -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_zerobot"));
    command.env(
        "ZEROBOT_BUILD_DIR",
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("build"),
    );
    command.current_dir(env!("CARGO_MANIFEST_DIR"));
    command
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

/// A sweep of slide_bowl × zerobot × `seeds` with `seconds` of training per run and a tiny
/// evaluation in both worlds, written into `dir`.
fn tiny_sweep(dir: &Path, seeds: u32, seconds: f64) -> std::path::PathBuf {
    let task = Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks/slide_bowl.yaml");
    let text = format!(
        "version: 1\nsweep: tiny\ntasks: [{}]\nvariants: [zerobot]\nseeds: {seeds}\n\
         time_limit_s: {seconds}\nevaluation: {{envs: 2, episodes: 1, on: [trained, transfer]}}\n\
         executor: {{jobs: 1, threads_per_job: 1}}\n",
        task.display()
    );
    let path = dir.join("tiny.yaml");
    std::fs::write(&path, text).expect("write the sweep file");
    path
}

fn results(dir: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(dir.join("results.jsonl")).expect("results.jsonl");
    text.lines()
        .map(|l| serde_json::from_str(l).expect("one JSON object per line"))
        .collect()
}

fn metrics_iterations(run: &Path) -> Vec<u64> {
    let text = std::fs::read_to_string(run.join("metrics.csv")).expect("metrics.csv");
    text.lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .next()
                .and_then(|v| v.parse().ok())
                .expect("iteration")
        })
        .collect()
}

#[test]
fn a_sweep_runs_resumes_after_a_kill_and_reports() {
    let scratch = tempfile::tempdir().expect("tempdir");
    let sweep = tiny_sweep(scratch.path(), 2, 6.0);
    let out = scratch.path().join("out");
    let (sweep_arg, out_arg) = (sweep.to_str().expect("utf-8"), out.to_str().expect("utf-8"));

    // Start it, and kill it (the sweep and the run it started) once the first run is done and
    // the second has trained for a while.
    let mut child = zerobot()
        .args(["sweep", sweep_arg, "-o", out_arg])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("zerobot sweep starts");
    let first = out.join("default/slide_bowl-zerobot-s0/record.json");
    let second = out.join("default/slide_bowl-zerobot-s1");
    let started = Instant::now();
    while !(first.is_file() && second.join("metrics.csv").is_file()) {
        assert!(
            started.elapsed() < Duration::from_secs(600),
            "the first run never finished"
        );
        assert!(
            child.try_wait().expect("wait").is_none(),
            "the sweep ended early"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    std::thread::sleep(Duration::from_secs(2));
    let run_pid = std::fs::read_to_string(second.join("lock")).ok();
    child.kill().expect("kill the sweep");
    let _ = child.wait();
    if let Some(pid) = run_pid.and_then(|p| p.trim().parse::<i32>().ok()) {
        let _ = Command::new("kill").args(["-9", &pid.to_string()]).status();
        while Path::new("/proc").join(pid.to_string()).exists() {
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    assert!(!second.join("record.json").exists());
    let first_record = std::fs::read_to_string(&first).expect("record");
    // A run killed before its first checkpoint starts again; one killed after it resumes.
    let had_checkpoint = second.join("checkpoint").exists();

    // Run again: the finished run is skipped, the killed one resumes and finishes.
    let output = zerobot()
        .args(["sweep", sweep_arg, "-o", out_arg])
        .output()
        .expect("runs");
    assert_success(&output);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(stdout.contains("2 cells: 1 done, 1 to run"), "{stdout}");
    assert_eq!(
        std::fs::read_to_string(&first).expect("record"),
        first_record
    );
    let log = std::fs::read_to_string(second.join("log.txt")).expect("log");
    assert_eq!(log.contains("resumed"), had_checkpoint, "{log}");
    let iterations = metrics_iterations(&second);
    assert!(
        iterations.windows(2).all(|w| w[1] == w[0] + 1) && iterations.first() == Some(&1),
        "the resumed run redid or skipped iterations: {iterations:?}"
    );

    let rows = results(&out);
    assert_eq!(rows.len(), 2);
    for (seed, row) in rows.iter().enumerate() {
        assert_eq!(common::sorted_keys(row), common::SWEEP_RECORD_KEYS, "{row}");
        assert_eq!(row["format"], 1);
        assert_eq!(row["sweep"], "tiny");
        assert_eq!(row["group"], "default");
        assert_eq!(row["task"], "slide_bowl");
        assert_eq!(row["variant"], "zerobot");
        assert_eq!(row["seed"], seed as u64);
        assert_eq!(row["plan_hash"].as_str().map(str::len), Some(64));
        assert!(
            row["mesh_time_s"].as_f64().is_some_and(|t| t > 0.0),
            "{row}"
        );
        assert!(row["env_steps"].as_u64().is_some_and(|n| n > 0));
        assert_eq!(row["reached"], row["time_to_threshold_s"].is_number());
        for eval in ["self_eval", "transfer_eval"] {
            let e = &row[eval];
            assert_eq!(e["episodes"], 2, "{row}");
            let rate = e["success_rate"].as_f64().expect("rate");
            assert!(e["ci95_low"].as_f64() <= Some(rate) && Some(rate) <= e["ci95_high"].as_f64());
        }
        assert!(row["transfer_eval"]["contacts_chosen"].is_u64());
        assert!(row["curve"].is_array());
    }

    // A third run does nothing.
    let again = zerobot()
        .args(["sweep", sweep_arg, "-o", out_arg])
        .output()
        .expect("runs");
    assert_success(&again);
    assert!(String::from_utf8_lossy(&again.stdout).contains("2 cells: 2 done, 0 to run"));

    // The report of the finished sweep.
    let report = scratch.path().join("report");
    let output = zerobot()
        .args(["report", out_arg, "-o", report.to_str().expect("utf-8")])
        .output()
        .expect("runs");
    assert_success(&output);
    for file in [
        "report.md",
        "transfer_success.png",
        "transfer_success.svg",
        "cumulative_success.svg",
    ] {
        let bytes = std::fs::read(report.join(file)).unwrap_or_default();
        assert!(!bytes.is_empty(), "{file} is missing or empty");
    }
}

#[test]
fn a_sweep_file_with_problems_is_refused_with_located_diagnostics() {
    let scratch = tempfile::tempdir().expect("tempdir");
    let path = scratch.path().join("bad.yaml");
    std::fs::write(
        &path,
        "version: 1\nsweep: bad\ntasks: [nothing/*.yaml]\nvariants: [zerobot]\nseeds: 0\n",
    )
    .expect("write");
    let output = zerobot()
        .args(["sweep", path.to_str().expect("utf-8"), "--dry-run"])
        .output()
        .expect("runs");
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("bad.yaml:5:"), "{stderr}");
}
