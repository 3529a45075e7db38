//! What U0 reports of an episode: element, fine-task and UAV rows for its store and the REST
//! API, and the episode metrics (section 5).

use super::*;

/// One element as U0 reports it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ElementReport {
    /// Task point index.
    pub task: u32,
    /// Element index in its grid.
    pub element: u32,
    /// Key, normal or uninspected.
    pub class: ElementClass,
    /// Current importance weight ω (raised by the closed loop for suspects).
    pub weight: f64,
    /// Capture state c_{d,b} (eq 7).
    pub captured: bool,
    /// Highest c_coarse screened so far (eq 10).
    pub c_coarse: f64,
    /// Quality U0 holds for it (Q_final of eq 12 for fine-imaged elements).
    pub q_final: f64,
    /// Flagged as a suspected defect.
    pub suspected: bool,
}

/// One fine task as U0 reports it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FineTaskReport {
    /// Id, its index in creation order.
    pub id: u32,
    /// Task point index.
    pub task: u32,
    /// Element index.
    pub element: u32,
    /// Queue priority.
    pub priority: f64,
    /// Queued, active, done or expired.
    pub status: FineStatus,
    /// Step by which it must be done.
    pub deadline: u32,
    /// Accepted views so far.
    pub views_done: u32,
    /// The UAV whose on-board screening raised it.
    pub detector: u32,
    /// U_coop: the UAVs that worked on it.
    pub cooperators: Vec<u32>,
    /// The views U0 accepted, in order.
    pub views: Vec<AcceptedView>,
    /// The UAV that offered its open views to neighbours in range (a_coop = 1), while the offer stands.
    pub offered_by: Option<u32>,
}

/// One UAV as U0 reports it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct UavReport {
    /// Position.
    pub position: Vec3,
    /// Remaining energy.
    pub energy: f64,
    /// What it is working on.
    pub assignment: AssignmentKind,
}

/// One image a UAV took: where from, what at and at which resolution; the flown route's camera
/// actions, for flight-plan export.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ShotReport {
    /// The UAV (0-based).
    pub uav: u32,
    /// The step it was taken in (the detections' step).
    pub step: u32,
    /// Where the UAV was, local metres.
    pub position: Vec3,
    /// The point its gimbal aimed at, local metres.
    pub aim: Vec3,
    /// Taken at the fine focal length (f_max) rather than the coarse one.
    pub fine: bool,
    /// Surface elements in view (eq 5).
    pub elements: u32,
}

