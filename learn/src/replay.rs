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
    /// Rows pushed since the buffer was made (push `k` sits in row `k % capacity`).
    pushed: u64,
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
            pushed: 0,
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

    /// Rows pushed since the buffer was made; the newest `len()` of them are held.
    pub fn pushed(&self) -> u64 {
        self.pushed
    }

    /// Rows it holds at most.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Widths of one row's fields: joint observation, joint action, rewards.
    pub(crate) fn widths(&self) -> (usize, usize, usize) {
        (self.obs_width, self.act_width, self.n_agents)
    }

    /// Floats in one row: observation, action, rewards, next observation, done, demo.
    pub(crate) fn row_floats(&self) -> usize {
        2 * self.obs_width + self.act_width + self.n_agents + 2
    }

    /// Push `k`'s row in the order of [`Self::row_floats`], if the ring still holds it.
    pub(crate) fn row_of_push(&self, k: u64) -> Option<Vec<f32>> {
        if k >= self.pushed || self.pushed - k > self.len as u64 {
            return None;
        }
        let row = (k % self.capacity as u64) as usize;
        let mut out = Vec::with_capacity(self.row_floats());
        for (store, width) in [(&self.obs, self.obs_width), (&self.act, self.act_width), (&self.rew, self.n_agents)] {
            out.extend_from_slice(&store[row * width..(row + 1) * width]);
        }
        out.extend_from_slice(&self.next_obs[row * self.obs_width..(row + 1) * self.obs_width]);
        out.push(self.done[row]);
        out.push(self.demo[row]);
        Some(out)
    }

    /// Empty the buffer and size it to hold the newest rows of `pushed` pushes, each then
    /// written by [`Self::set_row_of_push`]: how a replay log restores it.
    pub(crate) fn prepare_restore(&mut self, pushed: u64) {
        let len = pushed.min(self.capacity as u64) as usize;
        let (ow, aw, n) = (self.obs_width, self.act_width, self.n_agents);
        self.obs = vec![0.0; len * ow];
        self.act = vec![0.0; len * aw];
        self.rew = vec![0.0; len * n];
        self.next_obs = vec![0.0; len * ow];
        self.done = vec![0.0; len];
        self.demo = vec![0.0; len];
        (self.len, self.pushed, self.next) = (len, pushed, (pushed % self.capacity as u64) as usize);
    }

    /// Write push `k`'s row (laid out as [`Self::row_of_push`] gives it) into its place.
    pub(crate) fn set_row_of_push(&mut self, k: u64, values: &[f32]) {
        debug_assert_eq!(values.len(), self.row_floats());
        let row = (k % self.capacity as u64) as usize;
        let mut at = 0;
        let (ow, aw, n) = (self.obs_width, self.act_width, self.n_agents);
        for (store, width) in [(&mut self.obs, ow), (&mut self.act, aw), (&mut self.rew, n), (&mut self.next_obs, ow)] {
            store[row * width..(row + 1) * width].copy_from_slice(&values[at..at + width]);
            at += width;
        }
        self.done[row] = values[at];
        self.demo[row] = values[at + 1];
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
        self.pushed += 1;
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
