//! Snapshots: the whole dynamic state of an episode between steps, so a restarted U0 resumes a
//! mission where it was.

use super::*;

/// The dynamic state of an episode between two steps (see [`Environment::snapshot`]).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EnvSnapshot {
    /// The episode seed; a snapshot restores only into the episode it came from.
    seed: u64,
    /// Steps taken when it was taken.
    step: u32,
    /// The step at which every task point was served, if one was.
    completion_step: Option<u32>,
    /// Each UAV's position, energy ledger and assignment.
    uavs: Vec<UavState>,
    /// Every element's state, flattened in task order.
    elements: Vec<ElementState>,
    /// Each task point's survey progress.
    surveys: Vec<CoarseSurvey>,
    /// Every fine task created so far.
    fine: Vec<FineTask>,
    /// U0's queue of waiting fine tasks.
    queue: FineQueue,
    /// Inspected elements some image has captured.
    captured_inspected: usize,
    /// Bandwidth used so far, summed over steps (MB).
    total_bandwidth: f64,
    /// The uplink's share used in the last step.
    last_utilisation: f64,
    /// UAVs that uploaded in the last step.
    uploaders_last_step: usize,
    /// Images taken so far.
    shots: u32,
    /// Moves the separation rule changed so far.
    interventions: u32,
    /// The auction must run again before the next allocation.
    #[serde(default)]
    replan: bool,
}

impl EnvSnapshot {
    /// The step the snapshot was taken after.
    pub fn step(&self) -> u32 {
        self.step
    }
}

/// A snapshot that does not belong to the mission it is restored with.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RestoreError {
    /// The mission itself is invalid.
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// Different numbers of UAVs, elements or viewpoints.
    #[error("the snapshot does not match the mission (different fleet, grid or viewpoints)")]
    Mismatch,
}

impl Environment {
    /// Everything that changes during an episode, taken between steps: with the mission and
    /// options it rebuilds this exact environment ([`Environment::restore`]). The server stores it
    /// so that a restarted U0 resumes a mission where it was.
    pub fn snapshot(&self) -> Result<EnvSnapshot, StepError> {
        if self.awaiting_screening {
            return Err(StepError::OutOfOrder("snapshot taken in the middle of a step"));
        }
        Ok(EnvSnapshot {
            seed: self.seed,
            step: self.step,
            completion_step: self.completion_step,
            uavs: self.uavs.clone(),
            elements: self.elements.clone(),
            surveys: self.surveys.clone(),
            fine: self.fine.clone(),
            queue: self.queue.clone(),
            captured_inspected: self.captured_inspected,
            total_bandwidth: self.total_bandwidth,
            last_utilisation: self.last_utilisation,
            uploaders_last_step: self.uploaders_last_step,
            shots: self.shots,
            interventions: self.interventions,
            replan: self.replan,
        })
    }

    /// Rebuilds an environment from its mission, options and a [`Environment::snapshot`].
    pub fn restore(spec: MissionSpec, options: EnvOptions, snapshot: EnvSnapshot) -> Result<Self, RestoreError> {
        let mut env = Environment::new(spec, options)?;
        let fits = snapshot.uavs.len() == env.uavs.len()
            && snapshot.elements.len() == env.elements.len()
            && snapshot.surveys.len() == env.surveys.len()
            && snapshot
                .surveys
                .iter()
                .zip(&env.surveys)
                .all(|(a, b)| a.used.len() == b.used.len() && a.uncaptured.len() == b.uncaptured.len());
        if !fits {
            return Err(RestoreError::Mismatch);
        }
        // The snapshot holds the routes the planner made; planning again would only be overwritten.
        env.constructing = true;
        env.reset(snapshot.seed);
        env.constructing = false;
        for (mine, theirs) in env.surveys.iter_mut().zip(snapshot.surveys) {
            mine.used = theirs.used;
            // A snapshot from before shots were counted holds none: count from zero.
            if theirs.shots.len() == mine.shots.len() {
                mine.shots = theirs.shots;
            }
            mine.uncaptured = theirs.uncaptured;
            mine.holder = theirs.holder;
            mine.done = theirs.done;
        }
        env.step = snapshot.step;
        env.completion_step = snapshot.completion_step;
        env.uavs = snapshot.uavs;
        env.elements = snapshot.elements;
        env.fine = snapshot.fine;
        env.queue = snapshot.queue;
        env.captured_inspected = snapshot.captured_inspected;
        env.total_bandwidth = snapshot.total_bandwidth;
        env.last_utilisation = snapshot.last_utilisation;
        env.uploaders_last_step = snapshot.uploaders_last_step;
        env.shots = snapshot.shots;
        env.interventions = snapshot.interventions;
        env.replan = snapshot.replan;
        env.refresh_targets();
        env.observe();
        Ok(env)
    }
}
