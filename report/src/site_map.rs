//! The site map of one mission, seen from above in its local metres (x east, y north): each task
//! point's inspection sphere, each UAV's track with its shots, the elements U0 flagged coloured by
//! the class their detections scored highest, and the planted defects it missed. Drawn with the
//! figures' font, colours and legend strip ([`crate::plot`]), as SVG for a report page.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::plot::{COLOURS, Figure, Key, LEGEND_H, legend_strip, register_font, text};

/// Pixel size of the map.
const SIZE: (u32, u32) = (900, 820);

/// The four defect classes' colours (crack, corrosion, loosening, deformation), then unscored.
pub const CLASS_COLOURS: [RGBColor; 5] = [
    RGBColor(214, 39, 40),
    RGBColor(255, 127, 14),
    RGBColor(31, 119, 180),
    RGBColor(148, 103, 189),
    RGBColor(127, 127, 127),
];

/// One task point.
pub struct Site {
    /// Centre, east and north metres.
    pub at: (f64, f64),
    /// Inspection radius, metres.
    pub radius: f64,
    /// Its label.
    pub label: String,
}

/// A flagged element or a missed defect, where it is.
pub struct Mark {
    /// East and north metres.
    pub at: (f64, f64),
    /// Defect class index (0-3, [`kestrel_core::defect::DefectClass::index`]); none: unscored.
    pub class: Option<usize>,
}

/// What the map shows.
pub struct SiteMap {
    /// Title above the map.
    pub title: String,
    /// Task points.
    pub sites: Vec<Site>,
    /// Per UAV, its start then each shot, east and north metres.
    pub tracks: Vec<Vec<(f64, f64)>>,
    /// Elements U0 flagged.
    pub flagged: Vec<Mark>,
    /// Planted defects U0 never flagged (the simulation's truth).
    pub missed: Vec<Mark>,
    /// Class names, in index order, for the legend.
    pub classes: Vec<String>,
}

impl SiteMap {
    /// The map as an SVG document.
    pub fn svg(&self) -> Result<String, String> {
        register_font();
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, self.size()).into_drawing_area();
            root.fill(&WHITE).map_err(text)?;
            self.draw(&root)?;
            root.present().map_err(text)?;
        }
        Ok(out)
    }

    /// East and north bounds of everything drawn, squared and padded so a metre is as long
    /// either way.
    fn bounds(&self) -> ((f64, f64), (f64, f64)) {
        let points = self
            .sites
            .iter()
            .flat_map(|s| [(s.at.0 - s.radius, s.at.1 - s.radius), (s.at.0 + s.radius, s.at.1 + s.radius)])
            .chain(self.tracks.iter().flatten().copied())
            .chain(self.flagged.iter().chain(&self.missed).map(|m| m.at));
        let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for (x, y) in points {
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
        if !x0.is_finite() {
            return ((-1.0, 1.0), (-1.0, 1.0));
        }
        let span = (x1 - x0).max(y1 - y0).max(1.0) * 1.08;
        let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        ((cx - span / 2.0, cx + span / 2.0), (cy - span / 2.0, cy + span / 2.0))
    }
}

