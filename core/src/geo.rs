//! Where the local frame is on Earth. A mission's world coordinates are a local east-north-up
//! frame (x east, y north, z up, metres); its optional [`GeoOrigin`] is the WGS84 point of that
//! frame's origin, which turns any local position into latitude, longitude and ellipsoidal height
//! and back, exactly (through Earth-centred coordinates, not a flat-Earth approximation), so
//! exports land where GIS tools expect and GeoJSON sites can be imported.

use serde::{Deserialize, Serialize};

use crate::spec_error::SpecError;
use crate::vector::Vec3;

/// WGS84 semi-major axis, metres.
const A: f64 = 6_378_137.0;
/// WGS84 flattening.
const F: f64 = 1.0 / 298.257_223_563;
/// First eccentricity squared.
const E2: f64 = F * (2.0 - F);

/// A WGS84 position: latitude and longitude in degrees, height above the ellipsoid in metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeoOrigin {
    /// Latitude, degrees north (-90..=90).
    pub lat_deg: f64,
    /// Longitude, degrees east (-180..=180).
    pub lon_deg: f64,
    /// Height above the WGS84 ellipsoid, metres.
    pub alt_m: f64,
}

/// A position as latitude, longitude and height (the same fields as an origin).
pub type Geodetic = GeoOrigin;

impl GeoOrigin {
    /// Earth-centred, Earth-fixed coordinates of this position, metres.
    fn ecef(&self) -> Vec3 {
        let (lat, lon) = (self.lat_deg.to_radians(), self.lon_deg.to_radians());
        let n = A / (1.0 - E2 * lat.sin().powi(2)).sqrt();
        Vec3::new(
            (n + self.alt_m) * lat.cos() * lon.cos(),
            (n + self.alt_m) * lat.cos() * lon.sin(),
            (n * (1.0 - E2) + self.alt_m) * lat.sin(),
        )
    }

    /// The position of Earth-centred coordinates (Bowring's iteration; below a micrometre after
    /// a few rounds anywhere near the surface).
    fn from_ecef(p: &Vec3) -> Geodetic {
        let lon = p.y.atan2(p.x);
        let r = p.x.hypot(p.y);
        let mut lat = p.z.atan2(r * (1.0 - E2));
        for _ in 0..8 {
            let n = A / (1.0 - E2 * lat.sin().powi(2)).sqrt();
            lat = (p.z + E2 * n * lat.sin()).atan2(r);
        }
        let n = A / (1.0 - E2 * lat.sin().powi(2)).sqrt();
        // Stable at every latitude, poles included.
        let alt = r * lat.cos() + (p.z + E2 * n * lat.sin()) * lat.sin() - n;
        GeoOrigin { lat_deg: lat.to_degrees(), lon_deg: lon.to_degrees(), alt_m: alt }
    }

    /// East, north and up unit vectors at this position, in Earth-centred coordinates.
    fn enu_axes(&self) -> [Vec3; 3] {
        let (lat, lon) = (self.lat_deg.to_radians(), self.lon_deg.to_radians());
        [
            Vec3::new(-lon.sin(), lon.cos(), 0.0),
            Vec3::new(-lat.sin() * lon.cos(), -lat.sin() * lon.sin(), lat.cos()),
            Vec3::new(lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin()),
        ]
    }

    /// The WGS84 position of `local`, a point of the east-north-up frame whose origin this is.
    pub fn to_geodetic(&self, local: &Vec3) -> Geodetic {
        let [e, n, u] = self.enu_axes();
        GeoOrigin::from_ecef(&(self.ecef() + e * local.x + n * local.y + u * local.z))
    }

    /// The local east-north-up coordinates of a WGS84 position (the inverse of [`Self::to_geodetic`]).
    pub fn to_local(&self, g: &Geodetic) -> Vec3 {
        let [e, n, u] = self.enu_axes();
        let d = g.ecef() - self.ecef();
        Vec3::new(e.dot(&d), n.dot(&d), u.dot(&d))
    }

