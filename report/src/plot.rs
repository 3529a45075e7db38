//! The figures, each as PNG and as SVG beside it (same drawing, either backend): training curves
//! over episodes (figures 4-6, one line per scale), per-method bars with 95% intervals on
//! held-out seeds (figures 7-10, one panel per scale), and figures 7-10 over training (each
//! learner's curve against Greedy-Fine's held-out mean). Legends sit in their own strip, never
//! over the data. PNG text uses the embedded DejaVu Sans, so no system font is needed; SVG names
//! `sans-serif` and leaves the face to the viewer.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use kestrel_core::eval::Method;
use kestrel_core::policy_name::{Learner, PolicyName};

use crate::sensitivity::{ANGLES_DEG, FLEETS, RIVALS, Sweep};
use crate::wind_sweep::{METHODS, SPEEDS_20FT, WindSweep};
use crate::{Curve, Report, Row};

/// Pixel size of every figure.
const SIZE: (u32, u32) = (1500, 540);

/// The font every label is drawn with (DejaVu Sans, its licence beside it).
static FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// One colour per row of [`Row::ALL`], and per scale in the curve figures.
pub(crate) const COLOURS: [RGBColor; 11] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(0, 0, 0),
];

pub(crate) fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        if plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_err() {
            tracing::warn!("the embedded font did not load; figures will have no text");
        }
    });
}

pub(crate) fn text<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

/// Trailing moving average over `window` points, so a noisy per-episode curve reads as a trend.
pub fn smooth(points: &[(f64, f64)], window: usize) -> Vec<(f64, f64)> {
    let w = window.max(1);
    let mut sum = 0.0;
    points
        .iter()
        .enumerate()
        .map(|(k, &(x, y))| {
            sum += y;
            if k >= w {
                sum -= points[k - w].1;
            }
            (x, sum / (k + 1).min(w) as f64)
        })
        .collect()
}

/// A y tick for an axis spanning `lo..hi`: whole numbers once the span passes 10, else two
/// decimals, so no axis reads "25000.0".
fn tick(v: f64, (lo, hi): (f64, f64)) -> String {
    if hi - lo > 10.0 { format!("{v:.0}") } else { format!("{v:.2}") }
}

/// Lowest and highest of `values`, padded so a flat series still gets an axis.
fn range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return None;
    }
    let pad = ((hi - lo) * 0.05).max(hi.abs().max(1e-3) * 0.01);
    Some((lo - pad, hi + pad))
}

fn empty<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, title: &str) -> Result<(), String> {
    root.draw(&Text::new(format!("{title}: nothing to plot"), (40, 40), ("sans-serif", 24).into_font())).map_err(text)
}

/// A figure drawn the same on any backend, so one drawing gives the PNG and the SVG.
pub(crate) trait Figure {
    /// Pixel size.
    fn size(&self) -> (u32, u32) {
        SIZE
    }
    /// Draws the whole figure on `root`.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Writes `figure` to `path` (PNG) and beside it with the extension `svg`.
fn save(path: &Path, figure: &impl Figure) -> Result<(), String> {
    register_font();
    let png = BitMapBackend::new(path, figure.size()).into_drawing_area();
    png.fill(&WHITE).map_err(text)?;
    figure.draw(&png)?;
    png.present().map_err(text)?;
    let svg_path = path.with_extension("svg");
    let svg = SVGBackend::new(&svg_path, figure.size()).into_drawing_area();
    svg.fill(&WHITE).map_err(text)?;
    figure.draw(&svg)?;
    svg.present().map_err(text)
}

/// One entry of a legend: a label and its line (colour, dashed or solid).
pub(crate) struct Key {
    /// What it stands for.
    pub label: String,
    /// Its colour.
    pub colour: RGBColor,
    /// Dashed rather than solid.
    pub dashed: bool,
}

/// Height of a legend strip.
pub(crate) const LEGEND_H: u32 = 26;

/// The legend as one row of line samples and labels in `area`, a strip of its own beside the
/// plots, so no entry hides a curve.
pub(crate) fn legend_strip<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    keys: &[Key],
    size: u32,
) -> Result<(), String> {
    let font: TextStyle = ("sans-serif", size).into();
    let (mut x, y) = (70, (LEGEND_H / 2) as i32);
    for key in keys {
        let style = key.colour.stroke_width(2);
        if key.dashed {
            area.draw(&PathElement::new(vec![(x, y), (x + 10, y)], style)).map_err(text)?;
            area.draw(&PathElement::new(vec![(x + 16, y), (x + 26, y)], style)).map_err(text)?;
        } else {
            area.draw(&PathElement::new(vec![(x, y), (x + 26, y)], style)).map_err(text)?;
        }
        area.draw(&Text::new(key.label.clone(), (x + 32, y - size as i32 / 2 - 1), font.clone())).map_err(text)?;
        let (w, _) = area.estimate_text_size(&key.label, &font).map_err(text)?;
        x += 32 + w as i32 + 28;
    }
    Ok(())
}

