//! `metrics.csv` of every trainer has rows as wide as its header (PPO writes typed rows, CEM its
//! own columns with PPO's left empty): a reader that goes by column never reads a shifted table.

mod common;

use common::{stderr, zerobot};

fn check_widths(variant: &str) {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let output = zerobot(
        &[
            "train",
            "tasks/slide_bowl.yaml",
            "--variant",
            variant,
            "--envs",
            "2",
            "--max-iterations",
            "2",
            "--eval-episodes",
            "0",
            "-q",
            "-o",
            run.to_str().unwrap(),
            "--build-dir",
            dir.path().join("build").to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    let text = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines.next().expect("a header");
    let width = header.split(',').count();
    assert!(width > 10, "{header}");
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 2, "{variant}: one row per iteration\n{text}");
    for row in rows {
        assert_eq!(
            row.split(',').count(),
            width,
            "{variant}: a row of another width than the header\n{header}\n{row}"
        );
        assert!(
            row.split(',')
                .next()
                .is_some_and(|i| i.parse::<u64>().is_ok()),
            "{row}"
        );
    }
}

#[test]
fn ppo_rows_have_the_headers_width() {
    check_widths("zerobot");
}

#[test]
fn cem_rows_have_the_headers_width() {
    check_widths("trajopt_rew");
}
