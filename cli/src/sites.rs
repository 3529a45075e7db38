//! `kestrel scenario --sites FILE`: task points from GeoJSON. Each Point feature of a
//! FeatureCollection (RFC 7946: longitude, latitude and optionally height above the WGS84
//! ellipsoid, default 0) becomes a task point at that place, with an optional `radius_m`
//! property (default: drawn as a preset draws it). The local frame's origin is `--origin`, or
//! else placed south-west of and below the sites so that every one lies inside the space with
//! room around it; it is written into the spec, so exports go back to the same coordinates.

use anyhow::{Context, Result, bail};
use kestrel_core::geo::GeoOrigin;
use kestrel_core::preset::Site;
use kestrel_core::{MissionSpec, Preset, Vec3};
use serde::Deserialize;

/// Radius of a site without `radius_m`, and the most one may have, metres.
const DEFAULT_RADIUS_M: f64 = 10.0;
const MAX_RADIUS_M: f64 = 200.0;

/// The room left around the sites when the origin is derived: a preset's margin (three radii
/// and the minimum separation) and as much again, so UAVs can circle the outermost site.
fn margin(radius: f64) -> f64 {
    2.0 * (3.0 * radius + 10.0)
}

#[derive(Deserialize)]
struct Collection {
    #[serde(rename = "type")]
    kind: String,
    #[serde(default)]
    features: Vec<serde_json::Value>,
}

/// One site read from the file: where and how big.
struct GeoSite {
    place: GeoOrigin,
    radius: f64,
}

/// The sites of a FeatureCollection; errors name the feature and the field.
fn read(text: &str) -> Result<Vec<GeoSite>> {
    let doc: Collection = serde_json::from_str(text).context("not a GeoJSON document")?;
    if doc.kind != "FeatureCollection" {
        bail!("type: expected a FeatureCollection, got {:?}", doc.kind);
    }
    let mut sites = Vec::with_capacity(doc.features.len());
    for (i, f) in doc.features.iter().enumerate() {
        let at = |field: &str| format!("features[{i}].{field}");
        if f["type"] != "Feature" {
            bail!("{}: expected \"Feature\", got {}", at("type"), f["type"]);
        }
        if f["geometry"]["type"] != "Point" {
            bail!("{}: a task point is a Point, got {}", at("geometry.type"), f["geometry"]["type"]);
        }
        let coords: Vec<f64> = serde_json::from_value(f["geometry"]["coordinates"].clone())
            .map_err(|e| anyhow::anyhow!("{}: {e}", at("geometry.coordinates")))?;
        let (lon, lat, alt) = match coords.as_slice() {
            [lon, lat] => (*lon, *lat, 0.0),
            [lon, lat, alt] => (*lon, *lat, *alt),
            _ => bail!(
                "{}: [longitude, latitude] or [longitude, latitude, height], got {coords:?}",
                at("geometry.coordinates")
            ),
        };
        let place = GeoOrigin { lat_deg: lat, lon_deg: lon, alt_m: alt };
        place.check(&at("geometry.coordinates")).map_err(|e| anyhow::anyhow!("{}: {}", e.field, e.reason))?;
        let radius = match &f["properties"]["radius_m"] {
            serde_json::Value::Null => DEFAULT_RADIUS_M,
            v => v.as_f64().filter(|r| *r > 0.0 && *r <= MAX_RADIUS_M).with_context(|| {
                format!("{}: a radius in metres, in (0, {MAX_RADIUS_M}], got {v}", at("properties.radius_m"))
            })?,
        };
        sites.push(GeoSite { place, radius });
    }
    if sites.is_empty() {
        bail!("features: no Point feature, so no task point");
    }
    Ok(sites)
}

/// The origin south-west of and below every site, with [`margin`] to spare.
fn derived_origin(sites: &[GeoSite]) -> GeoOrigin {
    // Local positions about the first site, then the corner they need, mapped back to WGS84.
    let about = sites[0].place;
    let room = margin(sites.iter().map(|s| s.radius).fold(0.0, f64::max));
    let corner = sites
        .iter()
        .map(|s| about.to_local(&s.place))
        .fold(Vec3::repeat(f64::INFINITY), |m, p| m.inf(&p))
        .add_scalar(-room);
    about.to_geodetic(&corner)
}

