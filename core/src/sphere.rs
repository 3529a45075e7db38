//! Sphere mapping of a task point (section 3.2, eq 5-7): the m x n surface elements c_{d,b},
//! their geometry, and the projection F(p, d) of a camera onto them.

use crate::mission::{CameraSpec, TaskPointSpec};
use crate::vector::Vec3;

/// Largest angle between an element's outward normal and the line to the camera at which the
/// element still shows in an image. Beyond it the element is seen edge-on (or not at all).
pub const MAX_INCIDENCE_DEG: f64 = 80.0;

/// Index of one surface element c_{d,b}: elevation band `d` (0 = bottom) and azimuth sector `b`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ElementId {
    /// Elevation band d, 0..m, counted from the bottom pole.
    pub band: u32,
    /// Azimuth sector b, 0..n, counted anticlockwise from +x.
    pub sector: u32,
}

/// The geometry of one task point's sphere: element centres and normals, precomputed.
#[derive(Clone, Debug)]
pub struct SphereGrid {
    /// Centre O_j.
    pub center: Vec3,
    /// Radius r_j.
    pub radius: f64,
    /// Number m of elevation bands.
    pub bands: u32,
    /// Number n of azimuth sectors.
    pub sectors: u32,
    /// Outward unit normal of each element, indexed `band * sectors + sector`.
    pub normals: Vec<Vec3>,
    /// Local east (increasing azimuth) tangent of each element.
    pub east: Vec<Vec3>,
}

impl SphereGrid {
    /// Cuts the sphere of `t` into its m x n elements.
    pub fn new(t: &TaskPointSpec) -> Self {
        let count = (t.bands * t.sectors) as usize;
        let mut normals = Vec::with_capacity(count);
        let mut east = Vec::with_capacity(count);
        for band in 0..t.bands {
            let elevation =
                -std::f64::consts::FRAC_PI_2 + (f64::from(band) + 0.5) * std::f64::consts::PI / f64::from(t.bands);
            for sector in 0..t.sectors {
                let azimuth = (f64::from(sector) + 0.5) * std::f64::consts::TAU / f64::from(t.sectors);
                let (se, ce) = elevation.sin_cos();
                let (sa, ca) = azimuth.sin_cos();
                normals.push(Vec3::new(ce * ca, ce * sa, se));
                east.push(Vec3::new(-sa, ca, 0.0));
            }
        }
        SphereGrid { center: t.center, radius: t.radius, bands: t.bands, sectors: t.sectors, normals, east }
    }

    /// Number of elements m x n.
    pub fn len(&self) -> usize {
        self.normals.len()
    }

    /// True when the grid has no elements (never for a validated spec).
    pub fn is_empty(&self) -> bool {
        self.normals.is_empty()
    }

    /// Flat index of an element.
    pub fn index(&self, id: ElementId) -> usize {
        (id.band * self.sectors + id.sector) as usize
    }

    /// Element id of a flat index.
    pub fn id(&self, index: usize) -> ElementId {
        let i = index as u32;
        ElementId { band: i / self.sectors, sector: i % self.sectors }
    }

    /// Centre of element `i` on the sphere's surface.
    pub fn point(&self, i: usize) -> Vec3 {
        self.center + self.normals[i] * self.radius
    }

    /// Elevation θ and azimuth φ (radians) of the camera at `p` relative to element `i`, in the
    /// element's tangent frame: (0, 0) means head-on. These are the angles of eq 8.
    pub fn view_angles(&self, i: usize, p: &Vec3) -> (f64, f64) {
        let v = p - self.point(i);
        let n = self.normals[i];
        let e = self.east[i];
        let up = n.cross(&e);
        let (x, y, z) = (v.dot(&n), v.dot(&e), v.dot(&up));
        let azimuth = y.atan2(x);
        let elevation = z.atan2((x * x + y * y).sqrt());
        (elevation, azimuth)
    }

    /// The unit vector `unit` (from element `i` toward a camera) in the element's frame: normal,
    /// east, up; its x is the incidence cosine. The screener renders an element's view from it.
    #[inline]
    pub fn view_local(&self, i: usize, unit: &Vec3) -> Vec3 {
        let up = self.normals[i].cross(&self.east[i]);
        Vec3::new(unit.dot(&self.normals[i]), unit.dot(&self.east[i]), unit.dot(&up))
    }

    /// Cosine of the angle between element `i`'s normal and the line to `p` (1 = head-on).
    pub fn incidence_cos(&self, i: usize, p: &Vec3) -> f64 {
        let v = p - self.point(i);
        let d = v.norm();
        if d <= 0.0 { 0.0 } else { self.normals[i].dot(&v) / d }
    }
}

/// Half field of view, in radians, of `camera` at focal length `focal`: the angle narrows as
/// tan(fov/2) ∝ 1/f, the pinhole relation.
pub fn half_fov(camera: &CameraSpec, focal: f64) -> f64 {
    let t = (camera.fov_deg.to_radians() / 2.0).tan() * camera.focal_min / focal;
    t.atan()
}

/// A camera pose and zoom, with the cosines F(p, d) compares against precomputed.
#[derive(Clone, Copy, Debug)]
pub struct CameraView {
    /// Camera position p.
    pub position: Vec3,
    /// Unit aim direction d.
    pub dir: Vec3,
    /// Half field of view at this focal length, radians.
    pub half_fov: f64,
    /// cos of `half_fov`.
    cos_half_fov: f64,
    /// cos of [`MAX_INCIDENCE_DEG`].
    cos_max_incidence: f64,
    /// Farthest resolvable distance.
    pub max_range: f64,
}

impl CameraView {
    /// A camera at `position` aiming along unit `dir` with focal length `focal`.
    pub fn new(position: Vec3, dir: Vec3, camera: &CameraSpec, focal: f64) -> Self {
        let half = half_fov(camera, focal);
        CameraView {
            position,
            dir,
            half_fov: half,
            cos_half_fov: half.cos(),
            cos_max_incidence: MAX_INCIDENCE_DEG.to_radians().cos(),
            max_range: camera.max_range,
        }
    }
}

/// F(p, d) of eq 5 for one element: does the camera see element `i`? It must face the camera,
/// lie inside the field of view and within range. A sphere is convex, so facing also means
/// unoccluded by its own surface.
pub fn sees(grid: &SphereGrid, i: usize, view: &CameraView) -> bool {
    let to_element = grid.point(i) - view.position;
    let dist = to_element.norm();
    if dist <= 0.0 || dist > view.max_range {
        return false;
    }
    // Facing: the normal points back towards the camera within MAX_INCIDENCE_DEG.
    if -grid.normals[i].dot(&to_element) < view.cos_max_incidence * dist {
        return false;
    }
    view.dir.dot(&to_element) >= view.cos_half_fov * dist
}

/// F(p, d) of eq 5 over a whole grid: calls `visit` with each element the camera sees.
pub fn project(grid: &SphereGrid, view: &CameraView, mut visit: impl FnMut(usize)) {
    // Cull the whole sphere first: nothing on it can be in range or in view otherwise.
    let to_center = grid.center - view.position;
    let dc = to_center.norm();
    if dc - grid.radius > view.max_range {
        return;
    }
    if dc > grid.radius {
        let angular_radius = (grid.radius / dc).asin();
        let off_axis = (view.dir.dot(&to_center) / dc).clamp(-1.0, 1.0).acos();
        if off_axis - angular_radius > view.half_fov {
            return;
        }
    }
    for i in 0..grid.len() {
        if sees(grid, i, view) {
            visit(i);
        }
    }
}
