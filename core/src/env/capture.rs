//! Captures: what one image shows (F(p, d), eq 5), capture state (eq 7), Q_shot (eq 8), the
//! uplink it needs, and U0's record of the best screening of each element.

use super::*;

impl Environment {
    /// One image by UAV i: F(p, d) over every task point (eq 5), capture (eq 7), Q_shot (eq 8),
    /// and the uplink it will need: with screening on, a report (screened on board in
    /// [`Environment::finish_step`]) plus the fine upload if it shows the UAV's fine target.
    pub(super) fn capture(&mut self, i: usize) {
        let u = &self.uavs[i];
        let camera = &self.spec.uavs[i].camera;
        let focal = if u.fine_mode { camera.focal_max } else { camera.focal_min };
        let p = u.position;
        let to_aim = u.aim - p;
        let dir = if to_aim.norm() > 1e-9 { to_aim.normalize() } else { -Vec3::z() };
        let mut frame = std::mem::take(&mut self.frames[i]);
        frame.clear();
        let view = sphere::CameraView::new(p, dir, camera, focal);
        // Its speed at the shot, what blurs: the step's speed if it flies on at its full speed,
        // else only the gust's push (a move short of the limit brakes onto its point).
        let dt = self.spec.time_step;
        let speed = if self.cruising[i] { (p - self.current[i]).norm() / dt } else { self.pushed[i].norm() / dt };
        // The spheres that can hide anything this image shows (all of it lies within max_range).
        let mut near = std::mem::take(&mut self.near_occluders);
        if let Some(all) = &self.occluders {
            all.within(p, camera.max_range, &mut near);
        }
        let occluders = self.occluders.as_ref().map(|_| &near);
        let blur = camera.blur.as_ref();
        for (j, grid) in self.grids.iter().enumerate() {
            let start = self.offsets[j];
            sphere::project(grid, &view, |e| {
                let point = grid.point(e);
                if let Some(o) = occluders {
                    if o.blocked(p, point, j) {
                        return;
                    }
                }
                let to_cam = p - point;
                let dist = to_cam.norm();
                let unit = to_cam / dist;
                let view_local = grid.view_local(e, &unit);
                let mut quality = imaging::q_shot(camera, focal, dist, view_local.x);
                if let Some(blur) = blur {
                    quality *= imaging::motion_blur(blur, camera, focal, dist, speed);
                }
                frame.push(ElementInView {
                    task: j as u32,
                    element: e as u32,
                    quality,
                    view_local,
                    defect: self.elements[start + e].defect,
                });
            });
        }
        self.near_occluders = near;
        // Capture state (eq 7) and the coarse share of the quality reward (eq 20).
        for e in &frame {
            let j = e.task as usize;
            let gi = self.offsets[j] + e.element as usize;
            let el = &mut self.elements[gi];
            if !el.captured {
                el.captured = true;
                if el.class != ElementClass::Uninspected {
                    let bit = e.element as usize;
                    self.surveys[j].uncaptured[bit / 64] &= !(1 << (bit % 64));
                    self.captured_inspected += 1;
                    self.r_quality[i] += reward::quality(el.weight, e.quality);
                    self.touched.push(j);
                }
            }
        }
        // Uses up the coarse viewpoint it was taken from. In wind, only once nothing it covers is
        // left uncaptured: a shot a gust pushed off its point may miss an edge element, and is
        // retaken, up to SURVEY_SHOTS_MAX shots in all (an element it can never see, e.g. hidden
        // behind another object, must not hold the survey for ever). In calm air the first shot
        // on the point uses it up, as in the paper's world.
        let retake = self.wind.is_some();
        if let Assignment::Coarse(j) = self.uavs[i].assignment {
            let survey = &mut self.surveys[j];
            for (k, vp) in survey.viewpoints.iter().enumerate() {
                if !survey.used[k] && (vp - p).norm() <= crate::observation::ARRIVAL_TOLERANCE {
                    survey.shots[k] += 1;
                    if !retake
                        || survey.shots[k] >= SURVEY_SHOTS_MAX
                        || and_count(&survey.coverage[k], &survey.uncaptured) == 0
                    {
                        survey.used[k] = true;
                        self.touched.push(j);
                    }
                }
            }
        }
        if !self.options.screening {
            if !frame.is_empty() {
                self.demands[i] = self.spec.bandwidth.fine_required;
            }
            self.frames[i] = frame;
            return;
        }
        if frame.is_empty() {
            self.frames[i] = frame;
            return;
        }
        self.report_demand[i] = self.spec.bandwidth.report_required;
        self.demands[i] = self.spec.bandwidth.report_required;
        if let Assignment::Fine { task, slot } = self.uavs[i].assignment {
            let f = &self.fine[task as usize];
            if self.uavs[i].fine_mode {
                if let Some(e) = frame.iter().find(|e| e.task == f.task && e.element == f.element) {
                    let grid = &self.grids[f.task as usize];
                    let dir = (p - grid.point(f.element as usize)).normalize();
                    let on_viewpoint =
                        (self.slot_viewpoint(task, slot) - p).norm() <= crate::observation::ARRIVAL_TOLERANCE;
                    let view =
                        PendingView { task, slot, q_shot: e.quality, dir, view_local: e.view_local, on_viewpoint };
                    match self.spec.fine.hover_steps {
                        0 | 1 => {
                            self.pending[i] = Some(view);
                            self.demands[i] += self.spec.bandwidth.fine_required;
                        }
                        h => self.uavs[i].exposure = Some(Exposure { view, steps_left: h - 1 }),
                    }
                }
            }
        }
        self.frames[i] = frame;
    }

