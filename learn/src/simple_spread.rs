//! PettingZoo/MPE2 `simple_spread_v3` with continuous actions, ported from mpe2 1.1.1
//! (`_mpe_utils/core.py`, `simple_env.py`, `simple_spread/simple_spread.py`): N agents (radius
//! 0.15, colliding, silent) and N landmarks in the plane; team reward −Σ_landmarks min_agent
//! distance, −1 per collision for the agent itself, mixed by `local_ratio`. Same operation order
//! as the Python code (position update before damping and force), so trajectories agree to
//! rounding (`tests/simple_spread_matches_mpe2.rs` checks 1e-5 against a committed fixture).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Simulation step (s).
const DT: f64 = 0.1;
/// Velocity damping per step.
const DAMPING: f64 = 0.25;
/// Contact stiffness.
const CONTACT_FORCE: f64 = 1e2;
/// Softness of contact.
const CONTACT_MARGIN: f64 = 1e-3;
/// Agent radius.
const AGENT_SIZE: f64 = 0.15;
/// Action scale ("sensitivity" in MPE).
const SENSITIVITY: f64 = 5.0;
/// Length of a continuous action: (no-op, left, right, down, up), each in [0, 1].
pub const ACTION_DIM: usize = 5;

type V2 = [f64; 2];

/// The environment's configuration.
#[derive(Clone, Copy, Debug)]
pub struct SpreadConfig {
    /// Agents (and landmarks).
    pub n: usize,
    /// Weight of the agent's own collision term (PettingZoo's `local_ratio`).
    pub local_ratio: f64,
    /// Steps before truncation.
    pub max_cycles: u32,
}

impl Default for SpreadConfig {
    fn default() -> Self {
        SpreadConfig { n: 3, local_ratio: 0.5, max_cycles: 25 }
    }
}

/// The world.
#[derive(Clone, Debug)]
pub struct SimpleSpread {
    /// Configuration.
    pub config: SpreadConfig,
    /// Agent positions.
    pub agent_pos: Vec<V2>,
    /// Agent velocities.
    pub agent_vel: Vec<V2>,
    /// Landmark positions.
    pub landmark_pos: Vec<V2>,
    /// Steps taken this episode.
    pub t: u32,
}

/// logaddexp(0, x) = ln(1 + e^x), computed as numpy does to avoid overflow.
fn softplus(x: f64) -> f64 {
    if x > 0.0 { x + (-x).exp().ln_1p() } else { x.exp().ln_1p() }
}

fn dist(a: V2, b: V2) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

impl SimpleSpread {
    /// A world in a given state (velocities zero, as after reset).
    pub fn from_state(config: SpreadConfig, agent_pos: Vec<V2>, landmark_pos: Vec<V2>) -> Self {
        let n = agent_pos.len();
        SimpleSpread { config, agent_pos, agent_vel: vec![[0.0; 2]; n], landmark_pos, t: 0 }
    }

