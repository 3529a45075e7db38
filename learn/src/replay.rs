//! The replay buffer: a ring of joint transitions, sampled uniformly into tensors.

use candle_core::{Device, Tensor};
use rand::Rng;

use crate::error::Result;

/// Joint transitions `(o, a, r, o', done)` of all agents, agent-major within a row.
#[derive(Debug)]
pub struct ReplayBuffer {
    /// Rows it holds at most; the oldest is overwritten first.
    capacity: usize,
    /// Rows stored.
    len: usize,
    /// Row written next.
    next: usize,
    /// Joint observation width.
    obs_width: usize,
    /// Joint action width.
    act_width: usize,
    /// Agents (reward width).
    n_agents: usize,
    /// Observations, `capacity × obs_width`.
    obs: Vec<f32>,
    /// Actions, `capacity × act_width`.
    act: Vec<f32>,
    /// Rewards, `capacity × n_agents`.
    rew: Vec<f32>,
    /// Next observations, `capacity × obs_width`.
    next_obs: Vec<f32>,
    /// 1 where the transition ended the task.
    done: Vec<f32>,
    /// 1 where the action was a demonstrator's.
    demo: Vec<f32>,
}

/// A sampled batch, each field `[B, width]`.
#[derive(Debug)]
pub struct Batch {
    /// Joint observations.
    pub obs: Tensor,
    /// Joint actions.
    pub act: Tensor,
    /// Rewards, one column per agent.
    pub rew: Tensor,
    /// Joint next observations.
    pub next_obs: Tensor,
    /// 1 where terminal, `[B, 1]`.
    pub done: Tensor,
    /// 1 where the action was demonstrated, `[B, 1]`.
    pub demo: Tensor,
}

impl ReplayBuffer {
    /// An empty buffer; memory grows as rows arrive, up to `capacity`.
    pub fn new(capacity: usize, n_agents: usize, obs_dim: usize, act_dim: usize) -> Self {
        ReplayBuffer {
            capacity: capacity.max(1),
            len: 0,
            next: 0,
            obs_width: n_agents * obs_dim,
            act_width: n_agents * act_dim,
            n_agents,
            obs: Vec::new(),
            act: Vec::new(),
            rew: Vec::new(),
            next_obs: Vec::new(),
            done: Vec::new(),
            demo: Vec::new(),
        }
    }

    /// Rows stored.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True before the first push.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Store one joint transition; `demo` marks a demonstrator's action.
    pub fn push(&mut self, obs: &[f32], act: &[f32], rew: &[f32], next_obs: &[f32], done: bool, demo: bool) {
        let row = self.next;
        let fields: [(&mut Vec<f32>, &[f32], usize); 4] = [
            (&mut self.obs, obs, self.obs_width),
            (&mut self.act, act, self.act_width),
            (&mut self.rew, rew, self.n_agents),
            (&mut self.next_obs, next_obs, self.obs_width),
        ];
        for (store, value, width) in fields {
            debug_assert_eq!(value.len(), width);
            if row * width == store.len() {
                store.extend_from_slice(value);
            } else {
                store[row * width..(row + 1) * width].copy_from_slice(value);
            }
        }
        for (store, flag) in [(&mut self.done, done), (&mut self.demo, demo)] {
            if row == store.len() {
                store.push(f32::from(u8::from(flag)));
            } else {
                store[row] = f32::from(u8::from(flag));
            }
        }
        self.next = (row + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// `batch` rows drawn uniformly with replacement.
    pub fn sample(&self, batch: usize, rng: &mut impl Rng) -> Result<Batch> {
        let rows: Vec<usize> = (0..batch).map(|_| rng.random_range(0..self.len)).collect();
        let gather = |store: &[f32], width: usize| -> Result<Tensor> {
            let mut out = Vec::with_capacity(batch * width);
            for &r in &rows {
                out.extend_from_slice(&store[r * width..(r + 1) * width]);
            }
            Ok(Tensor::from_vec(out, (batch, width), &Device::Cpu)?)
        };
        Ok(Batch {
            obs: gather(&self.obs, self.obs_width)?,
            act: gather(&self.act, self.act_width)?,
            rew: gather(&self.rew, self.n_agents)?,
            next_obs: gather(&self.next_obs, self.obs_width)?,
            done: gather(&self.done, 1)?,
            demo: gather(&self.demo, 1)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_ring_overwrites_the_oldest_row_and_samples_whole_rows() {
        let mut buf = ReplayBuffer::new(3, 2, 1, 1);
        for k in 0..5 {
            let x = k as f32;
            buf.push(&[x, x], &[x, x], &[x, -x], &[x + 0.5, x + 0.5], k == 4, k == 3);
        }
        assert_eq!(buf.len(), 3);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let b = buf.sample(64, &mut rng).unwrap();
        let obs = b.obs.to_vec2::<f32>().unwrap();
        let rew = b.rew.to_vec2::<f32>().unwrap();
        let next = b.next_obs.to_vec2::<f32>().unwrap();
        let done = b.done.to_vec2::<f32>().unwrap();
        let demo = b.demo.to_vec2::<f32>().unwrap();
        let mut seen = std::collections::BTreeSet::new();
        for i in 0..64 {
            let x = obs[i][0];
            seen.insert(x as i32);
            assert_eq!(rew[i], vec![x, -x]);
            assert_eq!(next[i][1], x + 0.5);
            assert_eq!(done[i][0], if x == 4.0 { 1.0 } else { 0.0 });
            assert_eq!(demo[i][0], if x == 3.0 { 1.0 } else { 0.0 });
        }
        assert_eq!(seen.into_iter().collect::<Vec<_>>(), vec![2, 3, 4], "rows 0 and 1 were overwritten");
    }
}
