//! Validation of a [`MissionSpec`]: every rule names the field it checks, so a bad mission file
//! (or, later, a bad `POST /missions` body) gets one clear error instead of a panic downstream.

use std::collections::BTreeSet;

use crate::mission::MissionSpec;
pub use crate::spec_error::{SpecError, parse_json};
use crate::vector::Vec3;

/// Most elements one task point may have (m x n); beyond it a grid is treated as a mistake.
pub const MAX_ELEMENTS_PER_POINT: u32 = 10_000;
/// Most UAVs in one mission.
pub const MAX_UAVS: usize = 256;
/// Most task points in one mission.
pub const MAX_TASK_POINTS: usize = 10_000;
/// Longest horizon in steps.
pub const MAX_HORIZON: u32 = 1_000_000;
/// Most surface elements in one mission, over all its task points (`paper-default` has 2,880):
/// U0 keeps a row per element, so a mission's size must be bounded, not only each grid's.
pub const MAX_ELEMENTS: u64 = 200_000;
/// Strongest mean wind at 20 ft, m/s: MIL-F-8785C's "severe" turbulence (45 kt is 23.2 m/s).
pub const MAX_WIND_20FT: f64 = 23.2;
/// Longest position-hold time constant, s.
pub const MAX_POSITION_LAG: f64 = 60.0;
/// Longest exposure, s.
pub const MAX_EXPOSURE: f64 = 1.0;
/// Longest mission name, in characters.
pub const MAX_NAME_CHARS: usize = 200;

type Check = Result<(), SpecError>;

fn finite(field: &str, v: f64) -> Check {
    if v.is_finite() { Ok(()) } else { Err(SpecError::new(field, format!("must be a finite number, got {v}"))) }
}

fn positive(field: &str, v: f64) -> Check {
    finite(field, v)?;
    if v > 0.0 { Ok(()) } else { Err(SpecError::new(field, format!("must be > 0, got {v}"))) }
}

fn non_negative(field: &str, v: f64) -> Check {
    finite(field, v)?;
    if v >= 0.0 { Ok(()) } else { Err(SpecError::new(field, format!("must be >= 0, got {v}"))) }
}

/// A number in [0, max].
fn at_most(field: &str, v: f64, max: f64) -> Check {
    non_negative(field, v)?;
    if v <= max { Ok(()) } else { Err(SpecError::new(field, format!("must be <= {max}, got {v}"))) }
}

fn unit(field: &str, v: f64) -> Check {
    finite(field, v)?;
    if (0.0..=1.0).contains(&v) { Ok(()) } else { Err(SpecError::new(field, format!("must lie in [0, 1], got {v}"))) }
}

fn finite_vec(field: &str, v: &Vec3) -> Check {
    for (axis, x) in ["x", "y", "z"].iter().zip(v.iter()) {
        finite(&format!("{field}.{axis}"), *x)?;
    }
    Ok(())
}

fn inside(field: &str, v: &Vec3, size: &Vec3) -> Check {
    finite_vec(field, v)?;
    for (i, axis) in ["x", "y", "z"].iter().enumerate() {
        if v[i] < 0.0 || v[i] > size[i] {
            return Err(SpecError::new(
                format!("{field}.{axis}"),
                format!("{} lies outside the space [0, {}]", v[i], size[i]),
            ));
        }
    }
    Ok(())
}

/// Whether `c` reorders or hides text where it is shown: the Unicode bidirectional controls
/// (embeddings, overrides, isolates and marks). A name holding one can make a log line or a table
/// read as something else (U+202E turns what follows right to left).
pub fn is_bidi_control(c: char) -> bool {
    matches!(c, '\u{061C}' | '\u{200E}' | '\u{200F}' | '\u{202A}'..='\u{202E}' | '\u{2066}'..='\u{2069}')
}