/// Figures 4-6: `metric` of each curve over its episodes, smoothed (raw values faint behind).
pub fn curves(path: &Path, curves: &[Curve], metric: &str, label: &str) -> Result<(), String> {
    save(path, &Curves { curves, metric, label })
}

struct Curves<'a> {
    curves: &'a [Curve],
    metric: &'a str,
    label: &'a str,
}

impl Figure for Curves<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let series: Vec<(&Curve, Vec<(f64, f64)>)> =
            self.curves.iter().map(|c| (c, c.series(self.metric))).filter(|(_, s)| !s.is_empty()).collect();
        let x_max = series.iter().flat_map(|(_, s)| s.iter().map(|p| p.0)).fold(1.0, f64::max);
        let Some((y0, y1)) = range(series.iter().flat_map(|(_, s)| s.iter().map(|p| p.1))) else {
            return empty(root, self.label);
        };
        let (plot, strip) = root.split_vertically(SIZE.1 - LEGEND_H - 8);
        let mut chart = ChartBuilder::on(&plot)
            .caption(format!("MADDPG-Fine: {}", self.label), ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..x_max, y0..y1)
            .map_err(text)?;
        chart
            .configure_mesh()
            .x_desc("episode")
            .y_desc(self.label)
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&|y| tick(*y, (y0, y1)))
            .label_style(("sans-serif", 16))
            .draw()
            .map_err(text)?;
        let mut keys = Vec::new();
        for (k, (curve, points)) in series.iter().enumerate() {
            let colour = COLOURS[k % COLOURS.len()];
            chart.draw_series(LineSeries::new(points.iter().copied(), colour.mix(0.2))).map_err(text)?;
            let window = trend_window(points);
            chart.draw_series(LineSeries::new(smooth(points, window), colour.stroke_width(2))).map_err(text)?;
            keys.push(Key { label: format!("{} (mean of {window})", curve.scenario), colour, dashed: false });
        }
        keys.push(Key { label: "faint: every episode".into(), colour: RGBColor(170, 170, 170), dashed: false });
        legend_strip(&strip, &keys, 16)
    }
}

/// The smoothing window of a curve of `points` (a fortieth of it), so every figure reads alike.
fn trend_window(points: &[(f64, f64)]) -> usize {
    (points.len() / 40).max(1)
}

/// The colour of `row`, the same in every figure.
fn colour_of(row: Row) -> RGBColor {
    COLOURS[Row::ALL.iter().position(|r| *r == row).unwrap_or(0) % COLOURS.len()]
}

/// Figures 7-10 over training: one panel per scenario, each learner's `metric` (a mission
/// metric of `metrics.jsonl`) over its training episodes, smoothed, and Greedy-Fine's held-out
/// mean of `eval_metric` as a dashed line. Training episodes explore and fly training seeds, so
/// the curves show the trend; the bars are the held-out comparison.
pub fn training(path: &Path, report: &Report, metric: &str, eval_metric: &str, label: &str) -> Result<(), String> {
    save(path, &Training { report, metric, eval_metric, label })
}

struct Training<'a> {
    report: &'a Report,
    metric: &'a str,
    eval_metric: &'a str,
    label: &'a str,
}

