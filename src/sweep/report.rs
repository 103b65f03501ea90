//! `zerobot report`: the paper's figures and a Markdown summary from a sweep's results file
//! ([`results`](super::results)).
//!
//! - Fig. 4 `transfer_success.{png,svg}` (and `self_success` for the evaluation in the training
//!   world): grouped bars, task × method, the successes and episodes of a cell's runs pooled, with
//!   the Wilson 95 % interval of the pooled rate.
//! - Fig. 5 `cumulative_success.{png,svg}`: per method, how many runs had reached the task's
//!   threshold by wall-clock time t, counting mesh creation and training
//!   (`mesh_time_s + time_to_threshold_s`), over all tasks and seeds.
//! - Fig. 6 `learning_curves_<task>.{png,svg}`: per method, the maximum greedy success so far
//!   against training wall-clock seconds, mean over runs and its 95 % Student-t interval.
//! - `report.md`: per group, a task × method table of run counts, times to threshold (median and
//!   IQM, unreached runs censored at the time limit) and success rates (mean over runs with a
//!   seeded bootstrap interval, and the pooled episodes).
//!
//! A method (series) is the run's variant, with `" [group]"` after it outside the `default`
//! group. Each method keeps one colour in every figure of a report. Every file is written to a
//! temporary file in `out/` and renamed over the old one, so a reader never sees half a figure.
//!
//! Text in the PNGs is drawn with DejaVu Sans compiled into the binary
//! (`src/sweep/fonts/DejaVuSans.ttf`, license beside it), so no system font is needed; the SVGs
//! name the `sans-serif` family and leave the glyphs to the viewer.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontStyle, register_font};
use thiserror::Error;
use zerobot_runtime::learn::eval::wilson_interval;
use zerobot_runtime::math::SplitMix64;
use zerobot_spec::Baseline;

use super::results::{Rate, RunRecord};

/// Pixel size of the bar charts (Fig. 4).
pub const BAR_FIGURE_SIZE: (u32, u32) = (1280, 720);
/// Pixel size of the curve figures (Fig. 5 and 6).
pub const CURVE_FIGURE_SIZE: (u32, u32) = (1200, 680);
/// Resamples of the bootstrap intervals in `report.md`.
pub const BOOTSTRAP_RESAMPLES: usize = 10_000;
/// Seed of the bootstrap intervals: the same results file gives the same report.
pub const BOOTSTRAP_SEED: u64 = 0x2026_0004_5EED;
/// The Markdown summary's file name.
pub const MARKDOWN_FILE: &str = "report.md";

/// The group whose methods are named by their variant alone.
const DEFAULT_GROUP: &str = "default";
/// Tableau 10: distinct, readable on white, friendly to the common colour-vision deficiencies.
const PALETTE: [RGBColor; 10] = [
    RGBColor(0x1F, 0x77, 0xB4),
    RGBColor(0xFF, 0x7F, 0x0E),
    RGBColor(0x2C, 0xA0, 0x2C),
    RGBColor(0xD6, 0x27, 0x28),
    RGBColor(0x94, 0x67, 0xBD),
    RGBColor(0x8C, 0x56, 0x4B),
    RGBColor(0xE3, 0x77, 0xC2),
    RGBColor(0x7F, 0x7F, 0x7F),
    RGBColor(0xBC, 0xBD, 0x22),
    RGBColor(0x17, 0xBE, 0xCF),
];
/// Stroke width of a method's curve; axes and grid lines are thinner, so a figure's series can be
/// told apart from its furniture (the tests count them in the SVG).
pub const CURVE_STROKE: u32 = 3;
const FONT: &str = "sans-serif";
const FONT_BYTES: &[u8] = include_bytes!("fonts/DejaVuSans.ttf");
const LEGEND_WIDTH: u32 = 330;

#[derive(Debug, Error)]
pub enum ReportError {
    #[error("cannot create the report folder {path}")]
    CreateDir {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot write {path}")]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot encode {path} as PNG")]
    EncodePng {
        path: PathBuf,
        #[source]
        source: image::ImageError,
    },
    #[error("cannot draw {figure}: {message}")]
    Draw { figure: String, message: String },
    #[error("the font compiled into the binary (src/sweep/fonts/DejaVuSans.ttf) does not parse")]
    Font,
}

/// What [`write_report`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportSummary {
    /// Every file written, in the order written (`report.md` last).
    pub files: Vec<PathBuf>,
    pub figures: Vec<FigureSummary>,
    pub markdown: PathBuf,
    /// Runs reported, and unparseable lines of the results file (as given).
    pub runs: usize,
    pub skipped: usize,
}

/// Which of the paper's figures a file pair is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FigureKind {
    /// Fig. 4 on the real-object stand-in.
    TransferSuccess,
    /// Fig. 4's layout for the evaluation in the training world.
    SelfSuccess,
    /// Fig. 5.
    CumulativeSuccess,
    /// Fig. 6, for one task.
    LearningCurves { task: String },
}

#[derive(Debug, Clone, PartialEq)]
pub struct FigureSummary {
    pub kind: FigureKind,
    pub title: String,
    pub png: PathBuf,
    pub svg: PathBuf,
    /// Width and height of the PNG (and of the SVG's canvas).
    pub size: (u32, u32),
    /// One per method drawn, in legend order.
    pub series: Vec<SeriesSummary>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct SeriesSummary {
    pub method: String,
    pub colour: [u8; 3],
    /// Runs behind the series.
    pub runs: usize,
}

impl SeriesSummary {
    /// The colour as the SVG backend writes it (`#1F77B4`).
    pub fn svg_colour(&self) -> String {
        let [r, g, b] = self.colour;
        format!("#{r:02X}{g:02X}{b:02X}")
    }
}

/// Writes the figures and `report.md` for `records` into `out` (created if missing).
/// `skipped` is the number of lines of the results file that did not parse. With no records only
/// `report.md` is written.
pub fn write_report(
    records: &[RunRecord],
    skipped: usize,
    out: &Path,
) -> Result<ReportSummary, ReportError> {
    std::fs::create_dir_all(out).map_err(|source| ReportError::CreateDir {
        path: out.to_path_buf(),
        source,
    })?;
    let sweep = Sweep::new(records);
    let mut figures = Vec::new();
    if !records.is_empty() {
        register_report_font()?;
        let bars = [
            (FigureKind::TransferSuccess, Evaluation::Transfer),
            (FigureKind::SelfSuccess, Evaluation::InTrainingWorld),
        ];
        for (kind, evaluation) in bars {
            let figure = SuccessBars::new(&sweep, evaluation);
            figures.push(render(&figure, kind, out)?);
        }
        let figure = CumulativeSuccess::new(&sweep);
        figures.push(render(&figure, FigureKind::CumulativeSuccess, out)?);
        for task in 0..sweep.tasks.len() {
            let figure = LearningCurves::new(&sweep, task);
            let kind = FigureKind::LearningCurves {
                task: sweep.tasks[task].clone(),
            };
            figures.push(render(&figure, kind, out)?);
        }
    }
    let markdown = out.join(MARKDOWN_FILE);
    write_atomic(
        &markdown,
        markdown_report(&sweep, skipped, &figures).as_bytes(),
    )?;
    let mut files: Vec<PathBuf> = figures
        .iter()
        .flat_map(|f| [f.png.clone(), f.svg.clone()])
        .collect();
    files.push(markdown.clone());
    Ok(ReportSummary {
        files,
        figures,
        markdown,
        runs: records.len(),
        skipped,
    })
}

// ---------------------------------------------------------------------------------------------
// Statistics

/// The 25 %-trimmed mean (rliable's IQM, computed like its `scipy.stats.trim_mean(x, 0.25)`):
/// `floor(n / 4)` values cut from each end, the mean of the rest. With fewer than 4 values nothing
/// is cut. `None` for no values.
pub fn interquartile_mean(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let cut = sorted.len() / 4;
    let kept = &sorted[cut..sorted.len() - cut];
    Some(kept.iter().sum::<f64>() / kept.len() as f64)
}

/// A median of times to threshold in which some runs did not reach the threshold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CensoredMedian {
    /// The middle run(s) reached it: the ordinary median.
    Time(f64),
    /// Exactly half did not reach (an even count): the median lies above the mean of the slowest
    /// run that reached and the budget.
    Above(f64),
    /// More than half did not reach within the budget.
    AboveBudget,
}