/// Checks a name a client sends that U0 logs or shows people: at most `max_chars` characters, no
/// control characters (a newline would forge a log line, an escape recolour a terminal) and no
/// bidirectional controls ([`is_bidi_control`]).
pub fn check_text(field: &str, text: &str, max_chars: usize) -> Check {
    if text.chars().count() > max_chars {
        return Err(SpecError::new(field, format!("at most {max_chars} characters")));
    }
    if text.chars().any(char::is_control) {
        return Err(SpecError::new(field, "must not contain control characters (newlines, tabs, escapes)"));
    }
    if text.chars().any(is_bidi_control) {
        return Err(SpecError::new(field, "must not contain bidirectional controls (U+202A-202E, U+2066-2069)"));
    }
    Ok(())
}

/// `text` fit to log and show whatever a client put in it: control and bidirectional characters
/// replaced by U+FFFD, and cut to `max_chars` characters (with "…" where it was cut). For free text
/// U0 keeps rather than refuses (a failing job's error still belongs in its record).
pub fn clean_text(text: &str, max_chars: usize) -> String {
    let mut out: String = text
        .chars()
        .take(max_chars)
        .map(|c| if c.is_control() || is_bidi_control(c) { '\u{FFFD}' } else { c })
        .collect();
    if text.chars().nth(max_chars).is_some() {
        out.push('…');
    }
    out
}

impl MissionSpec {
    /// Checks every field; the first violation found is returned.
    pub fn validate(&self) -> Check {
        // A name is shown in logs and tables: no control characters (a newline would forge a
        // log line), and not unbounded.
        check_text("name", &self.name, MAX_NAME_CHARS)?;
        let size = &self.space.size;
        finite_vec("space.size", size)?;
        for (i, axis) in ["x", "y", "z"].iter().enumerate() {
            positive(&format!("space.size.{axis}"), size[i])?;
        }
        inside("base", &self.base, size)?;
        if let Some(origin) = &self.origin {
            origin.check("origin")?;
        }
        positive("min_separation", self.min_separation)?;
        positive("communication_range", self.communication_range)?;
        positive("time_step", self.time_step)?;
        if self.horizon == 0 || self.horizon > MAX_HORIZON {
            return Err(SpecError::new("horizon", format!("must be in 1..={MAX_HORIZON}, got {}", self.horizon)));
        }
        if let Some(w) = &self.wind {
            at_most("wind.speed_20ft", w.speed_20ft, MAX_WIND_20FT)?;
            finite("wind.direction_deg", w.direction_deg)?;
            at_most("wind.position_lag", w.position_lag, MAX_POSITION_LAG)?;
        }
        self.validate_fleet()?;
        self.validate_task_points()?;
        self.validate_parameters()
    }

    fn validate_fleet(&self) -> Check {
        if self.uavs.is_empty() {
            return Err(SpecError::new("uavs", "the fleet is empty: at least one UAV is needed"));
        }
        if self.uavs.len() > MAX_UAVS {
            return Err(SpecError::new("uavs", format!("at most {MAX_UAVS} UAVs, got {}", self.uavs.len())));
        }
        for (i, u) in self.uavs.iter().enumerate() {
            let f = |name: &str| format!("uavs[{i}].{name}");
            inside(&f("start"), &u.start, &self.space.size)?;
            positive(&f("energy"), u.energy)?;
            positive(&f("max_speed"), u.max_speed)?;
            let c = &u.camera;
            positive(&f("camera.fov_deg"), c.fov_deg)?;
            if c.fov_deg >= 180.0 {
                return Err(SpecError::new(f("camera.fov_deg"), format!("must be < 180, got {}", c.fov_deg)));
            }
            positive(&f("camera.focal_min"), c.focal_min)?;
            positive(&f("camera.focal_max"), c.focal_max)?;
            if c.focal_max < c.focal_min {
                return Err(SpecError::new(
                    f("camera.focal_max"),
                    format!("must be >= focal_min ({}), got {}", c.focal_min, c.focal_max),
                ));
            }
            positive(&f("camera.full_quality_ratio"), c.full_quality_ratio)?;
            positive(&f("camera.max_range"), c.max_range)?;
            if let Some(b) = &c.blur {
                at_most(&f("camera.blur.exposure"), b.exposure, MAX_EXPOSURE)?;
                positive(&f("camera.blur.pixel_footprint"), b.pixel_footprint)?;
            }
        }
        for i in 0..self.uavs.len() {
            for j in 0..i {
                let d = (self.uavs[i].start - self.uavs[j].start).norm();
                if d < self.min_separation {
                    return Err(SpecError::new(
                        format!("uavs[{i}].start"),
                        format!("is {d:.3} from uavs[{j}].start, closer than min_separation {}", self.min_separation),
                    ));
                }
            }
        }
        Ok(())
    }