impl Figure for Training<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (title, body) = root.split_vertically(44);
        let (body, strip) = body.split_vertically(SIZE.1 - 44 - LEGEND_H - 6);
        let caption = format!("{} over training", self.label);
        title.draw(&Text::new(caption, (16, 10), ("sans-serif", 24).into_font())).map_err(text)?;
        let report = self.report;
        let scenarios: Vec<&str> = report.config.scenarios.iter().map(|p| p.name()).collect();
        let panels = body.split_evenly((1, scenarios.len().max(1)));
        let mut keys: Vec<Key> = Vec::new();
        let mut key = |label: &str, colour: RGBColor, dashed: bool| {
            if !keys.iter().any(|k| k.label == label) {
                keys.push(Key { label: label.into(), colour, dashed });
            }
        };
        for (panel, scenario) in panels.iter().zip(&scenarios) {
            let series: Vec<(Row, Vec<(f64, f64)>)> = report
                .curves
                .iter()
                .filter(|c| c.scenario == *scenario)
                .filter_map(|c| {
                    Some((Row::Policy(PolicyName::Learned(Learner::from_name(&c.algo)?)), c.series(self.metric)))
                })
                .filter(|(_, s)| !s.is_empty())
                .map(|(row, s)| (row, smooth(&s, trend_window(&s))))
                .collect();
            let greedy = report
                .cells
                .iter()
                .find(|c| c.scenario == *scenario && c.method == Row::Policy(PolicyName::Rule(Method::GreedyFine)))
                .and_then(|c| c.stat(self.eval_metric))
                .map(|(mean, _)| mean);
            let values = series.iter().flat_map(|(_, s)| s.iter().map(|p| p.1)).chain(greedy);
            let Some((y0, y1)) = range(values) else {
                empty(panel, scenario)?;
                continue;
            };
            let x_max = series.iter().flat_map(|(_, s)| s.iter().map(|p| p.0)).fold(1.0, f64::max);
            let mut chart = ChartBuilder::on(panel)
                .caption(*scenario, ("sans-serif", 20))
                .margin(10)
                .x_label_area_size(34)
                .y_label_area_size(70)
                .build_cartesian_2d(0.0..x_max, y0..y1)
                .map_err(text)?;
            chart
                .configure_mesh()
                .x_desc("training episode")
                .y_desc(self.label)
                .x_labels(5)
                .x_label_formatter(&|x| format!("{x:.0}"))
                .y_label_formatter(&|y| tick(*y, (y0, y1)))
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 13))
                .draw()
                .map_err(text)?;
            for (row, points) in &series {
                let colour = colour_of(*row);
                chart.draw_series(LineSeries::new(points.iter().copied(), colour.stroke_width(2))).map_err(text)?;
                key(&format!("{} (training)", row.label()), colour, false);
            }
            if let Some(g) = greedy {
                let colour = colour_of(Row::Policy(PolicyName::Rule(Method::GreedyFine)));
                let style = colour.stroke_width(2);
                chart.draw_series(DashedLineSeries::new([(0.0, g), (x_max, g)], 10, 6, style)).map_err(text)?;
                key("Greedy-Fine (held-out mean)", colour, true);
            }
        }
        legend_strip(&strip, &keys, 14)
    }
}

/// Figures 7-10: one panel per scenario, one bar per method (mean) with its 95% interval;
/// a method that could not run is marked "n/a".
pub fn bars(path: &Path, report: &Report, metric: &str, label: &str) -> Result<(), String> {
    save(path, &Bars { report, metric, label })
}

struct Bars<'a> {
    report: &'a Report,
    metric: &'a str,
    label: &'a str,
}

