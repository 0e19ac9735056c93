//! PNG plots of a solve and of the three-problem comparison: the analogues of the thesis's
//! Figs. 3.4-3.9 (SOC and RRSR behaviour, optimal operating points, slip and fuel rate).
//!
//! Text is drawn with `ab_glyph` from DejaVu Sans, loaded once at run time from the first of a few
//! standard places (Debian's `fonts-dejavu-core`, which `scripts/setup` installs) or from the file
//! named by `HEVDP_FONT`. Without it the plots fail with an error that says so; `--no-plots`
//! skips them.
//!
//! One solve ([`solve_plots`]) writes into its folder:
//! - `operating_points.png`: TSR against wheel torque demand (EM, concurrent; Fig. 3.5) and TSF
//!   against crankshaft speed (VSC, concurrent; Fig. 3.7), one point per moving step, coloured
//!   by the powertrain mode;
//! - `soc_slip_time.png`: vehicle speed, SOC (not VSC, whose vehicle has no battery state),
//!   RRSR and wheel slip over time (Figs. 3.4, 3.6);
//! - `fuel_rate_time.png`: vehicle speed, fuel rate and cumulative fuel over time.
//!
//! The comparison ([`compare_plots`]) writes `compare_operating_points.png` (EM vs concurrent,
//! Fig. 3.5; VSC vs concurrent, Fig. 3.7), `compare_slip.png` (VSC vs concurrent, Fig. 3.8) and
//! `compare_fuel_rate.png` (EM vs concurrent, Fig. 3.9).

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use anyhow::Context as _;
use hev_physics::mode::Mode;
use plotters::coord::Shift;
use plotters::element::{Circle, DashedPathElement, EmptyElement, PathElement};
use plotters::prelude::{
    BitMapBackend, ChartBuilder, Color, DashedLineSeries, DrawingArea, IntoDrawingArea, LineSeries,
    RGBAColor, RGBColor, SeriesLabelPosition, WHITE,
};
use plotters::style::{FontStyle, IntoFont, TextStyle, register_font};

use crate::problems::{SOC_FINAL, Summary, TraceRow};

/// Environment variable naming a TrueType font to use instead of the standard places.
pub const FONT_ENV: &str = "HEVDP_FONT";

/// Where DejaVu Sans is looked for, in order (Debian/Ubuntu first).
pub const FONT_CANDIDATES: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/local/share/fonts/DejaVuSans.ttf",
    "/usr/local/share/fonts/truetype/dejavu/DejaVuSans.ttf",
];

/// The family the font is registered under: plotters' default family, so that any text drawn
/// with a default style finds it too.
const FAMILY: &str = "sans-serif";

/// Width of every plot, px.
pub const WIDTH: u32 = 1200;

/// One PNG written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlotFile {
    /// The file.
    pub path: PathBuf,
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
}

// ------------------------------------------------------------------------------------------------
// Font

static FONT: OnceLock<Result<PathBuf, String>> = OnceLock::new();

/// The font file to use: `HEVDP_FONT` if set, else the first of [`FONT_CANDIDATES`] that exists.
pub fn font_path() -> Result<PathBuf, String> {
    match std::env::var_os(FONT_ENV) {
        Some(p) if !p.is_empty() => {
            let p = PathBuf::from(p);
            if p.is_file() {
                Ok(p)
            } else {
                Err(format!(
                    "{FONT_ENV}={} is not a file; point it at a TrueType font such as DejaVuSans.ttf, \
                     or unset it, or pass --no-plots",
                    p.display()
                ))
            }
        }
        _ => locate_font(FONT_CANDIDATES.iter().map(Path::new)),
    }
}

/// The first existing file of `candidates`, or the error telling the user what to do.
pub fn locate_font<'a>(candidates: impl IntoIterator<Item = &'a Path>) -> Result<PathBuf, String> {
    let mut looked = Vec::new();
    for c in candidates {
        if c.is_file() {
            return Ok(c.to_path_buf());
        }
        looked.push(c.display().to_string());
    }
    Err(format!(
        "the plots need the DejaVu Sans font and it was found nowhere (looked in {}): install \
         Debian's fonts-dejavu-core (scripts/setup does: apt-get install fonts-dejavu-core), or set \
         {FONT_ENV} to a TrueType font file, or pass --no-plots",
        looked.join(", ")
    ))
}

/// Loads and registers the font once per process; later calls return the first call's outcome.
pub fn ensure_font() -> anyhow::Result<PathBuf> {
    let outcome = FONT.get_or_init(|| {
        let path = font_path()?;
        let bytes = std::fs::read(&path)
            .map_err(|e| format!("cannot read the plot font {}: {e}", path.display()))?;
        // plotters keeps the font for the rest of the process and needs 'static bytes: the one
        // copy is leaked on purpose (the OnceLock makes sure it happens once).
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        register_font(FAMILY, FontStyle::Normal, bytes).map_err(|_| {
            format!(
                "{} is not a usable TrueType font (set {FONT_ENV} to another, or pass --no-plots)",
                path.display()
            )
        })?;
        Ok(path)
    });
    outcome.clone().map_err(anyhow::Error::msg)
}

// ------------------------------------------------------------------------------------------------
// Names, colours, labels