    fn validate_task_points(&self) -> Check {
        if self.task_points.len() > MAX_TASK_POINTS {
            return Err(SpecError::new(
                "task_points",
                format!("at most {MAX_TASK_POINTS}, got {}", self.task_points.len()),
            ));
        }
        let elements: u64 = self.task_points.iter().map(|t| u64::from(t.bands) * u64::from(t.sectors)).sum();
        if elements > MAX_ELEMENTS {
            return Err(SpecError::new(
                "task_points",
                format!("the grids have {elements} elements in all, more than {MAX_ELEMENTS} a mission"),
            ));
        }
        for (j, t) in self.task_points.iter().enumerate() {
            let f = |name: &str| format!("task_points[{j}].{name}");
            inside(&f("center"), &t.center, &self.space.size)?;
            positive(&f("radius"), t.radius)?;
            non_negative(&f("volume"), t.volume)?;
            // U0 sits at the base: no inspection sphere may enclose it.
            let gap = (t.center - self.base).norm() - t.radius;
            if gap < self.min_separation {
                return Err(SpecError::new(
                    f("center"),
                    format!(
                        "its sphere (radius {}) comes within {gap:.1} of the base, closer than min_separation {}",
                        t.radius, self.min_separation
                    ),
                ));
            }
            if t.bands == 0 {
                return Err(SpecError::new(f("bands"), "must be at least 1"));
            }
            if t.sectors == 0 {
                return Err(SpecError::new(f("sectors"), "must be at least 1"));
            }
            let n = u64::from(t.bands) * u64::from(t.sectors);
            if n > u64::from(MAX_ELEMENTS_PER_POINT) {
                return Err(SpecError::new(
                    f("bands"),
                    format!("a {} x {} grid has {n} elements, more than {MAX_ELEMENTS_PER_POINT}", t.bands, t.sectors),
                ));
            }
            let mut key = BTreeSet::new();
            for (k, e) in t.key.iter().enumerate() {
                check_element(&f(&format!("key[{k}]")), e, t.bands, t.sectors)?;
                if !key.insert(*e) {
                    return Err(SpecError::new(f(&format!("key[{k}]")), format!("element {e:?} is listed twice")));
                }
            }
            let mut skip = BTreeSet::new();
            for (k, e) in t.uninspected.iter().enumerate() {
                let field = f(&format!("uninspected[{k}]"));
                check_element(&field, e, t.bands, t.sectors)?;
                if key.contains(e) {
                    return Err(SpecError::new(field, format!("element {e:?} is also listed as key")));
                }
                if !skip.insert(*e) {
                    return Err(SpecError::new(field, format!("element {e:?} is listed twice")));
                }
            }
            let mut defective = BTreeSet::new();
            for (k, d) in t.defects.iter().enumerate() {
                let field = f(&format!("defects[{k}].element"));
                check_element(&field, &d.element, t.bands, t.sectors)?;
                if !defective.insert(d.element) {
                    return Err(SpecError::new(field, format!("element {:?} already carries a defect", d.element)));
                }
                if let Some(o) = d.orientation_deg {
                    finite(&f(&format!("defects[{k}].orientation_deg")), o)?;
                }
            }
            for i in 0..j {
                let o = &self.task_points[i];
                let gap = (t.center - o.center).norm() - t.radius - o.radius;
                if gap < self.min_separation {
                    return Err(SpecError::new(
                        f("center"),
                        format!(
                            "its sphere is {gap:.3} from task_points[{i}]'s, closer than min_separation {}",
                            self.min_separation
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    fn validate_parameters(&self) -> Check {
        unit("weights.major", self.weights.major)?;
        unit("weights.normal", self.weights.normal)?;
        if self.weights.normal <= 0.0 || self.weights.major <= self.weights.normal {
            return Err(SpecError::new(
                "weights",
                format!(
                    "need major > normal > 0 (eq 6), got major {} and normal {}",
                    self.weights.major, self.weights.normal
                ),
            ));
        }
        unit("screening.threshold_low", self.screening.threshold_low)?;
        unit("screening.threshold_high", self.screening.threshold_high)?;
        if self.screening.threshold_low > self.screening.threshold_high {
            return Err(SpecError::new(
                "screening.threshold_low",
                format!(
                    "must not exceed threshold_high ({}), got {}",
                    self.screening.threshold_high, self.screening.threshold_low
                ),
            ));
        }
        positive("bandwidth.total", self.bandwidth.total)?;
        positive("bandwidth.fine_required", self.bandwidth.fine_required)?;
        non_negative("bandwidth.report_required", self.bandwidth.report_required)?;
        non_negative("energy.per_distance", self.energy.per_distance)?;
        non_negative("energy.per_shot", self.energy.per_shot)?;
        non_negative("energy.per_time", self.energy.per_time)?;
        unit("fine.quality_threshold", self.fine.quality_threshold)?;
        if self.fine.views_required == 0 || self.fine.views_required > 16 {
            return Err(SpecError::new(
                "fine.views_required",
                format!("must be in 1..=16, got {}", self.fine.views_required),
            ));
        }
        if self.fine.directional_views > 16 {
            return Err(SpecError::new(
                "fine.directional_views",
                format!("must be in 0..=16 (0: as views_required), got {}", self.fine.directional_views),
            ));
        }
        if self.fine.hover_steps > 100 {
            return Err(SpecError::new(
                "fine.hover_steps",
                format!("must be in 0..=100, got {}", self.fine.hover_steps),
            ));
        }
        finite("fine.min_view_angle_deg", self.fine.min_view_angle_deg)?;
        if !(0.0..=90.0).contains(&self.fine.min_view_angle_deg) {
            return Err(SpecError::new(
                "fine.min_view_angle_deg",
                format!("must lie in [0, 90], got {}", self.fine.min_view_angle_deg),
            ));
        }
        if self.fine.deadline == 0 {
            return Err(SpecError::new("fine.deadline", "must be at least 1 step"));
        }
        if self.fine.max_cooperators == 0 {
            return Err(SpecError::new("fine.max_cooperators", "must be at least 1"));
        }
        for (name, v) in [
            ("reward.quality", self.reward.quality),
            ("reward.collab", self.reward.collab),
            ("reward.energy", self.reward.energy),
            ("reward.time", self.reward.time),
            ("reward.uplink", self.reward.uplink),
            ("reward.expiry", self.reward.expiry),
        ] {
            non_negative(name, v)?;
        }
        Ok(())
    }
}

fn check_element(field: &str, e: &[u32; 2], bands: u32, sectors: u32) -> Check {
    if e[0] >= bands {
        return Err(SpecError::new(field, format!("band {} is outside 0..{bands}", e[0])));
    }
    if e[1] >= sectors {
        return Err(SpecError::new(field, format!("sector {} is outside 0..{sectors}", e[1])));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_with_controls_or_bidi_overrides_is_refused_or_cleaned() {
        assert!(check_text("n", "plain name", 20).is_ok());
        for bad in ["a\nb", "a\u{1b}[31m", "a\u{202E}b", "a\u{2067}b", &"x".repeat(21)] {
            assert_eq!(check_text("n", bad, 20).unwrap_err().field, "n", "{bad:?}");
        }
        assert_eq!(clean_text("a\nb\u{202E}c", 10), "a\u{FFFD}b\u{FFFD}c");
        assert_eq!(clean_text("abcdef", 3), "abc…");
    }
}