impl Figure for Bars<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (report, metric, label) = (self.report, self.metric, self.label);
        let (title, body) = root.split_vertically(80);
        title.draw(&Text::new(label.to_string(), (16, 8), ("sans-serif", 24).into_font())).map_err(text)?;
        // The abbreviations on two lines: eleven rows do not fit on one.
        let names: Vec<String> = Row::ALL.iter().map(|&c| format!("{} = {}", c.short_label(), c.label())).collect();
        let half = names.len().div_ceil(2);
        let legend = format!(
            "bars: mean over {} held-out episodes, whiskers: 95% interval. {}",
            report.config.episodes,
            names[..half].join(", ")
        );
        title.draw(&Text::new(legend, (16, 40), ("sans-serif", 13).into_font())).map_err(text)?;
        title.draw(&Text::new(names[half..].join(", "), (16, 58), ("sans-serif", 13).into_font())).map_err(text)?;
        let scenarios: Vec<&str> = report.config.scenarios.iter().map(|p| p.name()).collect();
        let panels = body.split_evenly((1, scenarios.len().max(1)));
        let m = Row::ALL.len() as i32;
        for (panel, scenario) in panels.iter().zip(&scenarios) {
            let row = |c: Row| report.cells.iter().find(|x| x.scenario == *scenario && x.method == c);
            let stats: Vec<Option<(f64, f64)>> =
                Row::ALL.iter().map(|&c| row(c).and_then(|x| x.stat(metric))).collect();
            // A mission not completed counts the horizon: mark it on the completion-time panels.
            let horizon = report
                .config
                .scenarios
                .iter()
                .find(|p| p.name() == *scenario)
                .filter(|_| metric == "completion_time")
                .map(|p| f64::from(p.generate(report.config.seed).horizon));
            let top = stats.iter().flatten().map(|(mean, ci)| mean + ci).fold(horizon.unwrap_or(0.0), f64::max);
            let top = if top > 0.0 { top * 1.12 } else { 1.0 };
            let mut chart = ChartBuilder::on(panel)
                .caption(*scenario, ("sans-serif", 20))
                .margin(10)
                .x_label_area_size(34)
                .y_label_area_size(70)
                .build_cartesian_2d((0..m - 1).into_segmented(), 0.0..top)
                .map_err(text)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .label_style(("sans-serif", 14))
                .x_label_style(("sans-serif", 10))
                .x_label_formatter(&|x| match x {
                    SegmentValue::CenterOf(j) => {
                        Row::ALL.get(*j as usize).map_or_else(String::new, |&c| c.short_label().into())
                    }
                    _ => String::new(),
                })
                .y_label_formatter(&|v| tick(*v, (0.0, top)))
                .y_desc(label)
                .axis_desc_style(("sans-serif", 14))
                .draw()
                .map_err(text)?;
            if let Some(h) = horizon {
                let line = [(SegmentValue::Exact(0), h), (SegmentValue::Exact(m), h)];
                chart.draw_series(LineSeries::new(line, BLACK.mix(0.5).stroke_width(2))).map_err(text)?;
                chart
                    .draw_series(std::iter::once(Text::new(
                        format!("horizon {h:.0}: not completed"),
                        (SegmentValue::Exact(0), h * 1.06),
                        ("sans-serif", 13).into_font(),
                    )))
                    .map_err(text)?;
            }
            for (j, stat) in stats.iter().enumerate() {
                let j = j as i32;
                let colour = colour_of(Row::ALL[j as usize]);
                match stat {
                    Some((mean, ci)) => {
                        let mut bar = Rectangle::new(
                            [(SegmentValue::Exact(j), 0.0), (SegmentValue::Exact(j + 1), *mean)],
                            colour.filled(),
                        );
                        bar.set_margin(0, 0, 6, 6);
                        chart.draw_series(std::iter::once(bar)).map_err(text)?;
                        chart
                            .draw_series(std::iter::once(ErrorBar::new_vertical(
                                SegmentValue::CenterOf(j),
                                (mean - ci).max(0.0),
                                *mean,
                                mean + ci,
                                BLACK.stroke_width(2),
                                12,
                            )))
                            .map_err(text)?;
                    }
                    None => {
                        chart
                            .draw_series(std::iter::once(Text::new(
                                "n/a",
                                (SegmentValue::CenterOf(j), top * 0.03),
                                ("sans-serif", 14).into_font(),
                            )))
                            .map_err(text)?;
                    }
                }
            }
        }
        Ok(())
    }
}