/// Okabe-Ito colours (distinguishable with the common colour-vision deficiencies).
const BLUE: RGBColor = RGBColor(0, 114, 178);
const GREEN: RGBColor = RGBColor(0, 158, 115);
const ORANGE: RGBColor = RGBColor(230, 159, 0);
const SKY: RGBColor = RGBColor(86, 180, 233);
const VERMILLION: RGBColor = RGBColor(213, 94, 0);
const PURPLE: RGBColor = RGBColor(204, 121, 167);
const GREY: RGBColor = RGBColor(120, 120, 120);
const DARK: RGBColor = RGBColor(40, 40, 40);

/// Powertrain modes of the trace's `mode` column: code, legend label, colour.
fn modes() -> [(u8, &'static str, RGBColor); 6] {
    // Braking first, so that the traction points, the controller's choices, are drawn on top.
    [
        (Mode::RegenerativeBraking as u8, "regenerative braking", SKY),
        (Mode::FrictionBraking as u8, "friction braking", VERMILLION),
        (Mode::MotorOnly as u8, "motor only (TSR = 0)", GREEN),
        (
            Mode::TorqueAssist as u8,
            "torque assist (0 < TSR < 1)",
            ORANGE,
        ),
        (Mode::EngineOnly as u8, "engine only (TSR = 1)", BLUE),
        (Mode::Charging as u8, "charging (TSR > 1)", PURPLE),
    ]
}

/// Whether a trace row is a traction step (the powertrain drives).
fn traction(r: &TraceRow) -> bool {
    [
        Mode::MotorOnly,
        Mode::TorqueAssist,
        Mode::EngineOnly,
        Mode::Charging,
    ]
    .iter()
    .any(|&m| m as u8 == r.mode)
}

fn problem_title(problem: &str) -> String {
    match problem {
        "em" => "EM only".to_string(),
        "vsc" => "VSC only".to_string(),
        "concurrent" => "Concurrent EM + VSC".to_string(),
        other => other.to_string(),
    }
}

fn problem_color(problem: &str) -> RGBColor {
    match problem {
        "em" => BLUE,
        "vsc" => GREEN,
        _ => VERMILLION,
    }
}

fn cycle_title(cycle: &str) -> String {
    match cycle.to_ascii_lowercase().as_str() {
        "ftp75" => "FTP-75".to_string(),
        "udds" => "UDDS".to_string(),
        "hwfet" => "HWFET".to_string(),
        "us06" => "US06".to_string(),
        "wltc3b" => "WLTC class 3b".to_string(),
        "nedc" => "NEDC".to_string(),
        _ => cycle.to_string(),
    }
}

/// The title of a figure of one solve: its problem, its cycle and `what` the figure shows.
fn solve_title(summary: &Summary, what: &str) -> String {
    format!(
        "{} on {}: {what}",
        problem_title(&summary.problem),
        cycle_title(&summary.cycle)
    )
}

fn grid_note(summary: &Summary) -> String {
    let points = |name: &str| {
        summary
            .grid
            .get(name)
            .and_then(|g| g.get("points"))
            .and_then(serde_json::Value::as_u64)
    };
    let part = |names: &[&str]| -> Option<String> {
        let mut v = Vec::new();
        for n in names {
            v.push(format!("{} {}", n.to_uppercase(), points(n)?));
        }
        Some(v.join(" × "))
    };
    let states: &[&str] = match summary.problem.as_str() {
        "em" => &["soc"],
        "vsc" => &["rrsr"],
        _ => &["soc", "rrsr"],
    };
    let inputs: &[&str] = match summary.problem.as_str() {
        "em" => &["tsr"],
        "vsc" => &["tsf"],
        _ => &["tsr", "tsf"],
    };
    match (part(states), part(inputs)) {
        (Some(s), Some(i)) => format!("grid {s}, {i}"),
        _ => "grid not recorded".to_string(),
    }
}

fn figures_note(summary: &Summary) -> String {
    let mut s = format!(
        "fuel {:.1} g ({:.2} L/100 km), mean slip {:.3} % (speed > 1 m/s)",
        summary.fuel_g, summary.fuel_l_per_100km, summary.mean_slip_pct
    );
    if summary.problem != "vsc" {
        s.push_str(&format!(
            ", SOC {:.3} → {:.3}",
            summary.soc_start, summary.soc_end
        ));
    }
    s.push_str(&format!(
        ", cost {:.4} {}; {}",
        summary.cost,
        summary.cost_unit,
        grid_note(summary)
    ));
    s
}

// ------------------------------------------------------------------------------------------------
// A small figure description and its renderer

#[derive(Clone, Copy)]
enum Mark {
    /// Solid line of this width.
    Line(u32),
    /// Dashed reference line.
    Dashed,
    /// Filled dots of this radius.
    Dot(i32),
    /// Plus signs of this half-size.
    Plus(i32),
}

struct Series {
    label: Option<String>,
    color: RGBAColor,
    mark: Mark,
    points: Vec<(f64, f64)>,
}

impl Series {
    fn new(
        label: impl Into<String>,
        color: RGBAColor,
        mark: Mark,
        points: Vec<(f64, f64)>,
    ) -> Self {
        Self {
            label: Some(label.into()),
            color,
            mark,
            points,
        }
    }

    fn unlabelled(color: RGBAColor, mark: Mark, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: None,
            color,
            mark,
            points,
        }
    }
}

struct Panel {
    /// Axis description below the x axis; `None` hides the x tick labels too (shared time axis).
    x_desc: Option<String>,
    y_desc: String,
    x_range: Range<f64>,
    y_range: Range<f64>,
    series: Vec<Series>,
    legend: SeriesLabelPosition,
    /// Overrides `legend`: the legend's top-left corner at these fractions of the plotting
    /// area's width and height (from its top-left corner).
    legend_at: Option<(f64, f64)>,
    caption: Option<String>,
    /// Share of the figure's height.
    weight: u32,
}