/// The median of times to threshold, `None` standing for a run that did not reach it within
/// `budget` seconds (so it sorts after every time). `None` for no runs.
pub fn censored_median(times: &[Option<f64>], budget: f64) -> Option<CensoredMedian> {
    if times.is_empty() {
        return None;
    }
    let mut reached: Vec<f64> = times.iter().flatten().copied().collect();
    reached.sort_by(f64::total_cmp);
    let at = |i: usize| reached.get(i).copied();
    let n = times.len();
    Some(if n % 2 == 1 {
        at(n / 2).map_or(CensoredMedian::AboveBudget, CensoredMedian::Time)
    } else {
        match (at(n / 2 - 1), at(n / 2)) {
            (Some(a), Some(b)) => CensoredMedian::Time((a + b) / 2.0),
            (Some(a), None) => CensoredMedian::Above((a + budget) / 2.0),
            _ => CensoredMedian::AboveBudget,
        }
    })
}

/// The percentile bootstrap 95 % interval of the mean of `values`: `resamples` resamples with
/// replacement drawn from SplitMix64 seeded with `seed`, the 2.5 % and 97.5 % quantiles of their
/// means (linear interpolation between order statistics). `None` with fewer than two values.
pub fn bootstrap_mean_ci(values: &[f64], resamples: usize, seed: u64) -> Option<(f64, f64)> {
    let n = values.len();
    if n < 2 || resamples == 0 {
        return None;
    }
    let mut rng = SplitMix64::new(seed);
    let mut means: Vec<f64> = (0..resamples)
        .map(|_| {
            let sum: f64 = (0..n)
                // Lemire's multiply-shift: an index in 0..n without modulo bias worth speaking of.
                .map(|_| values[((u128::from(rng.next_u64()) * n as u128) >> 64) as usize])
                .sum();
            sum / n as f64
        })
        .collect();
    means.sort_by(f64::total_cmp);
    Some((quantile(&means, 0.025), quantile(&means, 0.975)))
}

/// The `q` quantile of sorted values, interpolated linearly (R's type 7, numpy's default).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * q;
    let low = h.floor() as usize;
    let high = (low + 1).min(sorted.len() - 1);
    sorted[low] + (h - low as f64) * (sorted[high] - sorted[low])
}

/// The two-sided 97.5 % quantile of Student's t with `df` degrees of freedom.
fn student_t_975(df: usize) -> f64 {
    const TABLE: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::INFINITY,
        1..=30 => TABLE[df - 1],
        _ => {
            // Cornish–Fisher expansion around the normal quantile; 2.0423 at 30 (table: 2.042).
            let z = 1.959_963_984_540_054_f64;
            let v = df as f64;
            z + (z.powi(3) + z) / (4.0 * v)
                + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * v * v)
        }
    }
}

/// The mean of `values` and its 95 % Student-t interval (`None` with fewer than two values).
pub fn mean_t_interval(values: &[f64]) -> Option<(f64, Option<(f64, f64)>)> {
    let n = values.len();
    if n == 0 {
        return None;
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return Some((mean, None));
    }
    let variance = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let half = student_t_975(n - 1) * (variance / n as f64).sqrt();
    Some((mean, Some((mean - half, mean + half))))
}

// ---------------------------------------------------------------------------------------------
// The sweep as tasks × methods

/// A series: a variant within a group.
#[derive(Debug, Clone)]
struct Method {
    label: String,
    group: String,
    colour: RGBColor,
}

struct Sweep<'a> {
    records: &'a [RunRecord],
    /// In the paper's order: default group first, ZeroBot, then the baselines as
    /// [`Baseline::ALL`] lists them, then unknown variants by name.
    methods: Vec<Method>,
    tasks: Vec<String>,
    /// File-name-safe task names, distinct even where two names differ only in unsafe characters.
    task_stems: Vec<String>,
    /// Record indices of each (task, method) cell, in file order.
    cells: BTreeMap<(usize, usize), Vec<usize>>,
}

fn variant_rank(variant: &str) -> usize {
    if variant == "zerobot" {
        return 0;
    }
    Baseline::ALL
        .iter()
        .position(|b| b.as_str() == variant)
        .map_or(usize::MAX, |i| i + 1)
}

fn method_label(group: &str, variant: &str) -> String {
    if group == DEFAULT_GROUP {
        variant.to_string()
    } else {
        format!("{variant} [{group}]")
    }
}

impl<'a> Sweep<'a> {
    fn new(records: &'a [RunRecord]) -> Self {
        let keys: BTreeSet<(bool, &str, usize, &str)> = records
            .iter()
            .map(|r| {
                let (group, variant) = (r.group.as_str(), r.variant.as_str());
                (
                    group != DEFAULT_GROUP,
                    group,
                    variant_rank(variant),
                    variant,
                )
            })
            .collect();
        let methods: Vec<Method> = keys
            .iter()
            .enumerate()
            .map(|(i, &(_, group, _, variant))| Method {
                label: method_label(group, variant),
                group: group.to_string(),
                colour: PALETTE[i % PALETTE.len()],
            })
            .collect();
        let method_index: HashMap<(&str, &str), usize> = keys
            .iter()
            .enumerate()
            .map(|(i, &(_, group, _, variant))| ((group, variant), i))
            .collect();
        let tasks: Vec<String> = records
            .iter()
            .map(|r| r.task.clone())
            .collect::<BTreeSet<_>>()
            .into_iter()
            .collect();
        let mut cells: BTreeMap<(usize, usize), Vec<usize>> = BTreeMap::new();
        for (i, r) in records.iter().enumerate() {
            let task = tasks.binary_search(&r.task).unwrap_or_default();
            let method = method_index[&(r.group.as_str(), r.variant.as_str())];
            cells.entry((task, method)).or_default().push(i);
        }
        let mut task_stems: Vec<String> = Vec::with_capacity(tasks.len());
        for (i, task) in tasks.iter().enumerate() {
            let stem = file_safe(task);
            let stem = if task_stems.contains(&stem) {
                format!("{stem}_{i}")
            } else {
                stem
            };
            task_stems.push(stem);
        }
        Sweep {
            records,
            methods,
            tasks,
            task_stems,
            cells,
        }
    }

