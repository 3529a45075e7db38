//! Sphere mapping and image quality: F(p, d) (eq 5), Q (eq 8-12), the bandwidth factor g.

use kestrel_core::imaging::{bandwidth_factor, q_eff, q_final, q_fine, q_shot};
use kestrel_core::mission::{CameraSpec, TaskPointSpec};
use kestrel_core::sphere::{CameraView, SphereGrid, sees};
use kestrel_core::{Preset, Vec3};
use proptest::prelude::*;

fn camera() -> CameraSpec {
    CameraSpec { fov_deg: 60.0, focal_min: 8.0, focal_max: 24.0, full_quality_ratio: 1.4, max_range: 150.0, blur: None }
}

fn grid() -> SphereGrid {
    SphereGrid::new(&TaskPointSpec {
        center: Vec3::new(100.0, 100.0, 100.0),
        radius: 10.0,
        volume: 0.0,
        bands: 6,
        sectors: 12,
        key: vec![],
        uninspected: vec![],
        defects: vec![],
    })
}

/// A camera `distance` out along element i's normal, looking back at it.
fn facing_view(g: &SphereGrid, i: usize, distance: f64) -> CameraView {
    let p = g.point(i) + g.normals[i] * distance;
    CameraView::new(p, -g.normals[i], &camera(), 8.0)
}

#[test]
fn a_camera_facing_an_element_sees_it() {
    let g = grid();
    for i in 0..g.len() {
        assert!(sees(&g, i, &facing_view(&g, i, 20.0)), "element {i} faced head-on is not seen");
    }
}

#[test]
fn an_element_behind_the_sphere_is_not_seen() {
    let g = grid();
    let i = g.len() / 2;
    // Camera on the far side of the sphere, aiming through the centre at the element.
    let p = g.center - g.normals[i] * 30.0;
    let view = CameraView::new(p, (g.point(i) - p).normalize(), &camera(), 8.0);
    assert!(!sees(&g, i, &view));
}

#[test]
fn an_element_outside_the_field_of_view_is_not_seen() {
    let g = grid();
    let i = g.len() / 2;
    let p = g.point(i) + g.normals[i] * 20.0;
    // Aim 45 degrees off the element: outside a 60-degree field of view (30 degrees half).
    let toward = -g.normals[i];
    let side = g.east[i];
    let off = (toward + side).normalize();
    assert!(!sees(&g, i, &CameraView::new(p, off, &camera(), 8.0)));
    // And at the longest focal length the view narrows further: 20 degrees off is out too.
    let slight = (toward + side * 20f64.to_radians().tan()).normalize();
    assert!(sees(&g, i, &CameraView::new(p, slight, &camera(), 8.0)));
    assert!(!sees(&g, i, &CameraView::new(p, slight, &camera(), 24.0)));
}

#[test]
fn an_element_beyond_range_is_not_seen() {
    let g = grid();
    assert!(!sees(&g, 30, &facing_view(&g, 30, 151.0)));
}

#[test]
fn bandwidth_factor_is_one_at_or_above_the_requirement_and_below_one_under_it() {
    assert_eq!(bandwidth_factor(1.0), 1.0);
    assert_eq!(bandwidth_factor(4.0), 1.0);
    for x in [0.01, 0.25, 0.5, 0.99] {
        assert!(bandwidth_factor(x) < 1.0, "g({x}) should be < 1");
    }
    assert_eq!(q_eff(0.8, 25.0, 25.0), 0.8);
    assert!(q_eff(0.8, 12.5, 25.0) < 0.8);
}

#[test]
fn q_final_is_the_mean_over_cooperating_uavs() {
    assert_eq!(q_final([0.6, 0.8]), 0.7);
    assert_eq!(q_final(std::iter::empty()), 0.0);
}

#[test]
fn q_fine_grows_with_focal_length_and_falls_with_distance() {
    let c = camera();
    assert!(q_fine(&c, 24.0, 20.0) > q_fine(&c, 8.0, 20.0));
    assert!(q_fine(&c, 8.0, 10.0) > q_fine(&c, 8.0, 20.0));
}

proptest! {
    #[test]
    fn every_quality_lies_in_unit_interval(focal in 0.1f64..100.0, distance in 0.0f64..1e4, cos in -1.5f64..1.5,
                                           band in -10.0f64..100.0, req in 0.0f64..50.0) {
        let c = camera();
        let qf = q_fine(&c, focal, distance);
        let qs = q_shot(&c, focal, distance, cos);
        let qe = q_eff(qs, band, req);
        for q in [qf, qs, qe] {
            prop_assert!((0.0..=1.0).contains(&q), "quality {} outside [0, 1]", q);
        }
        prop_assert!(qs <= qf + 1e-12);
    }

    #[test]
    fn a_preset_grid_sees_each_element_from_its_normal(seed in 0u64..1000) {
        let spec = Preset::Small.generate(seed);
        let g = SphereGrid::new(&spec.task_points[0]);
        for i in 0..g.len() {
            prop_assert!(sees(&g, i, &facing_view(&g, i, 15.0)));
        }
    }
}