    /// Checks this is a position on Earth; the error names `field`'s part and why.
    pub fn check(&self, field: &str) -> Result<(), SpecError> {
        let finite = [("lat_deg", self.lat_deg), ("lon_deg", self.lon_deg), ("alt_m", self.alt_m)];
        if let Some((name, v)) = finite.iter().find(|(_, v)| !v.is_finite()) {
            return Err(SpecError::new(format!("{field}.{name}"), format!("must be a finite number, got {v}")));
        }
        if !(-90.0..=90.0).contains(&self.lat_deg) {
            return Err(SpecError::new(
                format!("{field}.lat_deg"),
                format!("must be in -90..=90, got {}", self.lat_deg),
            ));
        }
        if !(-180.0..=180.0).contains(&self.lon_deg) {
            let reason = format!("must be in -180..=180, got {}", self.lon_deg);
            return Err(SpecError::new(format!("{field}.lon_deg"), reason));
        }
        // Below the deepest ocean trench or past low Earth orbit is a typo, not a site.
        if !(-11_000.0..=100_000.0).contains(&self.alt_m) {
            let reason = format!("must be in -11000..=100000 m, got {}", self.alt_m);
            return Err(SpecError::new(format!("{field}.alt_m"), reason));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ZURICH: GeoOrigin = GeoOrigin { lat_deg: 47.3769, lon_deg: 8.5417, alt_m: 408.0 };

    #[test]
    fn the_origin_is_the_origin_and_up_is_up() {
        let g = ZURICH.to_geodetic(&Vec3::zeros());
        assert!((g.lat_deg - ZURICH.lat_deg).abs() < 1e-12 && (g.lon_deg - ZURICH.lon_deg).abs() < 1e-12);
        assert!((g.alt_m - ZURICH.alt_m).abs() < 1e-6, "{g:?}");
        let up = ZURICH.to_geodetic(&Vec3::new(0.0, 0.0, 100.0));
        assert!((up.alt_m - 508.0).abs() < 1e-6 && (up.lat_deg - ZURICH.lat_deg).abs() < 1e-12, "{up:?}");
    }

    #[test]
    fn a_kilometre_north_and_east_matches_the_ellipsoids_radii_of_curvature() {
        // Meridian radius M = a(1-e²)/(1-e² sin²φ)^1.5 and prime vertical N = a/(1-e² sin²φ)^0.5:
        // at height h a small step north turns the latitude by d/(M+h), east the longitude by
        // d/((N+h) cos φ).
        let lat = ZURICH.lat_deg.to_radians();
        let w = 1.0 - E2 * lat.sin().powi(2);
        let (m, n) = (A * (1.0 - E2) / w.powf(1.5) + ZURICH.alt_m, A / w.sqrt() + ZURICH.alt_m);
        let north = ZURICH.to_geodetic(&Vec3::new(0.0, 1000.0, 0.0));
        let east = ZURICH.to_geodetic(&Vec3::new(1000.0, 0.0, 0.0));
        let dlat = (north.lat_deg - ZURICH.lat_deg).to_radians();
        let dlon = (east.lon_deg - ZURICH.lon_deg).to_radians();
        assert!((dlat - 1000.0 / m).abs() < 1e-9, "{dlat} vs {}", 1000.0 / m);
        assert!((dlon - 1000.0 / (n * lat.cos())).abs() < 1e-9, "{dlon}");
        // A flat tangent plane: going 1 km sideways rises above it by d²/2R (about 8 cm).
        assert!((north.alt_m - ZURICH.alt_m - 1000.0f64.powi(2) / (2.0 * m)).abs() < 1e-3, "{north:?}");
    }

    #[test]
    fn agrees_with_proj() {
        // PROJ 9 through pyproj: Transformer.from_pipeline("+proj=pipeline +step +proj=unitconvert
        // +xy_in=deg +xy_out=rad +step +proj=cart +ellps=WGS84 +step +proj=topocentric
        // +ellps=WGS84 +lat_0=47.3769 +lon_0=8.5417 +h_0=408").transform(e, n, u, direction="INVERSE")
        let proj = [
            ([0.0, 1000.0, 0.0], [8.541700000000002, 47.385893986650764, 408.0784873627126]),
            ([1000.0, 0.0, 0.0], [8.55494076626342, 47.37689923530704, 408.0782456025481]),
            ([500.0, 500.0, 200.0], [8.548320738915239, 47.381396662755805, 608.0391820147634]),
        ];
        for (local, [lon, lat, alt]) in proj {
            let g = ZURICH.to_geodetic(&Vec3::from(local));
            assert!((g.lon_deg - lon).abs() < 1e-10 && (g.lat_deg - lat).abs() < 1e-10, "{local:?}: {g:?}");
            assert!((g.alt_m - alt).abs() < 1e-6, "{local:?}: {g:?}");
        }
    }

    #[test]
    fn local_and_geodetic_round_trip_everywhere() {
        let origins = [
            ZURICH,
            GeoOrigin { lat_deg: -33.86, lon_deg: 151.21, alt_m: 0.0 },
            GeoOrigin { lat_deg: 89.9, lon_deg: -179.9, alt_m: 2800.0 },
            GeoOrigin { lat_deg: 0.0, lon_deg: 0.0, alt_m: -30.0 },
        ];
        for o in origins {
            for p in [Vec3::new(500.0, 500.0, 200.0), Vec3::new(-1200.0, 35.0, 5.0), Vec3::new(1.0, -2.0, 3.0)] {
                let back = o.to_local(&o.to_geodetic(&p));
                assert!((back - p).norm() < 1e-6, "{o:?} {p} -> {back}");
            }
        }
    }

    #[test]
    fn positions_off_the_earth_name_their_field() {
        let bad = GeoOrigin { lat_deg: 91.0, ..ZURICH };
        assert_eq!(bad.check("origin").map_err(|e| e.field), Err("origin.lat_deg".into()));
        let bad = GeoOrigin { lon_deg: f64::NAN, ..ZURICH };
        assert_eq!(bad.check("origin").map_err(|e| e.field), Err("origin.lon_deg".into()));
        assert!(ZURICH.check("origin").is_ok());
    }
}