/// One panel's axes: an optional caption, each axis's range and description, and its labels.
struct Axes<'a> {
    /// Title above the panel.
    caption: Option<String>,
    /// x from, to, and what it is.
    x: (f64, f64, &'a str),
    /// y from, to, and what it is.
    y: (f64, f64, &'a str),
    /// Formats an x tick.
    x_label: &'a dyn Fn(&f64) -> String,
    /// Formats a y tick.
    y_label: &'a dyn Fn(&f64) -> String,
}

impl Axes<'_> {
    /// A chart on `panel` with these axes and its mesh drawn.
    fn chart<'b, DB: DrawingBackend>(
        &self,
        panel: &'b DrawingArea<DB, Shift>,
    ) -> Result<ChartContext<'b, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>, String> {
        let mut builder = ChartBuilder::on(panel);
        if let Some(caption) = &self.caption {
            builder.caption(caption, ("sans-serif", 20));
        }
        let mut chart = builder
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(self.x.0..self.x.1, self.y.0..self.y.1)
            .map_err(text)?;
        chart
            .configure_mesh()
            .x_desc(self.x.2)
            .y_desc(self.y.2)
            .x_label_formatter(self.x_label)
            .y_label_formatter(self.y_label)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(text)?;
        Ok(chart)
    }
}

/// The sensitivity figure: one panel per rival, MADDPG-Fine's completion-time gain over it (%)
/// against the required angle between views, one line per fleet size; above zero MADDPG-Fine is
/// faster.
pub fn sensitivity(path: &Path, sweep: &Sweep) -> Result<(), String> {
    save(path, &Sensitivity { sweep })
}

struct Sensitivity<'a> {
    sweep: &'a Sweep,
}

impl Figure for Sensitivity<'_> {
    fn size(&self) -> (u32, u32) {
        (2000, 900)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let sweep = self.sweep;
        let (title, body) = root.split_vertically(44);
        let (body, strip) = body.split_vertically(900 - 44 - LEGEND_H - 6);
        title
        .draw(&Text::new(
            "MADDPG-Fine's completion-time gain over each rival (% of the rival's time; above 0: MADDPG-Fine faster)",
            (16, 10),
            ("sans-serif", 22).into_font(),
        ))
        .map_err(text)?;
        let gains: Vec<f64> = RIVALS
            .iter()
            .flat_map(|r| ANGLES_DEG.iter().flat_map(move |&a| FLEETS.iter().map(move |&u| (a, u, *r))))
            .filter_map(|(a, u, r)| sweep.gain(a, u, r))
            .collect();
        let Some((y0, y1)) = range(gains.iter().copied().chain([0.0])) else {
            return empty(root, "sensitivity");
        };
        let (x0, x1) = (ANGLES_DEG[0] - 5.0, ANGLES_DEG[ANGLES_DEG.len() - 1] + 5.0);
        for (panel, rival) in body.split_evenly((2, RIVALS.len().div_ceil(2))).iter().zip(RIVALS) {
            let axes = Axes {
                caption: Some(format!("vs {rival}")),
                x: (x0, x1, "required angle between views (degrees)"),
                y: (y0, y1, "gain (%)"),
                x_label: &|x| format!("{x:.0}"),
                y_label: &|y| format!("{y:.0}"),
            };
            let mut chart = axes.chart(panel)?;
            chart.draw_series(LineSeries::new([(x0, 0.0), (x1, 0.0)], BLACK.mix(0.5))).map_err(text)?;
            for (k, &uavs) in FLEETS.iter().enumerate() {
                let colour = COLOURS[k % COLOURS.len()];
                let points: Vec<(f64, f64)> =
                    ANGLES_DEG.iter().filter_map(|&a| sweep.gain(a, uavs, rival).map(|g| (a, g))).collect();
                chart.draw_series(LineSeries::new(points.iter().copied(), colour.stroke_width(2))).map_err(text)?;
                chart.draw_series(points.iter().map(|&p| Circle::new(p, 4, colour.filled()))).map_err(text)?;
            }
        }
        let keys: Vec<Key> = FLEETS
            .iter()
            .enumerate()
            .map(|(k, uavs)| Key { label: format!("{uavs} UAVs"), colour: COLOURS[k % COLOURS.len()], dashed: false })
            .collect();
        legend_strip(&strip, &keys, 14)
    }
}

/// The wind figure: each method's completion time (left) and share of missions completed (right)
/// against the mean wind at 20 ft, with 95% intervals as bars (Student's t; Wilson for the share).
pub fn wind(path: &Path, sweep: &WindSweep) -> Result<(), String> {
    save(path, &Wind { sweep })
}

