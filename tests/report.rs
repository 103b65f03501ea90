//! `write_report` on a small realistic sweep: 2 tasks × 3 methods × 3 seeds, one cell with a
//! single run, runs that did not reach the threshold, one run without a transfer evaluation and
//! the torn last line of a killed sweep (tests/fixtures/sweep/results.jsonl).

use std::path::{Path, PathBuf};

use zerobot::sweep::report::{
    BAR_FIGURE_SIZE, CURVE_FIGURE_SIZE, CURVE_STROKE, FigureKind, FigureSummary, ReportSummary,
    write_report,
};
use zerobot::sweep::results::read;

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/sweep/results.jsonl")
}

fn report(out: &Path) -> ReportSummary {
    let (records, skipped) = read(&fixture()).unwrap();
    write_report(&records, skipped.len(), out).unwrap()
}

fn figure<'a>(summary: &'a ReportSummary, kind: &FigureKind) -> &'a FigureSummary {
    summary
        .figures
        .iter()
        .find(|f| &f.kind == kind)
        .unwrap_or_else(|| panic!("no {kind:?} figure"))
}

/// The opening tags `<name ...>` of an SVG document.
fn tags<'a>(svg: &'a str, name: &str) -> Vec<&'a str> {
    svg.split('<')
        .filter(|t| t.starts_with(name) && t[name.len()..].starts_with(char::is_whitespace))
        .collect()
}

/// The cells of the table row of `task` and `method` in report.md.
fn row(markdown: &str, task: &str, method: &str) -> Vec<String> {
    let prefix = format!("| {task} | {method} |");
    let line = markdown
        .lines()
        .find(|l| l.starts_with(&prefix))
        .unwrap_or_else(|| panic!("no row {prefix} in\n{markdown}"));
    line.trim_matches('|')
        .split('|')
        .map(|c| c.trim().to_string())
        .collect()
}

#[test]
fn the_fixture_reads_as_sixteen_runs_and_one_torn_line() {
    let (records, skipped) = read(&fixture()).unwrap();
    assert_eq!(records.len(), 16);
    assert_eq!(skipped.len(), 1);
    assert_eq!(skipped[0].0, 17);
}

#[test]
fn every_figure_and_the_summary_are_written_and_nothing_else() {
    let dir = tempfile::tempdir().unwrap();
    let summary = report(dir.path());
    let mut expected: Vec<String> = [
        "transfer_success",
        "self_success",
        "cumulative_success",
        "learning_curves_push_up_ramp",
        "learning_curves_slide_bowl",
    ]
    .iter()
    .flat_map(|stem| [format!("{stem}.png"), format!("{stem}.svg")])
    .chain(["report.md".to_string()])
    .collect();
    expected.sort();
    let mut written: Vec<String> = summary
        .files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    written.sort();
    assert_eq!(written, expected);
    // No temporary files left behind by the atomic writes.
    let mut on_disk: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    on_disk.sort();
    assert_eq!(on_disk, expected);
    for file in &summary.files {
        assert!(
            std::fs::metadata(file).unwrap().len() > 0,
            "{file:?} is empty"
        );
    }
    assert_eq!((summary.runs, summary.skipped), (16, 1));
}

#[test]
fn pngs_decode_at_their_stated_size_with_text_and_every_method_colour() {
    let dir = tempfile::tempdir().unwrap();
    let summary = report(dir.path());
    assert_eq!(summary.figures.len(), 5);
    for figure in &summary.figures {
        let expected = match figure.kind {
            FigureKind::TransferSuccess | FigureKind::SelfSuccess => BAR_FIGURE_SIZE,
            _ => CURVE_FIGURE_SIZE,
        };
        assert_eq!(figure.size, expected);
        let picture = image::open(&figure.png).unwrap().to_rgb8();
        assert_eq!(picture.dimensions(), expected, "{:?}", figure.png);
        // The title strip has dark glyph pixels: the font was found and drawn.
        let dark_in_title = (0..picture.width())
            .flat_map(|x| (0..40).map(move |y| (x, y)))
            .filter(|&(x, y)| picture.get_pixel(x, y).0.iter().all(|&c| c < 100))
            .count();
        assert!(dark_in_title > 200, "{:?}: no title text", figure.png);
        for series in &figure.series {
            let drawn = picture.pixels().filter(|p| p.0 == series.colour).count();
            assert!(
                drawn > 50,
                "{}: {} barely drawn",
                figure.title,
                series.method
            );
        }
    }
}

