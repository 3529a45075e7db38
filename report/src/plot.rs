//! The figures as PNG: training curves over episodes (figures 4-6, one line per scale),
//! per-method bars with 95% intervals on held-out seeds (figures 7-10, one panel per scale), and
//! figures 7-10 over training (each learner's curve against Greedy-Fine's held-out mean). Text
//! uses the embedded DejaVu Sans, so no system font is needed.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use kestrel_core::eval::Method;
use kestrel_learn::trainer::Algo;

use crate::sensitivity::{ANGLES_DEG, FLEETS, RIVALS, Sweep};
use crate::{Curve, Report, Row};

/// Pixel size of every figure.
const SIZE: (u32, u32) = (1500, 540);

/// The font every label is drawn with (DejaVu Sans, its licence beside it).
static FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// One colour per row of [`Row::ALL`], and per scale in the curve figures.
const COLOURS: [RGBColor; 9] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
];

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        if plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_err() {
            tracing::warn!("the embedded font did not load; figures will have no text");
        }
    });
}

fn text<E: std::fmt::Debug>(e: E) -> String {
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

fn empty(root: &DrawingArea<BitMapBackend<'_>, Shift>, title: &str) -> Result<(), String> {
    root.draw(&Text::new(format!("{title}: nothing to plot"), (40, 40), ("sans-serif", 24).into_font())).map_err(text)
}

/// Figures 4-6: `metric` of each curve over its episodes, smoothed (raw values faint behind).
pub fn curves(path: &Path, curves: &[Curve], metric: &str, label: &str) -> Result<(), String> {
    register_font();
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(text)?;
    let series: Vec<(&Curve, Vec<(f64, f64)>)> =
        curves.iter().map(|c| (c, c.series(metric))).filter(|(_, s)| !s.is_empty()).collect();
    let x_max = series.iter().flat_map(|(_, s)| s.iter().map(|p| p.0)).fold(1.0, f64::max);
    let Some((y0, y1)) = range(series.iter().flat_map(|(_, s)| s.iter().map(|p| p.1))) else {
        empty(&root, label)?;
        return root.present().map_err(text);
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("MADDPG-Fine: {label}"), ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..x_max, y0..y1)
        .map_err(text)?;
    chart
        .configure_mesh()
        .x_desc("episode")
        .y_desc(label)
        .x_label_formatter(&|x| format!("{x:.0}"))
        .label_style(("sans-serif", 16))
        .draw()
        .map_err(text)?;
    for (k, (curve, points)) in series.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        chart.draw_series(LineSeries::new(points.iter().copied(), colour.mix(0.2))).map_err(text)?;
        let window = trend_window(points);
        chart
            .draw_series(LineSeries::new(smooth(points, window), colour.stroke_width(2)))
            .map_err(text)?
            .label(format!("{} (mean of {window})", curve.scenario))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(2)));
    }
    legend(&mut chart, 16)?;
    root.present().map_err(text)
}

/// The line chart every curve figure draws on: episodes across, the metric up.
type LineChart<'a, 'b> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The series labels of `chart`, boxed, in text of `size`.
fn legend<'a, 'b: 'a>(chart: &mut LineChart<'a, 'b>, size: u32) -> Result<(), String> {
    chart
        .configure_series_labels()
        .label_font(("sans-serif", size))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(text)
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
    register_font();
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(text)?;
    let (title, body) = root.split_vertically(44);
    title.draw(&Text::new(format!("{label} over training"), (16, 10), ("sans-serif", 24).into_font())).map_err(text)?;
    let scenarios: Vec<&str> = report.config.scenarios.iter().map(|p| p.name()).collect();
    let panels = body.split_evenly((1, scenarios.len().max(1)));
    for (panel, scenario) in panels.iter().zip(&scenarios) {
        let series: Vec<(Row, Vec<(f64, f64)>)> = report
            .curves
            .iter()
            .filter(|c| c.scenario == *scenario)
            .filter_map(|c| Some((Row::Learned(Algo::from_name(&c.algo)?), c.series(metric))))
            .filter(|(_, s)| !s.is_empty())
            .map(|(row, s)| (row, smooth(&s, trend_window(&s))))
            .collect();
        let greedy = report
            .cells
            .iter()
            .find(|c| c.scenario == *scenario && c.method == Method::GreedyFine.name())
            .and_then(|c| c.stat(eval_metric))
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
            .x_labels(5)
            .x_label_formatter(&|x| format!("{x:.0}"))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(text)?;
        for (row, points) in &series {
            let colour = colour_of(*row);
            chart
                .draw_series(LineSeries::new(points.iter().copied(), colour.stroke_width(2)))
                .map_err(text)?
                .label(short(*row))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(2)));
        }
        if let Some(g) = greedy {
            let colour = colour_of(Row::Rule(Method::GreedyFine));
            let style = colour.stroke_width(2);
            chart
                .draw_series(DashedLineSeries::new([(0.0, g), (x_max, g)], 10, 6, style))
                .map_err(text)?
                .label("Greedy (held-out)")
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
        }
        legend(&mut chart, 14)?;
    }
    root.present().map_err(text)
}