struct Wind<'a> {
    sweep: &'a WindSweep,
}

impl Figure for Wind<'_> {
    fn size(&self) -> (u32, u32) {
        (1800, 800)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let sweep = self.sweep;
        if sweep.points.is_empty() {
            return empty(root, "wind");
        }
        let (title, body) = root.split_vertically(44);
        let (body, strip) = body.split_vertically(800 - 44 - LEGEND_H - 6);
        title
            .draw(&Text::new(
                "paper-hard as the wind grows: completion time and missions completed (95% intervals)",
                (16, 10),
                ("sans-serif", 22).into_font(),
            ))
            .map_err(text)?;
        let methods: Vec<PolicyName> =
            METHODS.iter().copied().filter(|m| sweep.points.iter().any(|p| p.method == *m)).collect();
        // Methods side by side within each speed, so their bars do not hide one another.
        let step = 0.08;
        let offset = |k: usize| (k as f64 - (methods.len() as f64 - 1.0) / 2.0) * step;
        let (x0, x1) = (SPEEDS_20FT[0] - 0.8, SPEEDS_20FT[SPEEDS_20FT.len() - 1] + 0.8);
        let panels = body.split_evenly((1, 2));
        let times = sweep
            .points
            .iter()
            .flat_map(|p| [p.completion_time - p.completion_time_ci95, p.completion_time + p.completion_time_ci95]);
        let Some((t0, t1)) = range(times.filter(|t| t.is_finite())) else {
            return empty(root, "wind");
        };
        let panel_specs: [(&str, (f64, f64)); 2] =
            [("completion time (steps)", (t0, t1)), ("missions completed (share)", (0.0, 1.05))];
        for (panel, (label, (y0, y1))) in panels.iter().zip(panel_specs) {
            let axes = Axes {
                caption: None,
                x: (x0, x1, "mean wind at 20 ft, W20 (m/s)"),
                y: (y0, y1, label),
                x_label: &|x| format!("{x:.1}"),
                y_label: &|y| tick(*y, (y0, y1)),
            };
            let mut chart = axes.chart(panel)?;
            let share = label.starts_with("missions");
            for (k, method) in methods.iter().enumerate() {
                let colour = COLOURS[k % COLOURS.len()];
                let bars: Vec<(f64, f64, f64, f64)> = SPEEDS_20FT
                    .iter()
                    .filter_map(|&s| sweep.point(s, *method))
                    .map(|p| {
                        let x = p.speed_20ft + offset(k);
                        if share {
                            let mid = f64::from(p.completed) / f64::from(p.episodes.max(1));
                            (x, p.completed_ci95.0, mid, p.completed_ci95.1)
                        } else {
                            let (m, h) = (p.completion_time, p.completion_time_ci95);
                            (x, m - h, m, m + h)
                        }
                    })
                    .collect();
                chart
                    .draw_series(LineSeries::new(bars.iter().map(|&(x, _, m, _)| (x, m)), colour.stroke_width(2)))
                    .map_err(text)?;
                chart
                    .draw_series(
                        bars.iter().map(|&(x, lo, m, hi)| ErrorBar::new_vertical(x, lo, m, hi, colour.filled(), 6)),
                    )
                    .map_err(text)?;
            }
        }
        let keys: Vec<Key> = methods
            .iter()
            .enumerate()
            .map(|(k, m)| Key { label: (*m).to_string(), colour: COLOURS[k % COLOURS.len()], dashed: false })
            .collect();
        legend_strip(&strip, &keys, 14)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smoothing_averages_the_trailing_window() {
        let points: Vec<(f64, f64)> = (0..5).map(|k| (k as f64, k as f64)).collect();
        let s = smooth(&points, 2);
        assert_eq!(s.iter().map(|p| p.1).collect::<Vec<_>>(), vec![0.0, 0.5, 1.5, 2.5, 3.5]);
    }

    #[test]
    fn a_flat_series_still_gets_an_axis() {
        let (lo, hi) = range([5.0, 5.0].into_iter()).unwrap();
        assert!(lo < 5.0 && hi > 5.0);
        assert!(range(std::iter::empty()).is_none());
    }
}