    fn cell(&self, task: usize, method: usize) -> Vec<&'a RunRecord> {
        let records = self.records;
        self.cells
            .get(&(task, method))
            .map(|runs| runs.iter().map(|&i| &records[i]).collect())
            .unwrap_or_default()
    }

    fn runs_of_method(&self, method: usize) -> Vec<&'a RunRecord> {
        (0..self.tasks.len())
            .flat_map(|task| self.cell(task, method))
            .collect()
    }
}

/// Which evaluation a success rate comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Evaluation {
    /// The real-object stand-in; a run without one counts with its self evaluation.
    Transfer,
    /// The world the policy trained in.
    InTrainingWorld,
}

impl Evaluation {
    /// The run's rate and whether it is the self evaluation standing in for a missing transfer one.
    fn rate(self, run: &RunRecord) -> Option<(Rate, bool)> {
        match self {
            Evaluation::Transfer => match (run.transfer_eval, run.self_eval) {
                (Some(t), _) => Some((t.rate, false)),
                (None, Some(s)) => Some((s, true)),
                (None, None) => None,
            },
            Evaluation::InTrainingWorld => run.self_eval.map(|s| (s, false)),
        }
    }
}

/// The success of a cell's runs: pooled episodes and the per-run rates.
#[derive(Debug, Clone, Default)]
struct CellSuccess {
    successes: usize,
    episodes: usize,
    per_run: Vec<f64>,
    /// Runs whose self evaluation stands in for the missing transfer evaluation.
    fallbacks: usize,
    /// Runs with no evaluation of this kind at all (left out).
    missing: usize,
}

impl CellSuccess {
    fn of(runs: &[&RunRecord], evaluation: Evaluation) -> Self {
        let mut cell = CellSuccess::default();
        for run in runs {
            match evaluation.rate(run) {
                Some((rate, fallback)) => {
                    cell.successes += rate.successes;
                    cell.episodes += rate.episodes;
                    cell.per_run.push(rate.success_rate);
                    cell.fallbacks += usize::from(fallback);
                }
                None => cell.missing += 1,
            }
        }
        cell
    }

    fn pooled(&self) -> Option<(f64, (f64, f64))> {
        (self.episodes > 0).then(|| {
            let rate = self.successes as f64 / self.episodes as f64;
            (rate, wilson_interval(self.successes, self.episodes))
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Drawing

type DrawError<DB> = DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>;
type DrawResult<DB> = Result<(), DrawError<DB>>;

/// A figure drawn the same way on the bitmap and the SVG backend.
trait Figure {
    fn stem(&self) -> String;
    fn title(&self) -> String;
    fn size(&self) -> (u32, u32);
    fn series(&self) -> Vec<SeriesSummary>;
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

fn register_report_font() -> Result<(), ReportError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok());
    if ok { Ok(()) } else { Err(ReportError::Font) }
}

fn render(
    figure: &impl Figure,
    kind: FigureKind,
    out: &Path,
) -> Result<FigureSummary, ReportError> {
    let stem = figure.stem();
    let (width, height) = figure.size();
    let draw_error = |message: String| ReportError::Draw {
        figure: stem.clone(),
        message,
    };

    let png = out.join(format!("{stem}.png"));
    let mut pixels = vec![0u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (width, height)).into_drawing_area();
        figure.draw(&root).map_err(|e| draw_error(e.to_string()))?;
        root.present().map_err(|e| draw_error(e.to_string()))?;
    }
    let picture = image::RgbImage::from_raw(width, height, pixels)
        .ok_or_else(|| draw_error("the pixel buffer does not match the figure's size".into()))?;
    let mut encoded = std::io::Cursor::new(Vec::new());
    picture
        .write_to(&mut encoded, image::ImageFormat::Png)
        .map_err(|source| ReportError::EncodePng {
            path: png.clone(),
            source,
        })?;
    write_atomic(&png, encoded.get_ref())?;

    let svg = out.join(format!("{stem}.svg"));
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (width, height)).into_drawing_area();
        figure.draw(&root).map_err(|e| draw_error(e.to_string()))?;
        root.present().map_err(|e| draw_error(e.to_string()))?;
    }
    write_atomic(&svg, text.as_bytes())?;

    Ok(FigureSummary {
        kind,
        title: figure.title(),
        png,
        svg,
        size: (width, height),
        series: figure.series(),
    })
}

/// Writes `bytes` to `path` atomically.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    zerobot_plan::files::write_atomic(path, bytes).map_err(|source| ReportError::Write {
        path: path.to_path_buf(),
        source,
    })
}

fn text_style(size: f64) -> TextStyle<'static> {
    (FONT, size).into_font().color(&BLACK)
}

/// One legend entry: a colour swatch, the method, and optional smaller lines under it.
struct LegendEntry {
    colour: RGBColor,
    label: String,
    notes: Vec<String>,
}

/// Draws the legend as a column in `area` (the figure's right-hand strip).
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    heading: &str,
    entries: &[LegendEntry],
) -> DrawResult<DB> {
    let mut y = 60;
    area.draw(&Text::new(heading.to_string(), (10, y), text_style(17.0)))?;
    y += 32;
    for entry in entries {
        area.draw(&Rectangle::new(
            [(10, y), (30, y + 16)],
            entry.colour.filled(),
        ))?;
        area.draw(&Text::new(entry.label.clone(), (38, y), text_style(16.0)))?;
        y += 22;
        for note in &entry.notes {
            area.draw(&Text::new(note.clone(), (38, y), text_style(13.0)))?;
            y += 18;
        }
        y += 10;
    }
    Ok(())
}

/// The plot and the legend strip of a figure.
type PlotAndLegend<DB> = (DrawingArea<DB, Shift>, DrawingArea<DB, Shift>);

/// Splits the figure into its title, the plot and the legend strip.
fn layout<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<PlotAndLegend<DB>, DrawError<DB>> {
    root.fill(&WHITE)?;
    let body = root.titled(title, text_style(24.0))?;
    let (width, _) = body.dim_in_pixel();
    let (plot, legend) = body.split_horizontally(width.saturating_sub(LEGEND_WIDTH));
    Ok((plot, legend))
}

fn seconds_label(x: &f64) -> String {
    format!("{x:.0}")
}

