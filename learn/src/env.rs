//! The interface every learner trains on: N agents, each with an observation of the same width
//! and an action made of discrete heads and a bounded continuous part ([`ActionSpec`]).

/// The shape of one agent's action: discrete heads (one categorical choice each) followed by a
/// continuous part in [-1, 1]^continuous. As a vector it is the heads' one-hot (or relaxed
/// one-hot) blocks, then the continuous values.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ActionSpec {
    /// Number of choices of each discrete head.
    pub discrete: Vec<usize>,
    /// Width of the continuous part.
    pub continuous: usize,
}

impl ActionSpec {
    /// Length of the action vector.
    pub fn dim(&self) -> usize {
        self.discrete.iter().sum::<usize>() + self.continuous
    }

    /// `(offset, size)` of each discrete head in the vector.
    pub fn heads(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.discrete.iter().scan(0, |offset, &n| {
            let head = (*offset, n);
            *offset += n;
            Some(head)
        })
    }

    /// Offset of the continuous part.
    pub fn continuous_offset(&self) -> usize {
        self.discrete.iter().sum()
    }
}

/// How an episode step ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StepEnd {
    /// The task ended (no bootstrapping past this step).
    pub terminal: bool,
    /// The episode was cut by its horizon (bootstrapping continues: the state still had value).
    pub truncated: bool,
}

/// A cooperative multi-agent environment.
pub trait MultiAgentEnv {
    /// Number of agents.
    fn n_agents(&self) -> usize;
    /// Width of one agent's observation.
    fn obs_dim(&self) -> usize;
    /// Shape of one agent's action.
    fn action_spec(&self) -> ActionSpec;
    /// Start an episode from `seed`; writes the joint observation (agent-major) into `obs`.
    fn reset(&mut self, seed: u64, obs: &mut [f32]);
    /// Apply the joint action (agent-major, [`ActionSpec::dim`] each); writes the next joint
    /// observation and each agent's reward.
    fn step(&mut self, actions: &[f32], obs: &mut [f32], rewards: &mut [f32]) -> StepEnd;
    /// Metrics of the episode so far under stable names (e.g. `mission/completion_time`).
    fn episode_metrics(&self) -> Vec<(String, f64)> {
        Vec::new()
    }
    /// A demonstrator's joint action for the current state (agent-major, [`ActionSpec::dim`]
    /// each), if the environment has one: the inspection mission offers Greedy-Fine's.
    fn demonstration(&mut self) -> Option<Vec<f32>> {
        None
    }
}
