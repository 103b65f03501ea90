//! The Slurm executor against a real Slurm. CI brings one up, an instance of its own with an empty
//! queue (`scripts/slurm_local.sh start --instance ci --fresh`, `SLURM_CONF` pointing at it), and
//! runs this test explicitly (`cargo test --test slurm -- --ignored`); without a Slurm it cannot
//! run, so the plain test command leaves it out.

mod common;

use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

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

fn assert_success(output: &Output) -> String {
    assert_eq!(
        output.status.code(),
        Some(0),
        "stdout: {}\nstderr: {}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// 2 tasks × 2 variants × `seeds`, 3 s of training, a tiny evaluation in both worlds.
fn write_sweep(path: &Path, seeds: u32) {
    let tasks = Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks");
    let text = format!(
        "version: 1\nsweep: slurm_tiny\ntasks: [{a}, {b}]\nvariants: [zerobot, zb_noprior]\n\
         seeds: {seeds}\ntime_limit_s: 3\nevaluation: {{envs: 2, episodes: 1}}\n\
         executor: {{kind: slurm, threads_per_job: 1, time_per_run_min: 10}}\n",
        a = tasks.join("slide_bowl.yaml").display(),
        b = tasks.join("push_up_ramp.yaml").display(),
    );
    std::fs::write(path, text).expect("write the sweep file");
}

/// `zerobot sweep status` until every cell is done or none is queued any more.
fn wait(dir: &str, cells: usize, deadline: Duration) -> String {
    let started = Instant::now();
    loop {
        let status = assert_success(&zerobot(&["sweep", "status", dir]));
        let last = status.lines().last().unwrap_or_default().to_string();
        if last.contains(&format!("{cells} done")) {
            return status;
        }
        let queued = status
            .lines()
            .any(|l| l.starts_with("running") || l.starts_with("pending"));
        if !queued && started.elapsed() > Duration::from_secs(10) {
            return status;
        }
        assert!(
            started.elapsed() < deadline,
            "still waiting after {deadline:?}:\n{status}\nSlurm's queue:\n{}",
            queue()
        );
        std::thread::sleep(Duration::from_millis(500));
    }
}

/// Slurm's whole queue, for a failure message: a test job waiting behind someone else's says so.
fn queue() -> String {
    match Command::new("squeue")
        .args(["-a", "-r", "-o", "%i %j %T %M %R"])
        .output()
    {
        Ok(out) => format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ),
        Err(e) => format!("squeue did not run: {e}"),
    }
}

fn submitted_job(stdout: &str) -> String {
    stdout
        .lines()
        .find_map(|l| l.strip_prefix("submitted job array "))
        .and_then(|rest| rest.split_whitespace().next())
        .unwrap_or_else(|| panic!("no job id in:\n{stdout}"))
        .to_string()
}

#[test]
#[ignore = "needs a running Slurm: scripts/slurm_local.sh start, then cargo test --test slurm -- --ignored"]
fn a_sweep_runs_as_a_slurm_job_array_and_a_cancelled_task_is_resubmitted() {
    let scratch = tempfile::tempdir().expect("tempdir");
    let sweep = scratch.path().join("sweep.yaml");
    let out = scratch.path().join("out");
    let (sweep_arg, out_arg) = (sweep.to_str().expect("utf-8"), out.to_str().expect("utf-8"));
    write_sweep(&sweep, 1);

    let submitted = Instant::now();
    let stdout = assert_success(&zerobot(&["sweep", sweep_arg, "-o", out_arg]));
    assert!(
        stdout.contains("4 cells: 0 done, 0 queued in Slurm, 4 to submit"),
        "{stdout}"
    );
    submitted_job(&stdout);
    let results = out.join("results.jsonl");
    while std::fs::read_to_string(&results)
        .unwrap_or_default()
        .lines()
        .count()
        == 0
    {
        assert!(
            submitted.elapsed() < Duration::from_secs(600),
            "no result after 10 minutes; Slurm's queue:\n{}",
            queue()
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    eprintln!(
        "submit to first result: {:.1} s",
        submitted.elapsed().as_secs_f64()
    );
    let status = wait(out_arg, 4, Duration::from_secs(900));
    assert!(status.ends_with("4 cells: 4 done\n"), "{status}");
    eprintln!(
        "submit to the last of 4 results: {:.1} s",
        submitted.elapsed().as_secs_f64()
    );

    // The results file has a local run's format: every record parses with the same keys.
    let text = std::fs::read_to_string(&results).expect("results.jsonl");
    let rows: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON object per line"))
        .collect();
    assert_eq!(rows.len(), 4);
    for row in &rows {
        assert_eq!(common::sorted_keys(row), common::SWEEP_RECORD_KEYS, "{row}");
    }
    for row in &rows {
        assert_eq!(row["self_eval"]["episodes"], 2, "{row}");
        assert_eq!(row["transfer_eval"]["episodes"], 2, "{row}");
    }
    let report = scratch.path().join("report");
    assert_success(&zerobot(&[
        "report",
        out_arg,
        "-o",
        report.to_str().expect("utf-8"),
    ]));
    assert!(report.join("transfer_success.png").is_file() && report.join("report.md").is_file());

    // Nothing is submitted twice.
    let again = assert_success(&zerobot(&["sweep", sweep_arg, "-o", out_arg]));
    assert!(
        again.contains("4 cells: 4 done, 0 queued in Slurm, 0 to submit"),
        "{again}"
    );

    // A second seed: four more cells; one of them is cancelled before it runs, and only that
    // one is submitted again.
    write_sweep(&sweep, 2);
    let stdout = assert_success(&zerobot(&["sweep", sweep_arg, "-o", out_arg]));
    assert!(
        stdout.contains("8 cells: 4 done, 0 queued in Slurm, 4 to submit"),
        "{stdout}"
    );
    let job = submitted_job(&stdout);
    let cancelled = Command::new("scancel")
        .arg(format!("{job}_3"))
        .status()
        .expect("scancel runs");
    assert!(cancelled.success());
    let status = wait(out_arg, 8, Duration::from_secs(900));
    assert!(
        status.ends_with("8 cells: 7 done, 1 not started\n")
            || status.ends_with("8 cells: 7 done, 1 failed\n"),
        "{status}"
    );
    let stdout = assert_success(&zerobot(&["sweep", sweep_arg, "-o", out_arg]));
    assert!(
        stdout.contains("8 cells: 7 done, 0 queued in Slurm, 1 to submit"),
        "{stdout}"
    );
    let status = wait(out_arg, 8, Duration::from_secs(900));
    assert!(status.ends_with("8 cells: 8 done\n"), "{status}");
    let text = std::fs::read_to_string(&results).expect("results.jsonl");
    assert_eq!(text.lines().count(), 8);
}