fn percent_label(y: &f64) -> String {
    format!("{:.0} %", y * 100.0)
}

/// Fig. 4: task groups of bars, one bar per method.
struct SuccessBars<'s, 'a> {
    sweep: &'s Sweep<'a>,
    evaluation: Evaluation,
    /// `[method][task]`.
    cells: Vec<Vec<CellSuccess>>,
}

impl<'s, 'a> SuccessBars<'s, 'a> {
    fn new(sweep: &'s Sweep<'a>, evaluation: Evaluation) -> Self {
        let cells = (0..sweep.methods.len())
            .map(|method| {
                (0..sweep.tasks.len())
                    .map(|task| CellSuccess::of(&sweep.cell(task, method), evaluation))
                    .collect()
            })
            .collect();
        SuccessBars {
            sweep,
            evaluation,
            cells,
        }
    }

    fn method_runs(&self, method: usize) -> usize {
        self.sweep.runs_of_method(method).len()
    }
}

impl Figure for SuccessBars<'_, '_> {
    fn stem(&self) -> String {
        match self.evaluation {
            Evaluation::Transfer => "transfer_success".into(),
            Evaluation::InTrainingWorld => "self_success".into(),
        }
    }

    fn title(&self) -> String {
        match self.evaluation {
            Evaluation::Transfer => {
                "Transfer success on the real-object stand-in (Fig. 4), per task and method".into()
            }
            Evaluation::InTrainingWorld => {
                "Success in the training world (self evaluation), per task and method".into()
            }
        }
    }

    fn size(&self) -> (u32, u32) {
        BAR_FIGURE_SIZE
    }

    fn series(&self) -> Vec<SeriesSummary> {
        self.sweep
            .methods
            .iter()
            .enumerate()
            .map(|(i, m)| series_summary(m, self.method_runs(i)))
            .collect()
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let (plot, legend) = layout(root, &self.title())?;
        let tasks = &self.sweep.tasks;
        let methods = &self.sweep.methods;
        let y_desc = match self.evaluation {
            Evaluation::Transfer => "transfer success (episodes pooled over runs)",
            Evaluation::InTrainingWorld => "self-evaluation success (episodes pooled over runs)",
        };
        let mut chart = ChartBuilder::on(&plot)
            .margin(20)
            .x_label_area_size(80)
            .y_label_area_size(80)
            .build_cartesian_2d(0f64..tasks.len() as f64, 0f64..1.12)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .y_labels(6)
            .y_label_formatter(&|y| {
                if *y <= 1.0 {
                    percent_label(y)
                } else {
                    String::new()
                }
            })
            .light_line_style(TRANSPARENT)
            .label_style(text_style(15.0))
            .axis_desc_style(text_style(17.0))
            .x_desc("task (bars: pooled rate; whiskers: Wilson 95 % interval; n: runs)")
            .y_desc(y_desc)
            .draw()?;

        let slot = 0.8 / methods.len().max(1) as f64;
        for (m, method) in methods.iter().enumerate() {
            let bars = self.cells[m].iter().enumerate().filter_map(|(t, cell)| {
                let (rate, _) = cell.pooled()?;
                let x0 = t as f64 + 0.1 + m as f64 * slot;
                Some(Rectangle::new(
                    [(x0 + 0.05 * slot, 0.0), (x0 + 0.95 * slot, rate)],
                    method.colour.filled(),
                ))
            });
            chart.draw_series(bars)?;
        }
        for (m, cells) in self.cells.iter().enumerate() {
            for (t, cell) in cells.iter().enumerate() {
                let Some((_, (low, high))) = cell.pooled() else {
                    continue;
                };
                let centre = t as f64 + 0.1 + (m as f64 + 0.5) * slot;
                let cap = 0.2 * slot;
                let whisker = BLACK.stroke_width(2);
                chart.draw_series([
                    PathElement::new(vec![(centre, low), (centre, high)], whisker),
                    PathElement::new(vec![(centre - cap, low), (centre + cap, low)], whisker),
                    PathElement::new(vec![(centre - cap, high), (centre + cap, high)], whisker),
                ])?;
                let runs = cell.per_run.len();
                chart.draw_series([Text::new(
                    format!("n={runs}"),
                    (centre, high + 0.01),
                    text_style(13.0).pos(Pos::new(HPos::Center, VPos::Bottom)),
                )])?;
            }
        }
        // Task names under their groups, with the group's run count.
        for (t, task) in tasks.iter().enumerate() {
            let runs: usize = (0..methods.len())
                .map(|m| self.sweep.cell(t, m).len())
                .sum();
            let (x, y) = chart.backend_coord(&(t as f64 + 0.5, 0.0));
            let (x0, y0) = plot.get_base_pixel();
            let at = |dy: i32| (x - x0, y - y0 + dy);
            let centred = |size| text_style(size).pos(Pos::new(HPos::Center, VPos::Top));
            plot.draw(&Text::new(task.clone(), at(8), centred(16.0)))?;
            plot.draw(&Text::new(runs_text(runs), at(28), centred(13.0)))?;
        }

        let entries: Vec<LegendEntry> = methods
            .iter()
            .enumerate()
            .map(|(m, method)| {
                let cells = &self.cells[m];
                let runs = self.method_runs(m);
                let fallbacks: usize = cells.iter().map(|c| c.fallbacks).sum();
                let missing: usize = cells.iter().map(|c| c.missing).sum();
                let mut notes = vec![runs_text(runs)];
                if fallbacks > 0 {
                    notes.push(format!("{fallbacks} without transfer eval: self eval used"));
                }
                if missing > 0 {
                    notes.push(format!("{missing} without this evaluation: left out"));
                }
                LegendEntry {
                    colour: method.colour,
                    label: method.label.clone(),
                    notes,
                }
            })
            .collect();
        draw_legend(&legend, "method", &entries)
    }
}

/// "1 run", "3 runs".
fn runs_text(runs: usize) -> String {
    if runs == 1 {
        "1 run".into()
    } else {
        format!("{runs} runs")
    }
}

fn series_summary(method: &Method, runs: usize) -> SeriesSummary {
    let RGBColor(r, g, b) = method.colour;
    SeriesSummary {
        method: method.label.clone(),
        colour: [r, g, b],
        runs,
    }
}

/// Fig. 5: runs that reached the threshold by wall-clock time, mesh creation included.
struct CumulativeSuccess<'s, 'a> {
    sweep: &'s Sweep<'a>,
    /// Per method: sorted finishing times of the runs that reached, all runs, mean mesh time.
    curves: Vec<(Vec<f64>, usize, f64)>,
    x_max: f64,
}