    /// A random episode start: positions uniform in [-1, 1]², as `reset_world` draws them
    /// (from our generator, not numpy's, so seeds do not match Python's).
    pub fn reset(config: SpreadConfig, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut draw = |k: usize| (0..k).map(|_| [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)]).collect();
        let agents = draw(config.n);
        let landmarks = draw(config.n);
        SimpleSpread::from_state(config, agents, landmarks)
    }

    /// Observation length: vel, pos, landmarks, other agents, their (silent) communication.
    pub fn obs_dim(&self) -> usize {
        4 + 2 * self.config.n + 4 * (self.config.n - 1)
    }

    /// Writes agent `i`'s observation into `out`.
    pub fn observe(&self, i: usize, out: &mut Vec<f64>) {
        out.clear();
        let p = self.agent_pos[i];
        out.extend_from_slice(&self.agent_vel[i]);
        out.extend_from_slice(&p);
        for l in &self.landmark_pos {
            out.extend_from_slice(&[l[0] - p[0], l[1] - p[1]]);
        }
        for (j, o) in self.agent_pos.iter().enumerate() {
            if j != i {
                out.extend_from_slice(&[o[0] - p[0], o[1] - p[1]]);
            }
        }
        // Agents are silent: their communication state is zero.
        out.extend(std::iter::repeat_n(0.0, 2 * (self.config.n - 1)));
    }

    /// One step with one action per agent; returns each agent's reward and whether the episode
    /// is truncated (after `max_cycles` steps).
    pub fn step(&mut self, actions: &[[f64; ACTION_DIM]], rewards: &mut Vec<f64>) -> bool {
        let n = self.config.n;
        // Action force: MPE subtracts in the action's own precision (float32), then scales.
        let mut force: Vec<V2> = actions
            .iter()
            .map(|a| {
                let ux = f64::from(a[2] as f32 - a[1] as f32);
                let uy = f64::from(a[4] as f32 - a[3] as f32);
                [ux * SENSITIVITY, uy * SENSITIVITY]
            })
            .collect();
        // Soft contact between every pair of agents (landmarks do not collide).
        for a in 0..n {
            for b in a + 1..n {
                let delta = [self.agent_pos[a][0] - self.agent_pos[b][0], self.agent_pos[a][1] - self.agent_pos[b][1]];
                let d = (delta[0] * delta[0] + delta[1] * delta[1]).sqrt();
                let penetration = softplus(-(d - 2.0 * AGENT_SIZE) / CONTACT_MARGIN) * CONTACT_MARGIN;
                let f = [CONTACT_FORCE * delta[0] / d * penetration, CONTACT_FORCE * delta[1] / d * penetration];
                force[a] = [f[0] + force[a][0], f[1] + force[a][1]];
                force[b] = [-f[0] + force[b][0], -f[1] + force[b][1]];
            }
        }
        // Integration, in mpe2's order: move with the old velocity, damp, then accelerate (mass 1).
        for ((p, v), f) in self.agent_pos.iter_mut().zip(self.agent_vel.iter_mut()).zip(&force) {
            p[0] += v[0] * DT;
            p[1] += v[1] * DT;
            v[0] *= 1.0 - DAMPING;
            v[1] *= 1.0 - DAMPING;
            v[0] += f[0] * DT;
            v[1] += f[1] * DT;
        }
        let global: f64 = -self
            .landmark_pos
            .iter()
            .map(|l| self.agent_pos.iter().map(|a| dist(*a, *l)).fold(f64::INFINITY, f64::min))
            .sum::<f64>();
        rewards.clear();
        for i in 0..n {
            let collisions =
                (0..n).filter(|&j| j != i && dist(self.agent_pos[i], self.agent_pos[j]) < 2.0 * AGENT_SIZE).count();
            let local = -(collisions as f64);
            rewards.push(global * (1.0 - self.config.local_ratio) + local * self.config.local_ratio);
        }
        self.t += 1;
        self.t >= self.config.max_cycles
    }
}

/// A uniform-random action in [0, 1]^5, as `action_space.sample()` draws.
pub fn random_action(rng: &mut impl Rng) -> [f64; ACTION_DIM] {
    std::array::from_fn(|_| rng.random_range(0.0..1.0))
}

/// The scripted reference: agent i steers to landmark i with a proportional-derivative law on
/// its own observation (relative landmark position, velocity), clipped to the action bounds.
pub fn scripted_action(obs: &[f64], i: usize) -> [f64; ACTION_DIM] {
    let (vx, vy) = (obs[0], obs[1]);
    let (dx, dy) = (obs[4 + 2 * i], obs[5 + 2 * i]);
    let ux = (4.0 * dx - 1.5 * vx).clamp(-1.0, 1.0);
    let uy = (4.0 * dy - 1.5 * vy).clamp(-1.0, 1.0);
    [0.0, (-ux).max(0.0), ux.max(0.0), (-uy).max(0.0), uy.max(0.0)]
}