#[test]
fn svgs_have_one_series_per_method() {
    let dir = tempfile::tempdir().unwrap();
    let summary = report(dir.path());
    let methods = ["zerobot", "zb_noprior", "zerobot [no_warmup]"];

    // Every figure has text elements with the title.
    for figure in &summary.figures {
        let svg = std::fs::read_to_string(&figure.svg).unwrap();
        assert!(
            svg.contains(&figure.title),
            "{:?} lacks its title",
            figure.svg
        );
        assert!(svg.contains("font-family=\"sans-serif\""));
    }

    // Fig. 4: a bar per task for each method (each has runs on both tasks), and a legend swatch.
    let bars = figure(&summary, &FigureKind::TransferSuccess);
    let names: Vec<&str> = bars.series.iter().map(|s| s.method.as_str()).collect();
    assert_eq!(names, methods);
    let svg = std::fs::read_to_string(&bars.svg).unwrap();
    for series in &bars.series {
        let fill = format!("fill=\"{}\"", series.svg_colour());
        let rects = tags(&svg, "rect")
            .iter()
            .filter(|t| t.contains(&fill))
            .count();
        assert_eq!(rects, 2 + 1, "{}", series.method);
    }

    // Fig. 5: one step curve per method, over both tasks.
    let cumulative = figure(&summary, &FigureKind::CumulativeSuccess);
    let runs: Vec<usize> = cumulative.series.iter().map(|s| s.runs).collect();
    assert_eq!(runs, [6, 6, 4]);
    let svg = std::fs::read_to_string(&cumulative.svg).unwrap();
    let width = format!("stroke-width=\"{CURVE_STROKE}\"");
    for series in &cumulative.series {
        let stroke = format!("stroke=\"{}\"", series.svg_colour());
        let curves = tags(&svg, "polyline")
            .iter()
            .filter(|t| t.contains(&stroke) && t.contains(&width))
            .count();
        assert_eq!(curves, 1, "{}", series.method);
    }
    // Reached: zerobot 2 + 3, zb_noprior 3 + 1, zerobot [no_warmup] 2 + 1.
    for legend in [
        "5 of 6 runs reached",
        "4 of 6 runs reached",
        "3 of 4 runs reached",
    ] {
        assert!(svg.contains(legend), "no {legend:?} in the legend");
    }

    // Fig. 6: a mean curve per method, and a band for each method with more than one run.
    let ramp = figure(
        &summary,
        &FigureKind::LearningCurves {
            task: "push_up_ramp".into(),
        },
    );
    let svg = std::fs::read_to_string(&ramp.svg).unwrap();
    let runs: Vec<usize> = ramp.series.iter().map(|s| s.runs).collect();
    assert_eq!(runs, [3, 3, 1]);
    for series in &ramp.series {
        let stroke = format!("stroke=\"{}\"", series.svg_colour());
        let fill = format!("fill=\"{}\"", series.svg_colour());
        let curves = tags(&svg, "polyline")
            .iter()
            .filter(|t| t.contains(&stroke) && t.contains(&width))
            .count();
        let bands = tags(&svg, "polygon")
            .iter()
            .filter(|t| t.contains(&fill))
            .count();
        assert_eq!(curves, 1, "{}", series.method);
        assert_eq!(bands, usize::from(series.runs > 1), "{}", series.method);
    }
}

#[test]
fn a_method_keeps_its_colour_in_every_figure() {
    let dir = tempfile::tempdir().unwrap();
    let summary = report(dir.path());
    let transfer = figure(&summary, &FigureKind::TransferSuccess);
    for figure in &summary.figures {
        for series in &figure.series {
            let same = transfer
                .series
                .iter()
                .find(|s| s.method == series.method)
                .unwrap();
            assert_eq!(
                same.colour, series.colour,
                "{} in {}",
                series.method, figure.title
            );
        }
    }
    let colours: std::collections::HashSet<[u8; 3]> =
        transfer.series.iter().map(|s| s.colour).collect();
    assert_eq!(colours.len(), 3);
}

#[test]
fn the_summary_tables_count_runs_and_censor_unreached_ones() {
    let dir = tempfile::tempdir().unwrap();
    let summary = report(dir.path());
    let md = std::fs::read_to_string(&summary.markdown).unwrap();
    assert!(md.contains("16 finished runs read; 1 unparseable line of the results file skipped."));
    assert!(md.contains("## Group `default`"));
    assert!(md.contains("## Group `no_warmup`"));
    assert!(md.contains("a cell has 1 to 3 runs"));
    for figure in &summary.figures {
        let png = figure
            .png
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        assert!(md.contains(&format!("({png})")), "no link to {png}");
    }

    // slide_bowl / zerobot: 95 s, 120 s and one run that did not reach within 400 s.
    // Median: 120 s. IQM with 3 runs cuts none: (95 + 120 + 400) / 3 = 205 s.
    // Transfer: 41 + 44 + 30 of 150 episodes pooled; mean of 82, 88, 60 % is 76.7 %.
    let cells = row(&md, "slide_bowl", "zerobot");
    assert_eq!(cells[2], "3 (0, 1, 2)");
    assert_eq!(cells[3], "2/3");
    assert_eq!(cells[4], "120.0");
    assert_eq!(cells[5], "205.0");
    assert!(cells[6].starts_with("76.7 % ["), "{}", cells[6]);
    assert!(cells[7].starts_with("115/150 = 76.7 % ["), "{}", cells[7]);

    // push_up_ramp / zb_noprior: two of three did not reach: the median is above the budget;
    // IQM (310 + 400 + 400) / 3 = 370 s. Seed 1 has no transfer evaluation: its self
    // evaluation stands in (1203 of 2560), marked †.
    let cells = row(&md, "push_up_ramp", "zb_noprior");
    assert_eq!(cells[3], "1/3");
    assert_eq!(cells[4], "> budget (400 s)");
    assert_eq!(cells[5], "370.0");
    assert!(cells[6].ends_with('†'), "{}", cells[6]);
    assert!(cells[7].starts_with("1230/2660 = "), "{}", cells[7]);
    assert!(md.contains("push_up_ramp / zb_noprior / seed 1: no transfer evaluation"));

    // The cell with one run: no interval.
    let cells = row(&md, "push_up_ramp", "zerobot [no_warmup]");
    assert_eq!(cells[2], "1 (0)");
    assert_eq!(cells[3], "1/1");
    assert_eq!(cells[4], "330.0");
    assert_eq!(cells[5], "330.0");
    assert_eq!(cells[6], "66.0 % [–]");
}