impl<'s, 'a> CumulativeSuccess<'s, 'a> {
    fn new(sweep: &'s Sweep<'a>) -> Self {
        let curves = (0..sweep.methods.len())
            .map(|m| {
                let runs = sweep.runs_of_method(m);
                let mut times: Vec<f64> = runs
                    .iter()
                    .filter(|r| r.reached)
                    .filter_map(|r| r.time_to_threshold_s.map(|t| r.mesh_time_s + t))
                    .collect();
                times.sort_by(f64::total_cmp);
                let mesh = runs.iter().map(|r| r.mesh_time_s).sum::<f64>() / runs.len() as f64;
                (times, runs.len(), mesh)
            })
            .collect();
        let largest = |f: fn(&RunRecord) -> f64| sweep.records.iter().map(f).fold(0.0, f64::max);
        let x_max = (largest(|r| r.time_limit_s) + largest(|r| r.mesh_time_s)).max(1.0);
        CumulativeSuccess {
            sweep,
            curves,
            x_max,
        }
    }
}

impl Figure for CumulativeSuccess<'_, '_> {
    fn stem(&self) -> String {
        "cumulative_success".into()
    }

    fn title(&self) -> String {
        "Runs that reached the success threshold by wall-clock time (Fig. 5)".into()
    }

    fn size(&self) -> (u32, u32) {
        CURVE_FIGURE_SIZE
    }

    fn series(&self) -> Vec<SeriesSummary> {
        self.sweep
            .methods
            .iter()
            .zip(&self.curves)
            .map(|(m, (_, runs, _))| series_summary(m, *runs))
            .collect()
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let (plot, legend) = layout(root, &self.title())?;
        let most_runs = self.curves.iter().map(|c| c.1).max().unwrap_or(1);
        let y_max = most_runs as f64 * 1.05;
        let mut chart = ChartBuilder::on(&plot)
            .margin(20)
            .x_label_area_size(60)
            .y_label_area_size(80)
            .build_cartesian_2d(0f64..self.x_max, 0f64..y_max)?;
        chart
            .configure_mesh()
            .y_labels((most_runs + 1).min(11))
            .y_label_formatter(&|y| {
                if (y - y.round()).abs() < 1e-9 {
                    format!("{y:.0}")
                } else {
                    String::new()
                }
            })
            .light_line_style(TRANSPARENT)
            .label_style(text_style(15.0))
            .axis_desc_style(text_style(17.0))
            .x_label_formatter(&seconds_label)
            .x_desc("wall-clock seconds: mesh creation + training to the threshold")
            .y_desc("runs that reached the threshold (cumulative)")
            .draw()?;
        for (method, (times, _, mesh)) in self.sweep.methods.iter().zip(&self.curves) {
            let mut points = vec![(0.0, 0.0)];
            for (k, &t) in times.iter().enumerate() {
                points.push((t, k as f64));
                points.push((t, (k + 1) as f64));
            }
            points.push((self.x_max, times.len() as f64));
            chart.draw_series(LineSeries::new(
                points,
                method.colour.stroke_width(CURVE_STROKE),
            ))?;
            chart.draw_series(DashedLineSeries::new(
                [(*mesh, 0.0), (*mesh, y_max)],
                8,
                6,
                method.colour.stroke_width(1),
            ))?;
        }
        let entries: Vec<LegendEntry> = self
            .sweep
            .methods
            .iter()
            .zip(&self.curves)
            .map(|(method, (times, runs, mesh))| LegendEntry {
                colour: method.colour,
                label: method.label.clone(),
                notes: vec![
                    format!("{} of {runs} runs reached", times.len()),
                    format!("mesh creation {mesh:.0} s (dashed, mean)"),
                ],
            })
            .collect();
        draw_legend(&legend, "method (all tasks and seeds)", &entries)
    }
}

/// A run's curve as the maximum greedy success so far, a step function of training seconds.
struct RunningMax {
    /// `(wall_s, max success up to wall_s)`, times increasing.
    steps: Vec<(f64, f64)>,
}

impl RunningMax {
    fn of(curve: &[[f64; 2]]) -> Self {
        let mut points: Vec<[f64; 2]> = curve.to_vec();
        points.sort_by(|a, b| a[0].total_cmp(&b[0]));
        let mut best = 0.0f64;
        let steps = points
            .iter()
            .map(|&[t, success]| {
                best = best.max(success);
                (t, best)
            })
            .collect();
        RunningMax { steps }
    }

    /// 0 before the first evaluation; held at the last value after the run ended.
    fn at(&self, t: f64) -> f64 {
        let after = self.steps.partition_point(|&(s, _)| s <= t);
        if after == 0 {
            0.0
        } else {
            self.steps[after - 1].1
        }
    }
}

/// A method's mean curve over runs, with its interval, at the union of the runs' times.
struct MeanCurve {
    method: usize,
    runs: usize,
    /// Each value holds from its time to the next point's.
    points: Vec<MeanPoint>,
}

#[derive(Debug, Clone, Copy)]
struct MeanPoint {
    t: f64,
    mean: f64,
    /// The 95 % t interval, clamped to [0, 1]; `None` for one run.
    interval: Option<(f64, f64)>,
}

/// Fig. 6 for one task.
struct LearningCurves<'s, 'a> {
    sweep: &'s Sweep<'a>,
    task: usize,
    curves: Vec<MeanCurve>,
    x_max: f64,
}

impl<'s, 'a> LearningCurves<'s, 'a> {
    fn new(sweep: &'s Sweep<'a>, task: usize) -> Self {
        let mut x_max = 1.0f64;
        let mut curves = Vec::new();
        for method in 0..sweep.methods.len() {
            let runs = sweep.cell(task, method);
            if runs.is_empty() {
                continue;
            }
            let maxima: Vec<RunningMax> = runs.iter().map(|r| RunningMax::of(&r.curve)).collect();
            let mut times: Vec<f64> = std::iter::once(0.0)
                .chain(runs.iter().flat_map(|r| r.curve.iter().map(|p| p[0])))
                .collect();
            times.sort_by(f64::total_cmp);
            times.dedup();
            for r in &runs {
                x_max = x_max.max(r.time_limit_s).max(r.train_wall_s);
            }
            x_max = x_max.max(times.last().copied().unwrap_or(0.0));
            let points = times
                .iter()
                .filter_map(|&t| {
                    let values: Vec<f64> = maxima.iter().map(|m| m.at(t)).collect();
                    let (mean, interval) = mean_t_interval(&values)?;
                    let clamp = |v: f64| v.clamp(0.0, 1.0);
                    Some(MeanPoint {
                        t,
                        mean,
                        interval: interval.map(|(l, h)| (clamp(l), clamp(h))),
                    })
                })
                .collect();
            curves.push(MeanCurve {
                method,
                runs: runs.len(),
                points,
            });
        }
        LearningCurves {
            sweep,
            task,
            curves,
            x_max,
        }
    }
}

/// The corners of a step function through `values` (each holding until the next point), ending
/// at `x_end`.
fn step_path(points: &[(f64, f64)], x_end: f64) -> Vec<(f64, f64)> {
    let mut path = Vec::with_capacity(points.len() * 2);
    for (i, &(t, v)) in points.iter().enumerate() {
        path.push((t, v));
        let next = points.get(i + 1).map_or(x_end, |p| p.0);
        path.push((next, v));
    }
    path
}