    /// One more step of UAV i's fine exposure: when it has held still long enough the image is
    /// taken and goes up this step, if the UAV still holds the view it was shot for (the task
    /// may have expired or been completed meanwhile). A grounded UAV's exposure is lost.
    pub(super) fn continue_exposure(&mut self, i: usize) {
        let Some(mut x) = self.uavs[i].exposure.take() else { return };
        if self.uavs[i].ledger.depleted() {
            return;
        }
        x.steps_left = x.steps_left.saturating_sub(1);
        if x.steps_left > 0 {
            self.uavs[i].exposure = Some(x);
            return;
        }
        let holds = matches!(self.uavs[i].assignment,
            Assignment::Fine { task, slot } if task == x.view.task && slot == x.view.slot);
        if holds {
            self.pending[i] = Some(x.view);
            self.demands[i] += self.spec.bandwidth.fine_required;
        }
    }

    /// Keeps the screening of the best-quality image of an element: U0's identification.
    pub(super) fn record_screening(&mut self, gi: usize, quality: f64, scores: &ClassScores) {
        let el = &mut self.elements[gi];
        if el.identified.is_none_or(|(q, _)| quality > q) {
            el.identified = Some((quality, *scores));
        }
        el.c_coarse = el.c_coarse.max(screening::c_coarse(scores));
    }

    /// The no-screening ablation: U0 gets the whole frame at Q_eff and screens it there.
    pub(super) fn receive_uploaded_frame(&mut self, i: usize, band: f64) {
        let factor = imaging::bandwidth_factor(band / self.spec.bandwidth.fine_required);
        let mut frame = std::mem::take(&mut self.frames[i]);
        for e in frame.iter_mut() {
            e.quality *= factor;
        }
        let mut scores = std::mem::take(&mut self.scores);
        let mut rng = ScreeningRng::new(self.screening_seed(i, ScreeningStage::AtU0));
        self.screener.screen(&frame, &mut rng, &mut scores);
        for (e, s) in frame.iter().zip(&scores) {
            let gi = self.offsets[e.task as usize] + e.element as usize;
            self.record_screening(gi, e.quality, s);
            let el = &mut self.elements[gi];
            el.delivered_quality = el.delivered_quality.max(e.quality);
            if el.class != ElementClass::Uninspected && screening::is_suspected(s, el.class, &self.spec.screening) {
                el.suspected = true;
            }
        }
        self.scores = scores;
        self.frames[i] = frame;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::GreedyFine;

    #[test]
    fn in_wind_a_viewpoint_that_cannot_capture_what_it_covers_is_given_up_after_its_retakes() {
        // Wind with no push, so only the doctored coverage below keeps a viewpoint open: it
        // claims every element of its sphere, which no single shot captures (the far side never
        // faces it). Without a cap its UAV would reshoot it until the battery or clock ran out.
        let mut spec = crate::Preset::Small.generate(3);
        spec.wind = Some(crate::mission::WindSpec { speed_20ft: 0.0, direction_deg: 0.0, position_lag: 0.0 });
        let horizon = spec.horizon;
        let mut env = Environment::new(spec, EnvOptions::default()).expect("valid preset");
        for bits in env.surveys[0].coverage[0].iter_mut() {
            *bits = u64::MAX;
        }
        let metrics = crate::eval::run_episode(&mut env, &mut GreedyFine, 3);
        assert!(env.surveys[0].shots[0] <= SURVEY_SHOTS_MAX, "shot {} times", env.surveys[0].shots[0]);
        assert!(env.surveys.iter().all(|s| s.done), "every survey ends");
        assert!(metrics.steps < horizon, "the episode ran to its horizon");
    }
}