impl Figure for SiteMap {
    fn size(&self) -> (u32, u32) {
        SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (plot, strip) = root.split_vertically(SIZE.1 - 2 * LEGEND_H - 8);
        let ((x0, x1), (y0, y1)) = self.bounds();
        // A square plot area: the label areas take the same on both axes' sides.
        let side = (SIZE.1 - 2 * LEGEND_H - 8).min(SIZE.0) as i32;
        let mut chart = ChartBuilder::on(&plot)
            .caption(&self.title, ("sans-serif", 22))
            .margin(12)
            .margin_left(((SIZE.0 as i32 - side) / 2).max(12) as u32)
            .margin_right(((SIZE.0 as i32 - side) / 2).max(12) as u32)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(text)?;
        chart
            .configure_mesh()
            .x_desc("east (m)")
            .y_desc("north (m)")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&|y| format!("{y:.0}"))
            .label_style(("sans-serif", 14))
            .light_line_style(RGBColor(238, 241, 245))
            .draw()
            .map_err(text)?;
        let pixels = chart.plotting_area().get_pixel_range().0;
        let px_per_m = f64::from(pixels.end - pixels.start) / (x1 - x0);
        let sphere = RGBColor(120, 130, 145);
        for s in &self.sites {
            let r = (s.radius * px_per_m).round().max(2.0) as i32;
            chart.draw_series([Circle::new(s.at, r, sphere.mix(0.12).filled())]).map_err(text)?;
            chart.draw_series([Circle::new(s.at, r, sphere.stroke_width(1))]).map_err(text)?;
            chart
                .draw_series([Text::new(s.label.clone(), s.at, ("sans-serif", 13).into_font().color(&BLACK))])
                .map_err(text)?;
        }
        let mut keys = Vec::new();
        for (i, track) in self.tracks.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(track.iter().copied(), colour.mix(0.55).stroke_width(1)))
                .map_err(text)?;
            chart.draw_series(track.iter().skip(1).map(|&p| Circle::new(p, 2, colour.filled()))).map_err(text)?;
            keys.push(Key { label: format!("U{}", i + 1), colour, dashed: false });
        }
        for m in &self.flagged {
            let colour = CLASS_COLOURS[m.class.unwrap_or(4).min(4)];
            chart.draw_series([Circle::new(m.at, 6, colour.filled())]).map_err(text)?;
            chart.draw_series([Circle::new(m.at, 6, BLACK.stroke_width(1))]).map_err(text)?;
        }
        for m in &self.missed {
            chart.draw_series([Cross::new(m.at, 6, BLACK.stroke_width(2))]).map_err(text)?;
        }
        let (tracks, classes) = strip.split_vertically(LEGEND_H);
        // Each strip is named in the margin left of its first entry.
        let name = |area: &DrawingArea<DB, Shift>, label: &str| {
            let at = (8, (LEGEND_H / 2) as i32 - 8);
            area.draw(&Text::new(label.to_string(), at, ("sans-serif", 14).into_font().color(&BLACK))).map_err(text)
        };
        name(&tracks, "tracks")?;
        legend_strip(&tracks, &keys, 14)?;
        name(&classes, "flagged")?;
        let mut marks: Vec<Key> = self
            .classes
            .iter()
            .chain(std::iter::once(&"unscored".to_string()))
            .enumerate()
            .map(|(k, name)| Key { label: name.clone(), colour: CLASS_COLOURS[k.min(4)], dashed: false })
            .collect();
        marks.push(Key { label: "× missed (planted)".into(), colour: BLACK, dashed: true });
        legend_strip(&classes, &marks, 14)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_map_draws_every_site_track_and_mark() {
        let map = SiteMap {
            title: "site".into(),
            sites: vec![Site { at: (10.0, 20.0), radius: 8.0, label: "T0".into() }],
            tracks: vec![vec![(0.0, 0.0), (5.0, 12.0), (14.0, 28.0)]],
            flagged: vec![Mark { at: (12.0, 27.0), class: Some(1) }, Mark { at: (3.0, 20.0), class: None }],
            missed: vec![Mark { at: (18.0, 20.0), class: Some(0) }],
            classes: vec!["crack".into(), "corrosion".into(), "loosening".into(), "deformation".into()],
        };
        let svg = map.svg().unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("east (m)") && svg.contains("T0"), "{svg}");
        // Each <text> element's content, as plotters writes it: on a line of its own.
        let texts: Vec<&str> = svg.lines().map(str::trim).filter(|l| !l.is_empty() && !l.starts_with('<')).collect();
        for label in ["U1", "tracks", "flagged", "crack", "× missed (planted)"] {
            assert!(texts.contains(&label), "no text '{label}' in {texts:?}");
        }
        // The flagged element of class 1 is drawn in corrosion's colour.
        assert!(svg.contains("#FF7F0E") || svg.contains("#ff7f0e"), "{svg}");
    }
}