/// A file-name-safe form of a task name.
fn file_safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

impl Figure for LearningCurves<'_, '_> {
    fn stem(&self) -> String {
        format!("learning_curves_{}", self.sweep.task_stems[self.task])
    }

    fn title(&self) -> String {
        format!(
            "Training speed on {} (Fig. 6): best greedy success so far",
            self.sweep.tasks[self.task]
        )
    }

    fn size(&self) -> (u32, u32) {
        CURVE_FIGURE_SIZE
    }

    fn series(&self) -> Vec<SeriesSummary> {
        self.curves
            .iter()
            .map(|c| series_summary(&self.sweep.methods[c.method], c.runs))
            .collect()
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let (plot, legend) = layout(root, &self.title())?;
        let mut chart = ChartBuilder::on(&plot)
            .margin(20)
            .x_label_area_size(60)
            .y_label_area_size(80)
            .build_cartesian_2d(0f64..self.x_max, 0f64..1.02)?;
        chart
            .configure_mesh()
            .y_labels(6)
            .y_label_formatter(&|y| {
                if *y <= 1.0 {
                    percent_label(y)
                } else {
                    String::new()
                }
            })
            .light_line_style(TRANSPARENT)
            .label_style(text_style(15.0))
            .axis_desc_style(text_style(17.0))
            .x_label_formatter(&seconds_label)
            .x_desc("training wall-clock seconds")
            .y_desc("max greedy success so far (mean over runs)")
            .draw()?;
        for curve in &self.curves {
            let colour = self.sweep.methods[curve.method].colour;
            let bounds: Option<Vec<(f64, f64, f64)>> = curve
                .points
                .iter()
                .map(|p| p.interval.map(|(l, h)| (p.t, l, h)))
                .collect();
            if let Some(bounds) = bounds {
                let upper: Vec<(f64, f64)> = bounds.iter().map(|&(t, _, h)| (t, h)).collect();
                let lower: Vec<(f64, f64)> = bounds.iter().map(|&(t, l, _)| (t, l)).collect();
                let mut band = step_path(&upper, self.x_max);
                band.extend(step_path(&lower, self.x_max).into_iter().rev());
                chart.draw_series([Polygon::new(band, colour.mix(0.18).filled())])?;
            }
        }
        for curve in &self.curves {
            let colour = self.sweep.methods[curve.method].colour;
            let mean: Vec<(f64, f64)> = curve.points.iter().map(|p| (p.t, p.mean)).collect();
            chart.draw_series(LineSeries::new(
                step_path(&mean, self.x_max),
                colour.stroke_width(CURVE_STROKE),
            ))?;
        }
        let entries: Vec<LegendEntry> = self
            .curves
            .iter()
            .map(|c| {
                let runs = self.sweep.cell(self.task, c.method);
                let reached = runs.iter().filter(|r| r.reached).count();
                let band = if c.runs > 1 {
                    "band: 95 % t interval of the mean"
                } else {
                    "one run: no interval"
                };
                LegendEntry {
                    colour: self.sweep.methods[c.method].colour,
                    label: self.sweep.methods[c.method].label.clone(),
                    notes: vec![
                        format!("{}, {reached} reached the threshold", runs_text(c.runs)),
                        band.to_string(),
                    ],
                }
            })
            .collect();
        draw_legend(&legend, "method", &entries)
    }
}

// ---------------------------------------------------------------------------------------------
// report.md

fn format_seconds(s: f64) -> String {
    format!("{s:.1}")
}

fn format_median(median: Option<CensoredMedian>, budget: f64) -> String {
    match median {
        None => "–".into(),
        Some(CensoredMedian::Time(t)) => format_seconds(t),
        Some(CensoredMedian::Above(bound)) => format!("> {}", format_seconds(bound)),
        Some(CensoredMedian::AboveBudget) => format!("> budget ({budget:.0} s)"),
    }
}

fn format_percent(p: f64) -> String {
    format!("{:.1} %", p * 100.0)
}

/// "mean [low, high]" over runs, "–" for the interval with one run.
fn format_mean_with_bootstrap(values: &[f64]) -> String {
    let Some((mean, _)) = mean_t_interval(values) else {
        return "–".into();
    };
    match bootstrap_mean_ci(values, BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED) {
        Some((low, high)) => format!(
            "{} [{}, {}]",
            format_percent(mean),
            format_percent(low),
            format_percent(high)
        ),
        None => format!("{} [–]", format_percent(mean)),
    }
}

fn format_pooled(cell: &CellSuccess) -> String {
    match cell.pooled() {
        None => "–".into(),
        Some((rate, (low, high))) => format!(
            "{}/{} = {} [{}, {}]",
            cell.successes,
            cell.episodes,
            format_percent(rate),
            format_percent(low),
            format_percent(high)
        ),
    }
}