#[test]
fn each_group_opens_with_a_task_by_method_table_at_a_glance() {
    let dir = tempfile::tempdir().unwrap();
    let summary = report(dir.path());
    let md = std::fs::read_to_string(&summary.markdown).unwrap();
    let default = md.split("## Group `default`").nth(1).unwrap();
    let (default, no_warmup) = default.split_once("## Group `no_warmup`").unwrap();
    assert!(default.contains("| task | zerobot | zb_noprior |\n|---|---:|---:|\n"));
    // slide_bowl / zerobot: transfer 82, 88, 60 % (76.7 %), self 86.3, 85.7, 55.0 % (75.7 %),
    // 2 of 3 reached, median 120 s. push_up_ramp / zb_noprior: seed 1's self evaluation stands
    // in for its transfer (†): 18, 47.0, 36 % (33.7 %); self 41.0, 47.0, 81.3 % (56.4 %); the
    // median above the 400 s budget.
    assert!(
        default.contains("| slide_bowl | 76.7 % (75.7 %; 2/3, 120.0) | "),
        "{default}"
    );
    assert!(
        default.contains(
            "| push_up_ramp | 75.3 % (86.3 %; 3/3, 150.0) | 33.7 % † (56.4 %; 1/3, > 400) |"
        ),
        "{default}"
    );
    assert!(no_warmup.contains("| task | zerobot [no_warmup] |\n"));
    assert!(
        no_warmup.contains("| push_up_ramp | 66.0 % (82.8 %; 1/1, 330.0) |"),
        "{no_warmup}"
    );
}

#[test]
fn the_report_is_the_same_twice() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (first, second) = (report(a.path()), report(b.path()));
    let md = |s: &ReportSummary| std::fs::read_to_string(&s.markdown).unwrap();
    assert_eq!(md(&first), md(&second));
    for (x, y) in first.figures.iter().zip(&second.figures) {
        assert_eq!(
            std::fs::read(&x.svg).unwrap(),
            std::fs::read(&y.svg).unwrap()
        );
    }
}

#[test]
fn no_runs_yet_gives_a_summary_and_no_figures() {
    let dir = tempfile::tempdir().unwrap();
    let summary = write_report(&[], 2, dir.path()).unwrap();
    assert!(summary.figures.is_empty());
    assert_eq!(summary.files, [dir.path().join("report.md")]);
    let md = std::fs::read_to_string(&summary.markdown).unwrap();
    assert!(
        md.contains("0 finished runs read; 2 unparseable lines"),
        "{md}"
    );
}

#[test]
fn the_notes_name_the_machines_and_the_cells_that_mix_them() {
    let markdown = |records: &[zerobot::sweep::results::RunRecord]| {
        let dir = tempfile::tempdir().unwrap();
        let summary = write_report(records, 0, dir.path()).unwrap();
        std::fs::read_to_string(&summary.markdown).unwrap()
    };
    let (mut records, _) = read(&fixture()).unwrap();
    // The fixture's records are from before the field: one "machine", not recorded.
    let md = markdown(&records);
    assert!(md.contains("- Machine: not recorded (16 runs)."), "{md}");

    for r in &mut records {
        r.machine = Some("AMD EPYC, 2 cores".into());
    }
    let md = markdown(&records);
    assert!(
        md.contains("- Machine: AMD EPYC, 2 cores (16 runs)."),
        "{md}"
    );

    // One run of slide_bowl / zerobot trained elsewhere: that cell, and only it, is named.
    let other = records
        .iter_mut()
        .find(|r| r.task == "slide_bowl" && r.variant == "zerobot" && r.group == "default")
        .unwrap();
    other.machine = Some("Intel Xeon, 2 cores".into());
    let md = markdown(&records);
    assert!(
        md.contains(
            "- **Machines: 2** — AMD EPYC, 2 cores (15 runs); Intel Xeon, 2 cores (1 run). \
             Wall-clock times"
        ),
        "{md}"
    );
    assert!(
        md.contains("cells with runs from several: slide_bowl / zerobot."),
        "{md}"
    );
}