/// Short names under the bars.
pub(crate) fn short(c: Row) -> &'static str {
    match c.label() {
        "MADDPG-Fine" => "MADDPG",
        "Centralized-DDPG" => "C-DDPG",
        "Greedy-Fine" => "Greedy",
        "Greedy-U0" => "G-U0",
        "Greedy-Coop" => "G-Coop",
        "SSI auction" => "SSI",
        "no screening" => "no-scr",
        "no feedback" => "no-fb",
        other => other,
    }
}

/// Figures 7-10: one panel per scenario, one bar per method (mean) with its 95% interval;
/// a method that could not run is marked "n/a".
pub fn bars(path: &Path, report: &Report, metric: &str, label: &str) -> Result<(), String> {
    register_font();
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(text)?;
    let (title, body) = root.split_vertically(64);
    title.draw(&Text::new(label.to_string(), (16, 8), ("sans-serif", 24).into_font())).map_err(text)?;
    let legend = format!(
        "bars: mean over {} held-out episodes, whiskers: 95% interval. {}",
        report.config.episodes,
        Row::ALL.iter().map(|&c| format!("{} = {}", short(c), c.label())).collect::<Vec<_>>().join(", ")
    );
    title.draw(&Text::new(legend, (16, 40), ("sans-serif", 13).into_font())).map_err(text)?;
    let scenarios: Vec<&str> = report.config.scenarios.iter().map(|p| p.name()).collect();
    let panels = body.split_evenly((1, scenarios.len().max(1)));
    let m = Row::ALL.len() as i32;
    for (panel, scenario) in panels.iter().zip(&scenarios) {
        let row = |c: Row| report.cells.iter().find(|x| x.scenario == *scenario && x.method == c.name());
        let stats: Vec<Option<(f64, f64)>> = Row::ALL.iter().map(|&c| row(c).and_then(|x| x.stat(metric))).collect();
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
            .x_label_formatter(&|x| match x {
                SegmentValue::CenterOf(j) => Row::ALL.get(*j as usize).map_or_else(String::new, |&c| short(c).into()),
                _ => String::new(),
            })
            .y_label_formatter(&|v| if top > 10.0 { format!("{v:.0}") } else { format!("{v:.2}") })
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
    root.present().map_err(text)
}

/// The sensitivity figure: one panel per rival, MADDPG-Fine's completion-time gain over it (%)
/// against the required angle between views, one line per fleet size; above zero MADDPG-Fine is
/// faster.
pub fn sensitivity(path: &Path, sweep: &Sweep) -> Result<(), String> {
    register_font();
    let root = BitMapBackend::new(path, (1500, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(text)?;
    let (title, body) = root.split_vertically(44);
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
        empty(&root, "sensitivity")?;
        return root.present().map_err(text);
    };
    let (x0, x1) = (ANGLES_DEG[0] - 5.0, ANGLES_DEG[ANGLES_DEG.len() - 1] + 5.0);
    for (panel, rival) in body.split_evenly((2, 3)).iter().zip(RIVALS) {
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("vs {rival}"), ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(text)?;
        chart
            .configure_mesh()
            .x_desc("required angle between views (degrees)")
            .y_desc("gain (%)")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&|y| format!("{y:.0}"))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(text)?;
        chart.draw_series(LineSeries::new([(x0, 0.0), (x1, 0.0)], BLACK.mix(0.5))).map_err(text)?;
        for (k, &uavs) in FLEETS.iter().enumerate() {
            let colour = COLOURS[k % COLOURS.len()];
            let points: Vec<(f64, f64)> =
                ANGLES_DEG.iter().filter_map(|&a| sweep.gain(a, uavs, rival).map(|g| (a, g))).collect();
            chart
                .draw_series(LineSeries::new(points.iter().copied(), colour.stroke_width(2)))
                .map_err(text)?
                .label(format!("{uavs} UAVs"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(2)));
            chart.draw_series(points.iter().map(|&p| Circle::new(p, 4, colour.filled()))).map_err(text)?;
        }
        legend(&mut chart, 14)?;
    }
    root.present().map_err(text)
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