/// The preset's mission for `seed` on the sites of the GeoJSON `text`, its origin `origin` or
/// derived; the spec is validated, so a site outside the space (only with `--origin`) is named.
pub fn mission(preset: Preset, seed: u64, text: &str, origin: Option<GeoOrigin>) -> Result<MissionSpec> {
    let sites = read(text)?;
    let origin = origin.unwrap_or_else(|| derived_origin(&sites));
    let local: Vec<Site> = sites.iter().map(|s| Site { center: origin.to_local(&s.place), radius: s.radius }).collect();
    let mut spec = preset.generate_on_sites(seed, &local);
    spec.origin = Some(origin);
    spec.validate()
        .map_err(|e| anyhow::anyhow!("the mission on these sites is not valid: {}: {}", e.field, e.reason))?;
    Ok(spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SITES: &str = r#"{"type": "FeatureCollection", "features": [
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": [8.5417, 47.3769, 420.0]}, "properties": {"radius_m": 12}},
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": [8.5450, 47.3790, 440.0]}, "properties": null},
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": [8.5400, 47.3800]}, "properties": {"name": "mast"}}
    ]}"#;

    #[test]
    fn every_point_becomes_a_task_point_at_its_place() {
        let spec = mission(Preset::Small, 4, SITES, None).expect("a mission");
        let origin = spec.origin.expect("an origin");
        assert_eq!(spec.task_points.len(), 3);
        assert_eq!(spec.task_points[0].radius, 12.0);
        assert_eq!(spec.task_points[1].radius, DEFAULT_RADIUS_M);
        let back = origin.to_geodetic(&spec.task_points[1].center);
        assert!((back.lon_deg - 8.5450).abs() < 1e-9 && (back.lat_deg - 47.3790).abs() < 1e-9, "{back:?}");
        assert!((back.alt_m - 440.0).abs() < 1e-6, "{back:?}");
        // The derived origin leaves room: no task point nearer a wall than three radii.
        for t in &spec.task_points {
            assert!(t.center.min() >= 3.0 * t.radius, "{:?}", t.center);
        }
    }

    #[test]
    fn an_origin_that_leaves_a_site_outside_the_space_is_refused_naming_the_site() {
        // North-east of every site: they all get negative local coordinates.
        let origin = GeoOrigin { lat_deg: 47.39, lon_deg: 8.56, alt_m: 400.0 };
        let err = mission(Preset::Small, 4, SITES, Some(origin)).expect_err("refused").to_string();
        assert!(err.contains("task_points[0].center"), "{err}");
        // One south-west of them works, and is the spec's origin.
        let origin = GeoOrigin { lat_deg: 47.37, lon_deg: 8.53, alt_m: -100.0 };
        assert_eq!(mission(Preset::Small, 4, SITES, Some(origin)).expect("a mission").origin, Some(origin));
    }

    #[test]
    fn a_bad_feature_is_named() {
        let line = r#"{"type": "FeatureCollection", "features": [
            {"type": "Feature", "geometry": {"type": "Point", "coordinates": [8.5, 47.3]}},
            {"type": "Feature", "geometry": {"type": "LineString", "coordinates": [[8.5, 47.3], [8.6, 47.4]]}}]}"#;
        let err = mission(Preset::Small, 1, line, None).expect_err("refused").to_string();
        assert!(err.contains("features[1].geometry.type"), "{err}");
        let lat = r#"{"type": "FeatureCollection", "features": [
            {"type": "Feature", "geometry": {"type": "Point", "coordinates": [8.5, 97.3]}}]}"#;
        let err = mission(Preset::Small, 1, lat, None).expect_err("refused").to_string();
        assert!(err.contains("features[0].geometry.coordinates.lat_deg"), "{err}");
        let radius = r#"{"type": "FeatureCollection", "features": [
            {"type": "Feature", "geometry": {"type": "Point", "coordinates": [8.5, 47.3]}, "properties": {"radius_m": -1}}]}"#;
        let err = mission(Preset::Small, 1, radius, None).expect_err("refused").to_string();
        assert!(err.contains("features[0].properties.radius_m"), "{err}");
        let err = mission(Preset::Small, 1, r#"{"type": "Feature"}"#, None).expect_err("refused").to_string();
        assert!(err.contains("FeatureCollection"), "{err}");
    }
}