/// Mean team-sum return (all agents' rewards over the episode) of a policy over `episodes`
/// episodes from seeds `seed..`; `act(env, agent, obs, rng)` chooses each action.
pub fn mean_team_return(
    config: SpreadConfig,
    episodes: u32,
    seed: u64,
    mut act: impl FnMut(usize, &[f64], &mut ChaCha8Rng) -> [f64; ACTION_DIM],
) -> f64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xac7);
    let (mut total, mut rewards, mut obs) = (0.0, Vec::new(), Vec::new());
    for e in 0..episodes {
        let mut env = SimpleSpread::reset(config, seed + u64::from(e));
        loop {
            let actions: Vec<[f64; ACTION_DIM]> = (0..config.n)
                .map(|i| {
                    env.observe(i, &mut obs);
                    act(i, &obs, &mut rng)
                })
                .collect();
            let done = env.step(&actions, &mut rewards);
            total += rewards.iter().sum::<f64>();
            if done {
                break;
            }
        }
    }
    total / f64::from(episodes)
}

/// [`SimpleSpread`] as a learner sees it: one discrete head of 5 whose (relaxed) one-hot is the
/// continuous action in [0, 1]^5, as the original MADDPG feeds MPE.
#[derive(Debug)]
pub struct SpreadEnv {
    /// Configuration of every episode.
    pub config: SpreadConfig,
    /// The current episode.
    world: SimpleSpread,
    /// Scratch for one agent's observation.
    scratch: Vec<f64>,
    /// Scratch for rewards.
    rewards: Vec<f64>,
}

impl SpreadEnv {
    /// An environment of `config` (reset before use).
    pub fn new(config: SpreadConfig) -> Self {
        SpreadEnv { config, world: SimpleSpread::reset(config, 0), scratch: Vec::new(), rewards: Vec::new() }
    }

    fn write_obs(&mut self, obs: &mut [f32]) {
        let d = self.world.obs_dim();
        for i in 0..self.config.n {
            self.world.observe(i, &mut self.scratch);
            for (dst, src) in obs[i * d..(i + 1) * d].iter_mut().zip(&self.scratch) {
                *dst = *src as f32;
            }
        }
    }
}

impl crate::env::MultiAgentEnv for SpreadEnv {
    fn n_agents(&self) -> usize {
        self.config.n
    }

    fn obs_dim(&self) -> usize {
        self.world.obs_dim()
    }

    fn action_spec(&self) -> crate::env::ActionSpec {
        crate::env::ActionSpec { discrete: vec![ACTION_DIM], continuous: 0 }
    }

    fn reset(&mut self, seed: u64, obs: &mut [f32]) {
        self.world = SimpleSpread::reset(self.config, seed);
        self.write_obs(obs);
    }

    fn step(&mut self, actions: &[f32], obs: &mut [f32], rewards: &mut [f32]) -> crate::env::StepEnd {
        let joint: Vec<[f64; ACTION_DIM]> =
            actions.chunks_exact(ACTION_DIM).map(|a| std::array::from_fn(|k| f64::from(a[k]))).collect();
        let truncated = self.world.step(&joint, &mut self.rewards);
        for (dst, src) in rewards.iter_mut().zip(&self.rewards) {
            *dst = *src as f32;
        }
        self.write_obs(obs);
        crate::env::StepEnd { terminal: false, truncated }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn returns_match_the_issue_s_python_measurements_in_scale() {
        // Measured on mpe2 by the MADDPG issue, 100 episodes: uniform-random -77.9, a scripted
        // policy steering each agent to its own landmark -17.9. Our seeds differ from numpy's, so
        // only the scale can agree: random within ±8, scripted far better than random.
        let random = mean_team_return(SpreadConfig::default(), 100, 0, |_, _, rng| random_action(rng));
        let scripted = mean_team_return(SpreadConfig::default(), 100, 0, |i, obs, _| scripted_action(obs, i));
        eprintln!("team-sum return over 100 episodes: random {random:.1}, scripted {scripted:.1}");
        assert!((random - -77.9).abs() < 8.0, "random {random}");
        assert!(scripted > random + 40.0 && scripted < 0.0, "scripted {scripted}, random {random}");
    }
}