fn markdown_report(sweep: &Sweep<'_>, skipped: usize, figures: &[FigureSummary]) -> String {
    let mut md = String::new();
    let names: BTreeSet<&str> = sweep.records.iter().map(|r| r.sweep.as_str()).collect();
    let names: Vec<&str> = names.into_iter().collect();
    let title = if names.is_empty() {
        "(no runs)".to_string()
    } else {
        names.join(", ")
    };
    // `write!` into a String cannot fail.
    let _ = writeln!(md, "# Sweep report: {title}\n");
    let _ = writeln!(
        md,
        "{} finished runs read; {skipped} unparseable line{} of the results file skipped.",
        sweep.records.len(),
        if skipped == 1 { "" } else { "s" }
    );
    if sweep.records.is_empty() {
        let _ = writeln!(md, "\nNo finished runs yet: no figures.");
        return md;
    }
    let counts: Vec<usize> = sweep.cells.values().map(Vec::len).collect();
    let (fewest, most) = (
        counts.iter().min().copied().unwrap_or(0),
        counts.iter().max().copied().unwrap_or(0),
    );
    let _ = writeln!(
        md,
        "{} tasks × {} methods; a cell has {fewest} to {most} runs{}.\n",
        sweep.tasks.len(),
        sweep.methods.len(),
        if fewest < most {
            " (a partial sweep, or cells of different sizes: each cell says how many)"
        } else {
            ""
        }
    );

    let _ = writeln!(md, "## Figures\n");
    for figure in figures {
        let name = |p: &Path| {
            p.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        };
        let (png, svg) = (name(&figure.png), name(&figure.svg));
        let _ = writeln!(
            md,
            "- {}: [PNG]({png}) · [SVG]({svg})\n\n  ![{}]({png})\n",
            figure.title, figure.title
        );
    }

    let transfer_fallbacks: Vec<String> = sweep
        .records
        .iter()
        .filter(|r| r.transfer_eval.is_none())
        .map(|r| {
            let method = method_label(&r.group, &r.variant);
            let with = if r.self_eval.is_some() {
                "its self evaluation stands in for it"
            } else {
                "nor a self evaluation: left out of the success columns"
            };
            format!(
                "- {} / {method} / seed {}: no transfer evaluation; {with}.",
                r.task, r.seed
            )
        })
        .collect();

    let groups: BTreeSet<(bool, &str)> = sweep
        .methods
        .iter()
        .map(|m| (m.group != DEFAULT_GROUP, m.group.as_str()))
        .collect();
    for (_, group) in groups {
        let _ = writeln!(md, "## Group `{group}`\n");
        let _ = writeln!(md, "{}", glance_table(sweep, group));
        let _ = writeln!(
            md,
            "| task | method | runs (seeds) | reached | median time to threshold (s) | IQM time \
             to threshold (s) | transfer success, mean over runs [95 % bootstrap] | transfer \
             episodes pooled [Wilson 95 %] | self success, mean over runs [95 % bootstrap] | \
             self episodes pooled [Wilson 95 %] |"
        );
        let _ = writeln!(md, "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
        for (t, task) in sweep.tasks.iter().enumerate() {
            for (m, method) in sweep.methods.iter().enumerate() {
                if method.group != group {
                    continue;
                }
                let runs = sweep.cell(t, m);
                if runs.is_empty() {
                    continue;
                }
                let _ = writeln!(md, "{}", table_row(task, method, &runs));
            }
        }
        let _ = writeln!(md);
    }

    let _ = writeln!(md, "## Notes\n");
    let _ = writeln!(
        md,
        "- Times to threshold are training wall-clock seconds. A run that did not reach the \
         threshold counts as slower than its budget (the time limit): the median says \
         \"> budget\" when more than half of a cell's runs did not reach, and \"> x\" when exactly \
         half did (x: the mean of the slowest run that reached and the budget). The IQM \
         (interquartile mean, 25 % trimmed as rliable computes it: floor(n/4) runs cut from each \
         end, none below 4 runs) counts such runs at the time limit."
    );
    let _ = writeln!(
        md,
        "- Success means over runs have a percentile bootstrap 95 % interval ({BOOTSTRAP_RESAMPLES} \
         resamples, seed {BOOTSTRAP_SEED:#x}); \"[–]\" for a cell with one run. Pooled columns \
         add up the episodes of a cell's runs, with the Wilson 95 % interval of the pooled rate \
         (the bars of the success figures)."
    );
    let _ = writeln!(
        md,
        "- The cumulative figure counts runs that reached the simulation threshold, at mesh \
         creation + training time to the threshold, over every task and seed of the method. The \
         learning curves hold a run at its last value after it stopped and show the mean over \
         runs with a 95 % Student-t interval, clamped to [0, 100 %]."
    );
    let _ = writeln!(md, "{}", machines_note(sweep));
    if !transfer_fallbacks.is_empty() {
        let _ = writeln!(
            md,
            "- Runs without a transfer evaluation (marked † in the tables and noted in the \
             transfer figure's legend):"
        );
        for line in transfer_fallbacks {
            let _ = writeln!(md, "  {line}");
        }
    }
    md
}

/// The machines the runs trained on, and where a cell's runs come from more than one: wall-clock
/// times (the time columns, the cumulative figure, the learning curves) compare only within one
/// machine.
fn machines_note(sweep: &Sweep<'_>) -> String {
    const UNRECORDED: &str = "not recorded";
    let machine = |r: &RunRecord| r.machine.clone().unwrap_or_else(|| UNRECORDED.to_owned());
    let mut runs_on: BTreeMap<String, usize> = BTreeMap::new();
    for record in sweep.records {
        *runs_on.entry(machine(record)).or_default() += 1;
    }
    let list = runs_on
        .iter()
        .map(|(m, n)| format!("{m} ({n} run{})", if *n == 1 { "" } else { "s" }))
        .collect::<Vec<_>>()
        .join("; ");
    if runs_on.len() <= 1 {
        return format!("- Machine: {list}.");
    }
    let mixed: Vec<String> = sweep
        .tasks
        .iter()
        .enumerate()
        .flat_map(|(t, task)| {
            sweep
                .methods
                .iter()
                .enumerate()
                .filter_map(move |(m, method)| {
                    let runs = sweep.cell(t, m);
                    let machines: BTreeSet<String> = runs.iter().copied().map(machine).collect();
                    (machines.len() > 1).then(|| format!("{task} / {}", method.label))
                })
        })
        .collect();
    let cells = if mixed.is_empty() {
        "every cell's runs come from one machine".to_owned()
    } else {
        format!("cells with runs from several: {}", mixed.join(", "))
    };
    format!(
        "- **Machines: {}** — {list}. Wall-clock times (the time columns, the cumulative figure, \
         the learning curves) compare only between runs on the same machine; {cells}.",
        runs_on.len()
    )
}

/// A group at a glance: one row per task, one column per method, each cell "transfer (self;
/// reached/runs, median time to threshold)" — the paper's Fig. 4 as a table.
fn glance_table(sweep: &Sweep<'_>, group: &str) -> String {
    let methods: Vec<(usize, &Method)> = sweep
        .methods
        .iter()
        .enumerate()
        .filter(|(_, m)| m.group == group)
        .collect();
    let mut md = String::new();
    let _ = writeln!(
        md,
        "At a glance: transfer success on the real-object stand-in, mean over runs (in brackets: \
         success in the training world, the runs that reached the threshold, their median time \
         to it in seconds). The table below has the intervals.\n"
    );
    let header: Vec<&str> = methods.iter().map(|(_, m)| m.label.as_str()).collect();
    let _ = writeln!(md, "| task | {} |", header.join(" | "));
    let _ = writeln!(md, "|---|{}", "---:|".repeat(methods.len()));
    for (t, task) in sweep.tasks.iter().enumerate() {
        let cells: Vec<String> = methods
            .iter()
            .map(|&(m, _)| glance_cell(&sweep.cell(t, m)))
            .collect();
        if cells.iter().all(|c| c == "–") {
            continue;
        }
        let _ = writeln!(md, "| {task} | {} |", cells.join(" | "));
    }
    md
}

fn glance_cell(runs: &[&RunRecord]) -> String {
    if runs.is_empty() {
        return "–".into();
    }
    let mean = |values: &[f64]| {
        (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
    };
    let transfer = CellSuccess::of(runs, Evaluation::Transfer);
    let own = CellSuccess::of(runs, Evaluation::InTrainingWorld);
    let dagger = fallback_mark(&transfer);
    let (times, budget) = threshold_times(runs);
    let reached = times.iter().flatten().count();
    let median = match censored_median(&times, budget) {
        Some(CensoredMedian::AboveBudget) | None => format!("> {budget:.0}"),
        other => format_median(other, budget),
    };
    format!(
        "{}{dagger} ({}; {reached}/{}, {median})",
        mean(&transfer.per_run).map_or("–".into(), format_percent),
        mean(&own.per_run).map_or("–".into(), format_percent),
        runs.len(),
    )
}

/// A cell's times to threshold (`None` for a run that did not reach it) and its budget, the
/// longest time limit of its runs.
fn threshold_times(runs: &[&RunRecord]) -> (Vec<Option<f64>>, f64) {
    let budget = runs.iter().map(|r| r.time_limit_s).fold(0.0, f64::max);
    let times = runs
        .iter()
        .map(|r| r.time_to_threshold_s.filter(|_| r.reached))
        .collect();
    (times, budget)
}

/// " †" when a run of the cell has no transfer evaluation of its own.
fn fallback_mark(transfer: &CellSuccess) -> &'static str {
    if transfer.fallbacks > 0 || transfer.missing > 0 {
        " †"
    } else {
        ""
    }
}

fn table_row(task: &str, method: &Method, runs: &[&RunRecord]) -> String {
    let seeds: Vec<String> = runs.iter().map(|r| r.seed.to_string()).collect();
    let reached = runs.iter().filter(|r| r.reached).count();
    let (times, budget) = threshold_times(runs);
    let censored: Vec<f64> = runs
        .iter()
        .zip(&times)
        .map(|(r, t)| t.unwrap_or(r.time_limit_s))
        .collect();
    let median = format_median(censored_median(&times, budget), budget);
    let iqm = interquartile_mean(&censored).map_or("–".into(), format_seconds);
    let transfer = CellSuccess::of(runs, Evaluation::Transfer);
    let own = CellSuccess::of(runs, Evaluation::InTrainingWorld);
    let dagger = fallback_mark(&transfer);
    format!(
        "| {task} | {} | {} ({}) | {reached}/{} | {median} | {iqm} | {}{dagger} | {}{dagger} | {} | \
         {} |",
        method.label,
        runs.len(),
        seeds.join(", "),
        runs.len(),
        format_mean_with_bootstrap(&transfer.per_run),
        format_pooled(&transfer),
        format_mean_with_bootstrap(&own.per_run),
        format_pooled(&own),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iqm_cuts_a_quarter_from_each_end() {
        let values = [8.0, 1.0, 7.0, 2.0, 6.0, 3.0, 5.0, 4.0];
        assert_eq!(interquartile_mean(&values), Some(4.5));
        // An outlier beyond the quartiles does not move it.
        assert_eq!(interquartile_mean(&[1.0, 2.0, 3.0, 100.0]), Some(2.5));
        // Below 4 values nothing is cut (scipy's trim_mean, which rliable calls).
        assert_eq!(interquartile_mean(&[1.0, 2.0, 6.0]), Some(3.0));
        assert_eq!(interquartile_mean(&[]), None);
    }

    #[test]
    fn median_counts_unreached_runs_as_slower_than_the_budget() {
        let budget = 400.0;
        assert_eq!(
            censored_median(&[Some(120.0), None, Some(95.0)], budget),
            Some(CensoredMedian::Time(120.0))
        );
        assert_eq!(
            censored_median(&[None, Some(310.0), None], budget),
            Some(CensoredMedian::AboveBudget)
        );
        assert_eq!(
            censored_median(&[Some(10.0), Some(30.0), None, Some(20.0)], budget),
            Some(CensoredMedian::Time(25.0))
        );
        // Exactly half unreached: above the mean of the slowest reached and the budget.
        assert_eq!(
            censored_median(&[Some(10.0), None, Some(200.0), None], budget),
            Some(CensoredMedian::Above(300.0))
        );
        assert_eq!(
            censored_median(&[None], budget),
            Some(CensoredMedian::AboveBudget)
        );
        assert_eq!(censored_median(&[], budget), None);
    }

    #[test]
    fn bootstrap_of_two_values_spans_both() {
        // Means of resamples of {0, 1} are 0, 0.5 or 1 with probabilities 1/4, 1/2, 1/4.
        let (low, high) = bootstrap_mean_ci(&[0.0, 1.0], 10_000, 7).unwrap();
        assert_eq!((low, high), (0.0, 1.0));
        let (low, high) = bootstrap_mean_ci(&[0.3, 0.3, 0.3], 1000, 7).unwrap();
        assert!((low - 0.3).abs() < 1e-12 && (high - 0.3).abs() < 1e-12);
        assert_eq!(bootstrap_mean_ci(&[0.5], 1000, 7), None);
    }

    #[test]
    fn bootstrap_is_a_function_of_its_seed() {
        // Irregular values, so that resample means rarely coincide and another seed shows.
        let values = [0.823, 0.881, 0.604, 0.717, 0.932, 0.566, 0.749];
        let a = bootstrap_mean_ci(&values, BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED).unwrap();
        let b = bootstrap_mean_ci(&values, BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED).unwrap();
        assert_eq!(a, b);
        let other = bootstrap_mean_ci(&values, BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED + 1).unwrap();
        assert_ne!(a, other);
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        assert!(a.0 < mean && mean < a.1, "{a:?} around {mean}");
        // Near the normal approximation for this spread: ±1.96·s/√n = ±0.100.
        let normal_half = 0.100;
        assert!(((a.1 - a.0) / 2.0 - normal_half).abs() < 0.02, "{a:?}");
    }

    #[test]
    fn t_interval_matches_a_hand_computed_case() {
        // mean 2, sample sd 1, n 3: half width t(2)·1/√3 = 4.303/1.732.
        let (mean, interval) = mean_t_interval(&[1.0, 2.0, 3.0]).unwrap();
        let (low, high) = interval.unwrap();
        assert_eq!(mean, 2.0);
        assert!((high - 2.0 - 4.303 / 3f64.sqrt()).abs() < 1e-9);
        assert!((2.0 - low - 4.303 / 3f64.sqrt()).abs() < 1e-9);
        assert_eq!(mean_t_interval(&[0.4]), Some((0.4, None)));
        assert!((student_t_975(31) - 2.0395).abs() < 1e-3);
    }

    #[test]
    fn running_max_holds_before_and_after_the_curve() {
        let curve = RunningMax::of(&[[10.0, 0.2], [20.0, 0.1], [30.0, 0.6]]);
        assert_eq!(curve.at(5.0), 0.0);
        assert_eq!(curve.at(10.0), 0.2);
        assert_eq!(curve.at(25.0), 0.2);
        assert_eq!(curve.at(30.0), 0.6);
        assert_eq!(curve.at(1000.0), 0.6);
    }

    #[test]
    fn methods_follow_the_papers_order_and_name_their_group() {
        assert!(variant_rank("zerobot") < variant_rank("zb_noprior"));
        assert!(variant_rank("zb_noprior") < variant_rank("acdc_nn"));
        assert!(variant_rank("acdc_nn") < variant_rank("someone_elses"));
        assert_eq!(method_label("default", "zerobot"), "zerobot");
        assert_eq!(method_label("no_warmup", "zerobot"), "zerobot [no_warmup]");
        assert_eq!(file_safe("slide bowl/2"), "slide_bowl_2");
    }
}
