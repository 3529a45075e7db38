//! Coarse surveys: each task point's viewpoints (a Fibonacci lattice at the coarse standoff, or,
//! in the no-screening ablation, one head-on fine shot per element) and when a survey is done.

use super::*;

/// Unit vectors spread evenly over the sphere (Fibonacci lattice).
fn fibonacci_directions(n: usize) -> impl Iterator<Item = Vec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n).map(move |k| {
        let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
        let rho = (1.0 - z * z).sqrt();
        let a = golden * k as f64;
        Vec3::new(rho * a.cos(), rho * a.sin(), z)
    })
}

impl Environment {
    /// Element classes and coarse viewpoints: fixed for the mission.
    pub(super) fn build_static(&mut self) {
        self.offsets.clear();
        self.surveys.clear();
        let mut offset = 0;
        for j in 0..self.spec.task_points.len() {
            self.offsets.push(offset);
            let grid = &self.grids[j];
            offset += grid.len();
            let (viewpoints, aims, coverage) = self.survey_viewpoints(j);
            self.surveys.push(CoarseSurvey {
                used: vec![false; viewpoints.len()],
                shots: vec![0; viewpoints.len()],
                viewpoints,
                aims,
                coverage,
                uncaptured: vec![0; words(grid.len())],
                holder: None,
                done: false,
                mean_weight: 0.0,
            });
        }
        if self.options.service == FineService::Planner {
            self.cost_surveys();
        }
    }

    /// Survey viewpoints of task point `j`, with their aim points and what each would capture.
    /// With screening, a few wide shots at the shortest focal length from where the whole
    /// sphere fits the view. Without (the ablation), one resolution for everything: a head-on
    /// shot of every inspected element at the longest focal length from the fine distance.
    #[allow(clippy::type_complexity)]
    pub(super) fn survey_viewpoints(&self, j: usize) -> (Vec<Vec3>, Vec<Vec3>, Vec<Vec<u64>>) {
        let t = &self.spec.task_points[j];
        let grid = &self.grids[j];
        let camera = &self.spec.uavs[0].camera;
        let mut viewpoints = Vec::new();
        let mut aims = Vec::new();
        let mut coverage = Vec::new();
        let mut add = |p: Vec3, aim: Vec3, focal: f64| {
            let dir = (aim - p).normalize();
            let mut bits = vec![0u64; words(grid.len())];
            let view = sphere::CameraView::new(p, dir, camera, focal);
            sphere::project(grid, &view, |e| bits[e / 64] |= 1 << (e % 64));
            viewpoints.push(p);
            aims.push(aim);
            coverage.push(bits);
        };
        if self.options.screening {
            let half = sphere::half_fov(camera, camera.focal_min);
            let standoff = (t.radius / half.sin() * COARSE_MARGIN).max(t.radius + self.spec.min_separation);
            for dir in fibonacci_directions(COARSE_VIEWPOINTS) {
                add(self.clamp_to_space(t.center + dir * standoff), t.center, camera.focal_min);
            }
        } else {
            let q_target = (self.spec.fine.quality_threshold + FINE_QUALITY_MARGIN).min(1.0);
            let distance =
                imaging::distance_for_quality(camera, camera.focal_max, q_target).max(self.spec.min_separation);
            let skip: std::collections::BTreeSet<[u32; 2]> = t.uninspected.iter().copied().collect();
            for e in 0..grid.len() {
                let id = grid.id(e);
                if skip.contains(&[id.band, id.sector]) {
                    continue;
                }
                let point = grid.point(e);
                add(self.clamp_to_space(point + grid.normals[e] * distance), point, camera.focal_max);
            }
        }
        (viewpoints, aims, coverage)
    }

    pub(super) fn clamp_to_space(&self, p: Vec3) -> Vec3 {
        let s = &self.spec.space.size;
        Vec3::new(p.x.clamp(0.0, s.x), p.y.clamp(0.0, s.y), p.z.clamp(0.0, s.z))
    }

    /// A survey is done when no unused viewpoint would capture anything new.
    pub(super) fn update_survey_done(&mut self, j: usize) {
        let s = &mut self.surveys[j];
        if s.done {
            return;
        }
        let open = (0..s.viewpoints.len()).any(|k| !s.used[k] && and_count(&s.coverage[k], &s.uncaptured) > 0);
        if !open {
            s.done = true;
        }
    }

    pub(super) fn release_finished_surveys(&mut self) {
        for u in self.uavs.iter_mut() {
            if let Assignment::Coarse(j) = u.assignment {
                if self.surveys[j].done {
                    self.surveys[j].holder = None;
                    u.assignment = Assignment::Idle;
                }
            }
            if let Some(j) = u.suspended_coarse {
                if self.surveys[j].done {
                    self.surveys[j].holder = None;
                    u.suspended_coarse = None;
                }
            }
        }
    }
}