impl Environment {
    /// Every element's state, for U0's store and the REST API, task point by task point.
    pub fn element_reports(&self) -> impl Iterator<Item = ElementReport> + '_ {
        self.offsets.iter().enumerate().flat_map(move |(j, &start)| {
            (0..self.grids[j].len()).map(move |e| {
                let el = &self.elements[start + e];
                ElementReport {
                    task: j as u32,
                    element: e as u32,
                    class: el.class,
                    weight: el.weight,
                    captured: el.captured,
                    c_coarse: el.c_coarse,
                    q_final: el.delivered_quality,
                    suspected: el.suspected,
                }
            })
        })
    }

    /// Every fine task (U0's queue and its history), in creation order.
    pub fn fine_task_reports(&self) -> impl Iterator<Item = FineTaskReport> + '_ {
        self.fine.iter().enumerate().map(|(id, f)| FineTaskReport {
            id: id as u32,
            task: f.task,
            element: f.element,
            priority: f.priority,
            status: f.status,
            deadline: f.deadline,
            views_done: f.views.len() as u32,
            detector: f.detector as u32,
            cooperators: f.coop.iter().map(|&(u, _)| u as u32).collect(),
            views: f.accepted.clone(),
            offered_by: f.offered_by.filter(|_| f.help_requested).map(|u| u as u32),
        })
    }

    /// The images taken in the step last begun, in UAV order (empty once the episode is done).
    pub fn step_shots(&self) -> &[ShotReport] {
        &self.step_shots
    }

    /// Each UAV's position, energy and assignment.
    pub fn uav_reports(&self) -> impl Iterator<Item = UavReport> + '_ {
        self.uavs.iter().map(|u| UavReport {
            position: u.position,
            energy: u.ledger.remaining,
            assignment: u.assignment.kind(),
        })
    }

    /// The fine work this episode has raised so far: each fine task's element and views.
    pub fn fine_work(&self) -> Vec<crate::plan::FineWork> {
        self.fine
            .iter()
            .map(|f| crate::plan::FineWork { task: f.task, element: f.element, views: f.slots.len() as u32 })
            .collect()
    }

    /// A lower bound on this mission's completion time for any policy facing the fine tasks this
    /// episode raised ([`crate::plan::bound`]).
    pub fn lower_bound(&self) -> crate::plan::LowerBound {
        crate::plan::lower_bound(&self.spec, &self.fine_work())
    }

    /// Whether the mission is complete: nothing was left undone, every inspected element
    /// captured and every suspect's views accepted at Q_th. An expired fine task ends the mission
    /// as a failure.
    pub(crate) fn completed(&self) -> bool {
        self.completion_step.is_some()
            && !self.fine.iter().any(|f| f.status == FineStatus::Expired)
            && self.elements.iter().all(|el| el.class == ElementClass::Uninspected || el.captured)
    }

    /// The metrics of the episode so far (final once [`Environment::done`]).
    pub fn metrics(&self) -> EpisodeMetrics {
        let n = self.uavs.len() as f64;
        let mut accuracy = [None; DefectClass::COUNT];
        let mut hits = [0u32; DefectClass::COUNT];
        let mut totals = [0u32; DefectClass::COUNT];
        let mut quality_sum = 0.0;
        let mut defective = 0u32;
        let mut false_alarms = 0;
        let (mut key, mut key_captured, mut inspected, mut inspected_captured) = (0u32, 0u32, 0u32, 0u32);
        for el in &self.elements {
            if el.class == ElementClass::Uninspected {
                continue;
            }
            inspected += 1;
            inspected_captured += u32::from(el.captured);
            if el.class == ElementClass::Key {
                key += 1;
                key_captured += u32::from(el.captured);
            }
            match el.defect {
                Some(d) => {
                    defective += 1;
                    quality_sum += el.delivered_quality;
                    totals[d.class.index()] += 1;
                    let correct = el.identified.is_some_and(|(_, s)| {
                        screening::is_suspected(&s, el.class, &self.spec.screening)
                            && screening::top_class(&s) == d.class
                    });
                    hits[d.class.index()] += u32::from(correct);
                }
                None => false_alarms += u32::from(el.suspected),
            }
        }
        for k in 0..DefectClass::COUNT {
            if totals[k] > 0 {
                accuracy[k] = Some(f64::from(hits[k]) / f64::from(totals[k]));
            }
        }
        let ratio = |a: u32, b: u32| if b == 0 { 1.0 } else { f64::from(a) / f64::from(b) };
        let fine_expired = self.fine.iter().filter(|f| f.status == FineStatus::Expired).count() as u32;
        let completed = self.completed();
        // While it runs, the time so far; at the end, the horizon for a mission not completed.
        let steps = match self.completion_step {
            Some(s) if completed => s,
            _ if self.done() => self.spec.horizon,
            _ => self.step,
        };
        EpisodeMetrics {
            completed,
            completion_time: f64::from(steps) * self.spec.time_step,
            total_bandwidth: self.total_bandwidth,
            avg_movement_distance: self.uavs.iter().map(|u| u.distance).sum::<f64>() / n,
            image_quality: if defective == 0 { 0.0 } else { quality_sum / f64::from(defective) },
            detection_accuracy: accuracy,
            energy_used: self.uavs.iter().map(|u| u.ledger.used()).sum(),
            key_coverage: ratio(key_captured, key),
            coverage: ratio(inspected_captured, inspected),
            fine_tasks: self.fine.len() as u32,
            fine_completed: self.fine.iter().filter(|f| f.status == FineStatus::Done).count() as u32,
            fine_expired,
            fine_retakes: self.fine.iter().flat_map(|f| &f.slots).map(|s| s.attempts).sum(),
            false_alarms,
            shots: self.shots,
            separation_interventions: self.interventions,
            episode_return: self.uavs.iter().map(|u| u.reward_sum).sum::<f64>() / n,
            steps: self.step,
            lower_bound: self.lower_bound().time(&self.spec),
        }
    }
}