struct Figure {
    title: String,
    footnote: Vec<String>,
    height: u32,
    panels: Vec<Panel>,
}

const TITLE_PX: u32 = 26;
const CAPTION_PX: u32 = 19;
const LABEL_PX: u32 = 16;
const DESC_PX: u32 = 18;
const LEGEND_PX: u32 = 16;
const FOOT_PX: u32 = 15;

fn text(size: u32) -> TextStyle<'static> {
    (FAMILY, size).into_font().into()
}

/// Decimals for tick labels of an axis spanning `span` with about `ticks` labels.
fn decimals(span: f64, ticks: usize) -> usize {
    let step = (span / ticks.max(1) as f64).abs();
    if !step.is_finite() || step <= 0.0 {
        return 2;
    }
    let d = -step.log10().floor();
    d.clamp(0.0, 6.0) as usize
}

fn format_tick(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    // "-0.00" reads as a sign error.
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

/// The points with both coordinates finite (the others are gaps, not drawn).
fn finite_points(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect()
}

/// The finite runs of a line, so that a gap is not bridged.
fn runs(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    for &(x, y) in points {
        if x.is_finite() && y.is_finite() {
            cur.push((x, y));
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

fn render(path: &Path, fig: &Figure) -> anyhow::Result<PlotFile> {
    ensure_font()?;
    render_inner(path, fig).map_err(|e| anyhow::anyhow!("cannot draw {}: {e}", path.display()))?;
    Ok(PlotFile {
        path: path.to_path_buf(),
        width: WIDTH,
        height: fig.height,
    })
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

fn render_inner(path: &Path, fig: &Figure) -> DrawResult {
    let root = BitMapBackend::new(path, (WIDTH, fig.height)).into_drawing_area();
    root.fill(&WHITE)?;
    let body = root.titled(&fig.title, text(TITLE_PX))?;
    let foot_h = if fig.footnote.is_empty() {
        4
    } else {
        8 + fig.footnote.len() as i32 * (FOOT_PX as i32 + 5)
    };
    let (_, body_h) = body.dim_in_pixel();
    let (body, foot) = body.split_vertically(body_h as i32 - foot_h);
    for (i, line) in fig.footnote.iter().enumerate() {
        foot.draw_text(
            line,
            &text(FOOT_PX).color(&GREY),
            (14, 4 + i as i32 * (FOOT_PX as i32 + 5)),
        )?;
    }
    let total: u32 = fig.panels.iter().map(|p| p.weight).sum::<u32>().max(1);
    let (_, h) = body.dim_in_pixel();
    let mut breaks = Vec::new();
    let mut acc = 0;
    for p in &fig.panels[..fig.panels.len().saturating_sub(1)] {
        acc += p.weight;
        breaks.push((h * acc / total) as i32);
    }
    let no_x: [i32; 0] = [];
    let areas = body.split_by_breakpoints(no_x, breaks);
    for (panel, area) in fig.panels.iter().zip(&areas) {
        draw_panel(area, panel)?;
    }
    root.present()?;
    Ok(())
}

fn draw_panel(area: &DrawingArea<BitMapBackend<'_>, Shift>, panel: &Panel) -> DrawResult {
    let mut builder = ChartBuilder::on(area);
    builder
        .margin_left(12)
        .margin_right(28)
        .margin_top(6)
        .margin_bottom(if panel.x_desc.is_some() { 4 } else { 10 })
        .y_label_area_size(92)
        .x_label_area_size(if panel.x_desc.is_some() { 58 } else { 0 });
    if let Some(c) = &panel.caption {
        builder.caption(c, text(CAPTION_PX));
    }
    let mut chart = builder.build_cartesian_2d(panel.x_range.clone(), panel.y_range.clone())?;

    let x_ticks = 12;
    let y_ticks = 6;
    let xd = decimals(panel.x_range.end - panel.x_range.start, x_ticks);
    let yd = decimals(panel.y_range.end - panel.y_range.start, y_ticks);
    let x_fmt = move |v: &f64| format_tick(*v, xd);
    let y_fmt = move |v: &f64| format_tick(*v, yd);
    let mut mesh = chart.configure_mesh();
    mesh.x_labels(x_ticks)
        .y_labels(y_ticks)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style(text(LABEL_PX))
        .axis_desc_style(text(DESC_PX))
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(205, 205, 205))
        .axis_style(DARK)
        .y_desc(panel.y_desc.as_str());
    if let Some(d) = &panel.x_desc {
        mesh.x_desc(d.as_str());
    }
    mesh.draw()?;

    let mut labelled = 0;
    for s in &panel.series {
        let color = s.color;
        match s.mark {
            Mark::Line(_) | Mark::Dashed => {
                let style = color.stroke_width(if let Mark::Line(w) = s.mark { w } else { 2 });
                let is_dashed = matches!(s.mark, Mark::Dashed);
                for (i, run) in runs(&s.points).into_iter().enumerate() {
                    let anno = if is_dashed {
                        chart.draw_series(DashedLineSeries::new(run, 9, 6, style))?
                    } else if style.stroke_width > 1 {
                        // A thick polyline is drawn with mitred joins, which shoot far out of
                        // the panel at the sharp corners of a noisy trace: segments have none.
                        chart.draw_series(
                            run.windows(2)
                                .map(|w| PathElement::new(vec![w[0], w[1]], style)),
                        )?
                    } else {
                        chart.draw_series(LineSeries::new(run, style))?
                    };
                    if i == 0
                        && let Some(l) = &s.label
                    {
                        labelled += 1;
                        let legend_style = color.stroke_width(w_or(s.mark, 3));
                        if is_dashed {
                            anno.label(l).legend(move |(x, y)| {
                                DashedPathElement::new(
                                    vec![(x, y), (x + 26, y)],
                                    6,
                                    4,
                                    legend_style,
                                )
                            });
                        } else {
                            anno.label(l).legend(move |(x, y)| {
                                PathElement::new(vec![(x, y), (x + 26, y)], legend_style)
                            });
                        }
                    }
                }
            }
            Mark::Dot(r) => {
                let pts = finite_points(&s.points);
                let anno = chart
                    .draw_series(pts.into_iter().map(|p| Circle::new(p, r, color.filled())))?;
                if let Some(l) = &s.label {
                    labelled += 1;
                    let solid = RGBAColor(color.0, color.1, color.2, 1.0);
                    anno.label(l)
                        .legend(move |(x, y)| Circle::new((x + 13, y), r.max(4), solid.filled()));
                }
            }
            Mark::Plus(r) => {
                let style = color.stroke_width(2);
                let pts = finite_points(&s.points);
                let anno = chart.draw_series(pts.into_iter().map(|p| {
                    EmptyElement::at(p)
                        + PathElement::new(vec![(-r, 0), (r, 0)], style)
                        + PathElement::new(vec![(0, -r), (0, r)], style)
                }))?;
                if let Some(l) = &s.label {
                    labelled += 1;
                    let solid = RGBAColor(color.0, color.1, color.2, 1.0).stroke_width(2);
                    let q = r.max(5);
                    anno.label(l).legend(move |(x, y)| {
                        EmptyElement::at((x + 13, y))
                            + PathElement::new(vec![(-q, 0), (q, 0)], solid)
                            + PathElement::new(vec![(0, -q), (0, q)], solid)
                    });
                }
            }
        }
    }
    if labelled > 1 || (labelled == 1 && panel.series.len() > 1) {
        let position = match panel.legend_at {
            Some((fx, fy)) => {
                let (w, h) = chart.plotting_area().dim_in_pixel();
                SeriesLabelPosition::Coordinate((fx * w as f64) as i32, (fy * h as f64) as i32)
            }
            None => panel.legend.clone(),
        };
        chart
            .configure_series_labels()
            .position(position)
            .margin(10)
            .legend_area_size(34)
            .label_font(text(LEGEND_PX))
            .background_style(WHITE.mix(0.88))
            .border_style(RGBColor(160, 160, 160))
            .draw()?;
    }
    Ok(())
}

fn w_or(mark: Mark, default: u32) -> u32 {
    match mark {
        Mark::Line(w) => w.max(default),
        _ => default,
    }
}

// ------------------------------------------------------------------------------------------------
// Data helpers

/// A padded range covering `values` (and `include`), never empty.
fn range_of(values: impl IntoIterator<Item = f64>, include: &[f64], pad: f64) -> Range<f64> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in values.into_iter().chain(include.iter().copied()) {
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let span = hi - lo;
    if span <= 1e-12 {
        // One value: centre it in a span that shows its magnitude.
        let half = lo.abs().max(1.0) * 0.5;
        return (lo - half)..(lo + half);
    }
    (lo - pad * span)..(hi + pad * span)
}

/// `range` with room added above (`top`) and below (`bottom`), as fractions of its span, to keep
/// a legend clear of the data.
fn room(range: Range<f64>, top: f64, bottom: f64) -> Range<f64> {
    let span = range.end - range.start;
    (range.start - bottom * span)..(range.end + top * span)
}

fn series_values(series: &[Series]) -> impl Iterator<Item = f64> + '_ {
    series.iter().flat_map(|s| s.points.iter().map(|p| p.1))
}

fn time_range(traces: &[&[TraceRow]]) -> Range<f64> {
    let end = traces
        .iter()
        .filter_map(|t| t.last().map(|r| r.time_s))
        .fold(0.0_f64, f64::max);
    0.0..end.max(1.0)
}

fn moving(trace: &[TraceRow]) -> impl Iterator<Item = &TraceRow> {
    trace.iter().filter(|r| r.mode != Mode::Standstill as u8)
}

fn varies(values: impl Iterator<Item = f64>) -> bool {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    hi - lo > 1e-9
}

const TIME_DESC: &str = "time (s)";
const TORQUE_DESC: &str = "wheel torque demand (N·m)";
const SHAFT_DESC: &str = "crankshaft speed (rad/s)";
const TSR_DESC: &str = "TSR, engine share of wheel torque (–)";
const TSF_DESC: &str = "TSF, front-axle share (–)";
const TSR_RANGE: Range<f64> = -0.06..2.06;
const TSF_RANGE: Range<f64> = -0.04..1.04;

fn speed_panel(rows: &[TraceRow], x_range: Range<f64>) -> Panel {
    let pts = over_time(rows, |r| r.speed_mps * 3.6);
    let y_range = range_of(pts.iter().map(|p| p.1), &[0.0], 0.06);
    Panel {
        x_desc: None,
        y_desc: "speed (km/h)".to_string(),
        x_range,
        y_range,
        series: vec![Series::new(
            "vehicle speed",
            DARK.mix(0.9),
            Mark::Line(1),
            pts,
        )],
        legend: SeriesLabelPosition::UpperRight,
        legend_at: None,
        caption: None,
        weight: 2,
    }
}

/// Scatter of one input against an operating variable, one series per powertrain mode.
fn mode_scatter(
    trace: &[TraceRow],
    x: impl Fn(&TraceRow) -> f64,
    y: impl Fn(&TraceRow) -> f64,
) -> Vec<Series> {
    modes()
        .into_iter()
        .filter_map(|(code, label, color)| {
            let pts: Vec<_> = moving(trace)
                .filter(|r| r.mode == code)
                .map(|r| (x(r), y(r)))
                .collect();
            (!pts.is_empty()).then(|| {
                let label = format!("{label}: {}", pts.len());
                Series::new(label, color.mix(0.55), Mark::Dot(3), pts)
            })
        })
        .collect()
}

fn reference(y: f64, x_range: &Range<f64>, label: Option<&str>) -> Series {
    let pts = vec![(x_range.start, y), (x_range.end, y)];
    match label {
        Some(l) => Series::new(l, GREY.mix(0.9), Mark::Dashed, pts),
        None => Series::unlabelled(GREY.mix(0.9), Mark::Dashed, pts),
    }
}

/// The axis range of `value` over the moving steps of `traces`, with 0 in it.
fn moving_range(traces: &[&[TraceRow]], value: impl Fn(&TraceRow) -> f64) -> Range<f64> {
    range_of(
        traces.iter().flat_map(|t| moving(t).map(&value)),
        &[0.0],
        0.04,
    )
}

fn torque_range(traces: &[&[TraceRow]]) -> Range<f64> {
    moving_range(traces, |r| r.torque_demand_nm)
}

fn shaft_range(traces: &[&[TraceRow]]) -> Range<f64> {
    moving_range(traces, |r| r.shaft_speed_rad_s)
}

fn check_dir(dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))
}

/// Draws each (file name, figure) into `dir`, in order, and returns the files written.
fn render_into<const N: usize>(
    dir: &Path,
    figures: [(&str, Figure); N],
) -> anyhow::Result<Vec<PlotFile>> {
    ensure_font()?;
    check_dir(dir)?;
    figures
        .iter()
        .map(|(name, fig)| render(&dir.join(name), fig))
        .collect()
}

// ------------------------------------------------------------------------------------------------
// One solve

/// Writes the plots of one solve into `dir` and returns the files written.
pub fn solve_plots(
    dir: &Path,
    summary: &Summary,
    trace: &[TraceRow],
) -> anyhow::Result<Vec<PlotFile>> {
    render_into(
        dir,
        [
            ("operating_points.png", operating_points(summary, trace)),
            ("soc_slip_time.png", soc_slip_time(summary, trace)),
            ("fuel_rate_time.png", fuel_rate_time(summary, trace)),
        ],
    )
}

fn operating_points(summary: &Summary, trace: &[TraceRow]) -> Figure {
    let (want_tsr, want_tsf) = match summary.problem.as_str() {
        "em" => (true, false),
        "vsc" => (false, true),
        "concurrent" => (true, true),
        _ => {
            let t = varies(trace.iter().map(|r| r.tsr));
            let f = varies(trace.iter().map(|r| r.tsf));
            if t || f { (t, f) } else { (true, true) }
        }
    };
    let both = want_tsr && want_tsf;
    let n_moving = moving(trace).count();
    let mut panels = Vec::new();
    if want_tsr {
        let x_range = torque_range(&[trace]);
        let mut series = vec![reference(1.0, &x_range, None)];
        series.extend(mode_scatter(trace, |r| r.torque_demand_nm, |r| r.tsr));
        panels.push(Panel {
            x_desc: Some(TORQUE_DESC.to_string()),
            y_desc: TSR_DESC.to_string(),
            x_range,
            y_range: TSR_RANGE,
            series,
            legend: SeriesLabelPosition::UpperLeft,
            legend_at: None,
            caption: both.then(|| "TSR against torque demand (thesis Fig. 3.5)".to_string()),
            weight: 1,
        });
    }
    if want_tsf {
        let x_range = shaft_range(&[trace]);
        let series = mode_scatter(trace, |r| r.shaft_speed_rad_s, |r| r.tsf);
        panels.push(Panel {
            x_desc: Some(SHAFT_DESC.to_string()),
            y_desc: TSF_DESC.to_string(),
            x_range,
            y_range: TSF_RANGE,
            series,
            legend: SeriesLabelPosition::MiddleLeft,
            legend_at: None,
            caption: both.then(|| "TSF against crankshaft speed (thesis Fig. 3.7)".to_string()),
            weight: 1,
        });
    }
    let what = match (want_tsr, want_tsf) {
        (true, false) => "TSR against wheel torque demand",
        (false, true) => "TSF against crankshaft speed",
        _ => "optimal operating points",
    };
    Figure {
        title: solve_title(summary, &format!("{what} of the DP-optimal trace")),
        footnote: vec![
            format!(
                "One dot per 1 s step while moving ({n_moving} of {}; standstill omitted).{}{}",
                trace.len(),
                if want_tsr {
                    " TSR has no effect in braking."
                } else {
                    ""
                },
                if want_tsf {
                    " TSF: 0 rear axle only, 1 front axle only."
                } else {
                    ""
                },
            ),
            figures_note(summary),
        ],
        height: if both { 1150 } else { 800 },
        panels,
    }
}

fn soc_slip_time(summary: &Summary, trace: &[TraceRow]) -> Figure {
    let x_range = time_range(&[trace]);
    let color = problem_color(&summary.problem);
    let mut panels = vec![speed_panel(trace, x_range.clone())];
    if summary.problem != "vsc" {
        let pts = over_time(trace, |r| r.soc);
        let series = vec![
            Series::new("SOC", color.to_rgba(), Mark::Line(2), pts),
            reference(
                SOC_FINAL.0,
                &x_range,
                Some(&format!(
                    "final window [{:.2}, {:.2}]",
                    SOC_FINAL.0, SOC_FINAL.1
                )),
            ),
            reference(SOC_FINAL.1, &x_range, None),
        ];
        panels.push(Panel {
            x_desc: None,
            y_desc: "SOC (–)".to_string(),
            y_range: room(range_of(series_values(&series), &[], 0.08), 0.0, 0.3),
            x_range: x_range.clone(),
            series,
            legend: SeriesLabelPosition::LowerLeft,
            legend_at: None,
            caption: None,
            weight: 3,
        });
    }
    let rrsr = over_time(trace, |r| r.rrsr);
    let series = vec![
        Series::new("RRSR", color.to_rgba(), Mark::Line(2), rrsr),
        reference(0.5, &x_range, Some("0.5: equal axle speeds")),
    ];
    panels.push(Panel {
        x_desc: None,
        y_desc: "RRSR (–)".to_string(),
        y_range: room(range_of(series_values(&series), &[], 0.08), 0.4, 0.0),
        x_range: x_range.clone(),
        series,
        legend: SeriesLabelPosition::UpperRight,
        legend_at: None,
        caption: None,
        weight: 3,
    });
    let series = vec![
        Series::new(
            "front axle (signed)",
            SKY.mix(0.75),
            Mark::Line(1),
            over_time(trace, |r| 100.0 * r.slip_front),
        ),
        Series::new(
            "rear axle (signed)",
            ORANGE.mix(0.75),
            Mark::Line(1),
            over_time(trace, |r| 100.0 * r.slip_rear),
        ),
        Series::new(
            "mean |slip| of both axles",
            color.to_rgba(),
            Mark::Line(2),
            over_time(trace, |r| 100.0 * r.slip),
        ),
        Series::new(
            "|RRSR - 0.5| (regulated)",
            GREY.to_rgba(),
            Mark::Line(1),
            over_time(trace, |r| 100.0 * r.rrsr_slip),
        ),
    ];
    panels.push(Panel {
        x_desc: Some(TIME_DESC.to_string()),
        y_desc: "wheel slip (%)".to_string(),
        y_range: room(range_of(series_values(&series), &[0.0], 0.06), 0.3, 0.0),
        x_range,
        series,
        legend: SeriesLabelPosition::UpperRight,
        legend_at: None,
        caption: None,
        weight: 4,
    });
    let what = if summary.problem == "vsc" {
        "RRSR and wheel slip"
    } else {
        "SOC, RRSR and wheel slip"
    };
    Figure {
        title: solve_title(summary, &format!("{what} over time")),
        footnote: vec![figures_note(summary)],
        height: if summary.problem == "vsc" { 900 } else { 1050 },
        panels,
    }
}

/// `f` of each row against its time, s.
fn over_time(trace: &[TraceRow], f: impl Fn(&TraceRow) -> f64) -> Vec<(f64, f64)> {
    trace.iter().map(|r| (r.time_s, f(r))).collect()
}

fn cumulative(trace: &[TraceRow], f: impl Fn(&TraceRow) -> f64) -> Vec<(f64, f64)> {
    let mut acc = 0.0;
    let mut prev_t = None;
    trace
        .iter()
        .map(|r| {
            let dt = prev_t.map_or(1.0, |p| r.time_s - p);
            prev_t = Some(r.time_s);
            let v = f(r);
            if v.is_finite() {
                acc += v * dt;
            }
            (r.time_s, acc)
        })
        .collect()
}

/// The speed panel over a rate and its time integral, sharing the time axis: `rate` is (axis
/// description, series, legend position, headroom above the range for the legend), `cumulative`
/// (axis description, series).
fn rate_panels(
    speed: Panel,
    rate: (&str, Vec<Series>, SeriesLabelPosition, f64),
    cumulative: (&str, Vec<Series>),
    x_range: Range<f64>,
) -> Vec<Panel> {
    let (rate_desc, rate_series, rate_legend, headroom) = rate;
    let rate_range = range_of(series_values(&rate_series), &[0.0], 0.05);
    let (cum_desc, cum_series) = cumulative;
    vec![
        speed,
        Panel {
            x_desc: None,
            y_desc: rate_desc.to_string(),
            y_range: if headroom > 0.0 {
                room(rate_range, headroom, 0.0)
            } else {
                rate_range
            },
            x_range: x_range.clone(),
            series: rate_series,
            legend: rate_legend,
            legend_at: None,
            caption: None,
            weight: 4,
        },
        Panel {
            x_desc: Some(TIME_DESC.to_string()),
            y_desc: cum_desc.to_string(),
            y_range: range_of(series_values(&cum_series), &[0.0], 0.05),
            x_range,
            series: cum_series,
            legend: SeriesLabelPosition::UpperLeft,
            legend_at: None,
            caption: None,
            weight: 3,
        },
    ]
}

fn fuel_rate_time(summary: &Summary, trace: &[TraceRow]) -> Figure {
    let x_range = time_range(&[trace]);
    let color = problem_color(&summary.problem);
    let rate = over_time(trace, |r| r.fuel_rate_g_per_s);
    let rate_series = vec![Series::new(
        "fuel rate",
        color.to_rgba(),
        Mark::Line(1),
        rate,
    )];
    let cum_series = vec![Series::new(
        "cumulative fuel",
        color.to_rgba(),
        Mark::Line(2),
        cumulative(trace, |r| r.fuel_rate_g_per_s),
    )];
    Figure {
        title: solve_title(summary, "fuel rate over time"),
        footnote: vec![figures_note(summary)],
        height: 900,
        panels: rate_panels(
            speed_panel(trace, x_range.clone()),
            (
                "fuel rate (g/s)",
                rate_series,
                SeriesLabelPosition::UpperLeft,
                0.0,
            ),
            ("cumulative fuel (g)", cum_series),
            x_range,
        ),
    }
}

// ------------------------------------------------------------------------------------------------
// The comparison

/// One problem's outputs for [`compare_plots`].
pub type Solved<'a> = (&'a Summary, &'a [TraceRow]);

/// Writes the comparison plots of the three problems into `dir` and returns the files written.
pub fn compare_plots(
    dir: &Path,
    em: Solved<'_>,
    vsc: Solved<'_>,
    concurrent: Solved<'_>,
) -> anyhow::Result<Vec<PlotFile>> {
    render_into(
        dir,
        [
            (
                "compare_operating_points.png",
                compare_operating_points(em, vsc, concurrent),
            ),
            ("compare_slip.png", compare_slip(vsc, concurrent)),
            ("compare_fuel_rate.png", compare_fuel_rate(em, concurrent)),
        ],
    )
}

fn cycle_of(cases: &[Solved<'_>]) -> String {
    let mut names: Vec<String> = cases.iter().map(|c| cycle_title(&c.0.cycle)).collect();
    names.dedup();
    names.join(" / ")
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

fn compare_operating_points(em: Solved<'_>, vsc: Solved<'_>, conc: Solved<'_>) -> Figure {
    let drive = |t: &[TraceRow]| t.iter().filter(|r| traction(r)).count();
    let (n_em, n_vsc, n_conc) = (drive(em.1), drive(vsc.1), drive(conc.1));
    // Concurrent as plus signs below, the single problem as dots on top: a step where both
    // chose the same reads as a plus with a dot in its centre.
    let pairs = |t: &[TraceRow], f: fn(&TraceRow) -> (f64, f64)| -> Vec<(f64, f64)> {
        t.iter().filter(|r| traction(r)).map(f).collect()
    };
    let x_tsr = range_of(
        [em.1, conc.1]
            .iter()
            .flat_map(|t| t.iter().filter(|r| traction(r)).map(|r| r.torque_demand_nm)),
        &[0.0],
        0.04,
    );
    let tsr_series = vec![
        reference(1.0, &x_tsr, Some("TSR = 1: engine only")),
        Series::new(
            format!("concurrent (plus signs): {n_conc} steps"),
            problem_color("concurrent").mix(0.75),
            Mark::Plus(6),
            pairs(conc.1, |r| (r.torque_demand_nm, r.tsr)),
        ),
        Series::new(
            format!("EM only (dots): {n_em} steps"),
            problem_color("em").mix(0.8),
            Mark::Dot(3),
            pairs(em.1, |r| (r.torque_demand_nm, r.tsr)),
        ),
    ];
    let x_tsf = range_of(
        [vsc.1, conc.1].iter().flat_map(|t| {
            t.iter()
                .filter(|r| traction(r))
                .map(|r| r.shaft_speed_rad_s)
        }),
        &[0.0],
        0.04,
    );
    let mut tsf_series = Vec::new();
    if let Some(s) = median(em.1.iter().map(|r| r.tsf).collect()) {
        tsf_series.push(reference(
            s,
            &x_tsf,
            Some(&format!("static split, as in EM only ({s:.3})")),
        ));
    }
    tsf_series.push(Series::new(
        format!("concurrent (plus signs): {n_conc} steps"),
        problem_color("concurrent").mix(0.75),
        Mark::Plus(6),
        pairs(conc.1, |r| (r.shaft_speed_rad_s, r.tsf)),
    ));
    tsf_series.push(Series::new(
        format!("VSC only (dots): {n_vsc} steps"),
        problem_color("vsc").mix(0.8),
        Mark::Dot(3),
        pairs(vsc.1, |r| (r.shaft_speed_rad_s, r.tsf)),
    ));
    Figure {
        title: format!(
            "Optimal operating points on {}: EM only and VSC only vs concurrent",
            cycle_of(&[em, vsc, conc])
        ),
        footnote: vec![
            "One mark per 1 s traction step (braking and standstill omitted). TSR: 0 motor only, \
             (0, 1) torque assist, 1 engine only, > 1 charging. TSF: 0 rear axle only, 1 front axle only."
                .to_string(),
            format!(
                "Fuel: EM only {:.1} g, concurrent {:.1} g; mean slip: VSC only {:.3} %, \
                 concurrent {:.3} %.",
                em.0.fuel_g, conc.0.fuel_g, vsc.0.mean_slip_pct, conc.0.mean_slip_pct
            ),
        ],
        height: 1150,
        panels: vec![
            Panel {
                x_desc: Some(TORQUE_DESC.to_string()),
                y_desc: TSR_DESC.to_string(),
                x_range: x_tsr,
                y_range: TSR_RANGE,
                series: tsr_series,
                legend: SeriesLabelPosition::MiddleRight,
                // In the empty band between motor only (TSR = 0) and charging (TSR > 1).
                legend_at: Some((0.66, 0.6)),
                caption: Some(
                    "EM only vs concurrent: TSR against torque demand (thesis Fig. 3.5)"
                        .to_string(),
                ),
                weight: 1,
            },
            Panel {
                x_desc: Some(SHAFT_DESC.to_string()),
                y_desc: TSF_DESC.to_string(),
                x_range: x_tsf,
                y_range: TSF_RANGE,
                series: tsf_series,
                legend: SeriesLabelPosition::LowerLeft,
                legend_at: None,
                caption: Some(
                    "VSC only vs concurrent: TSF against crankshaft speed (thesis Fig. 3.7)"
                        .to_string(),
                ),
                weight: 1,
            },
        ],
    }
}

fn two_lines(
    a: Solved<'_>,
    b: Solved<'_>,
    f: impl Fn(&TraceRow) -> f64,
    width: u32,
) -> Vec<Series> {
    [a, b]
        .into_iter()
        .enumerate()
        .map(|(i, (s, t))| {
            Series::new(
                problem_title(&s.problem),
                problem_color(&s.problem).mix(if i == 0 { 0.9 } else { 0.8 }),
                Mark::Line(width),
                over_time(t, &f),
            )
        })
        .collect()
}

fn two_cumulative(a: Solved<'_>, b: Solved<'_>, f: impl Fn(&TraceRow) -> f64) -> Vec<Series> {
    [a, b]
        .into_iter()
        .map(|(s, t)| {
            Series::new(
                problem_title(&s.problem),
                problem_color(&s.problem).to_rgba(),
                Mark::Line(2),
                cumulative(t, &f),
            )
        })
        .collect()
}

fn compare_slip(vsc: Solved<'_>, conc: Solved<'_>) -> Figure {
    let x_range = time_range(&[vsc.1, conc.1]);
    let slip = two_lines(vsc, conc, |r| 100.0 * r.rrsr_slip, 1);
    let cum = two_cumulative(vsc, conc, |r| r.rrsr_slip);
    Figure {
        title: format!(
            "Wheel slip on {}: VSC only vs concurrent (thesis Fig. 3.8)",
            cycle_of(&[vsc, conc])
        ),
        footnote: vec![format!(
            "Regulated slip |RRSR - 0.5| (thesis eq. 2.16) per 1 s step. Mean over speed > 1 m/s: \
             VSC only {:.4} %, concurrent {:.4} %.",
            vsc.0.mean_rrsr_slip_pct, conc.0.mean_rrsr_slip_pct
        )],
        height: 900,
        panels: rate_panels(
            speed_panel(vsc.1, x_range.clone()),
            (
                "|RRSR - 0.5| (%)",
                slip,
                SeriesLabelPosition::UpperRight,
                0.25,
            ),
            ("∫ |RRSR - 0.5| dt (s)", cum),
            x_range,
        ),
    }
}

fn compare_fuel_rate(em: Solved<'_>, conc: Solved<'_>) -> Figure {
    let x_range = time_range(&[em.1, conc.1]);
    let rate = two_lines(em, conc, |r| r.fuel_rate_g_per_s, 1);
    let cum = two_cumulative(em, conc, |r| r.fuel_rate_g_per_s);
    Figure {
        title: format!(
            "Fuel rate on {}: EM only vs concurrent (thesis Fig. 3.9)",
            cycle_of(&[em, conc])
        ),
        footnote: vec![format!(
            "Fuel over the cycle: EM only {:.1} g ({:.2} L/100 km), concurrent {:.1} g ({:.2} L/100 km); \
             final SOC: EM only {:.3}, concurrent {:.3}.",
            em.0.fuel_g,
            em.0.fuel_l_per_100km,
            conc.0.fuel_g,
            conc.0.fuel_l_per_100km,
            em.0.soc_end,
            conc.0.soc_end
        )],
        height: 900,
        panels: rate_panels(
            speed_panel(em.1, x_range.clone()),
            (
                "fuel rate (g/s)",
                rate,
                SeriesLabelPosition::UpperRight,
                0.25,
            ),
            ("cumulative fuel (g)", cum),
            x_range,
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_font_error_tells_what_to_do() {
        let err = locate_font([Path::new("/nonexistent/DejaVuSans.ttf")]).unwrap_err();
        assert!(err.contains("fonts-dejavu-core"), "{err}");
        assert!(err.contains("--no-plots"), "{err}");
        assert!(err.contains("/nonexistent/DejaVuSans.ttf"), "{err}");
    }

    #[test]
    fn ranges_are_never_empty() {
        let r = range_of([0.5, 0.5], &[], 0.1);
        assert!(r.end > r.start);
        let r = range_of([f64::NAN], &[], 0.1);
        assert_eq!(r, 0.0..1.0);
        let r = range_of([1.0, 3.0], &[0.0], 0.0);
        assert_eq!(r, 0.0..3.0);
    }

    #[test]
    fn tick_labels() {
        assert_eq!(decimals(2.0, 10), 1);
        assert_eq!(decimals(1800.0, 12), 0);
        assert_eq!(decimals(0.04, 6), 3);
        assert_eq!(format_tick(-0.0001, 2), "0.00");
        assert_eq!(format_tick(-1.5, 1), "-1.5");
    }

    #[test]
    fn lines_break_at_gaps() {
        let r = runs(&[(0.0, 1.0), (1.0, f64::NAN), (2.0, 2.0), (3.0, 3.0)]);
        assert_eq!(r.len(), 2);
        assert_eq!(r[1].len(), 2);
    }
}
