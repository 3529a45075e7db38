//! Adam (Kingma & Ba) with clipping of the global gradient norm, as `torch.nn.utils.clip_grad_norm_`
//! followed by `torch.optim.Adam` does it, for a stack of networks ([`crate::nn::MlpStack`]): each
//! variable holds its members along the first dimension, and each member's norm is clipped alone,
//! as if every agent had its own optimizer. Written here, not taken from candle-nn, because its
//! moments must go into checkpoints (candle-nn keeps them private) and because one fused pass
//! over each parameter's floats costs less than candle's ten tensor operations per parameter.

use std::collections::HashMap;

use candle_core::backprop::GradStore;
use candle_core::{Device, Tensor, Var};

use crate::error::{LearnError, Result};

/// Adam over a fixed list of variables.
#[derive(Debug)]
pub(crate) struct Adam {
    /// The parameters it steps.
    vars: Vec<Var>,
    /// Members along each variable's first dimension, clipped separately.
    members: usize,
    /// First moments, one per parameter.
    m: Vec<Vec<f32>>,
    /// Second moments, one per parameter.
    v: Vec<Vec<f32>>,
    /// Steps taken (for bias correction).
    t: u64,
    /// Learning rate.
    lr: f64,
    /// Clip the global gradient norm to this (None: no clipping).
    max_grad_norm: Option<f64>,
}

/// β₁, β₂ and ε as PyTorch defaults them.
const BETA1: f64 = 0.9;
const BETA2: f64 = 0.999;
const EPS: f64 = 1e-8;

impl Adam {
    /// An optimizer with zero moments over variables holding `members` networks each.
    pub(crate) fn new(vars: Vec<Var>, members: usize, lr: f64, max_grad_norm: Option<f64>) -> Self {
        let m = vars.iter().map(|v| vec![0.0; v.elem_count()]).collect::<Vec<_>>();
        Adam { v: m.clone(), m, vars, members: members.max(1), t: 0, lr, max_grad_norm }
    }

    /// One step from the gradients of a backward pass; variables without a gradient stay.
    /// Returns each member's gradient norm before clipping.
    pub(crate) fn step(&mut self, grads: &GradStore) -> Result<Vec<f64>> {
        let mut flat = Vec::with_capacity(self.vars.len());
        let mut sq = vec![0.0f64; self.members];
        for var in &self.vars {
            let g = match grads.get(var.as_tensor()) {
                Some(g) => g.flatten_all()?.to_vec1::<f32>()?,
                None => Vec::new(),
            };
            if !g.is_empty() {
                for (s, chunk) in sq.iter_mut().zip(g.chunks(g.len() / self.members)) {
                    *s += chunk.iter().map(|x| f64::from(*x) * f64::from(*x)).sum::<f64>();
                }
            }
            flat.push(g);
        }
        let norms: Vec<f64> = sq.iter().map(|s| s.sqrt()).collect();
        let clips: Vec<f64> = norms
            .iter()
            .map(|&norm| match self.max_grad_norm {
                Some(max) if norm > max => max / (norm + 1e-6),
                _ => 1.0,
            })
            .collect();
        self.t += 1;
        let t = i32::try_from(self.t).unwrap_or(i32::MAX);
        let step = self.lr / (1.0 - BETA1.powi(t));
        let v_scale = 1.0 / (1.0 - BETA2.powi(t)).sqrt();
        for (k, var) in self.vars.iter().enumerate() {
            let g = &flat[k];
            if g.is_empty() {
                continue;
            }
            let mut theta = var.as_tensor().flatten_all()?.to_vec1::<f32>()?;
            let (m, v) = (&mut self.m[k], &mut self.v[k]);
            let per_member = theta.len() / self.members;
            for i in 0..theta.len() {
                let gi = f64::from(g[i]) * clips[i / per_member];
                let mi = BETA1 * f64::from(m[i]) + (1.0 - BETA1) * gi;
                let vi = BETA2 * f64::from(v[i]) + (1.0 - BETA2) * gi * gi;
                m[i] = mi as f32;
                v[i] = vi as f32;
                theta[i] = (f64::from(theta[i]) - step * mi / (vi.sqrt() * v_scale + EPS)) as f32;
            }
            var.set(&Tensor::from_vec(theta, var.shape(), &Device::Cpu)?)?;
        }
        Ok(norms)
    }

    /// The moments and step count under `prefix`, for a checkpoint.
    pub(crate) fn named_tensors(&self, prefix: &str, out: &mut HashMap<String, Tensor>) -> Result<()> {
        for (k, (m, v)) in self.m.iter().zip(&self.v).enumerate() {
            out.insert(format!("{prefix}.m.{k}"), Tensor::from_slice(m, m.len(), &Device::Cpu)?);
            out.insert(format!("{prefix}.v.{k}"), Tensor::from_slice(v, v.len(), &Device::Cpu)?);
        }
        out.insert(format!("{prefix}.t"), Tensor::from_slice(&[self.t as i64], 1, &Device::Cpu)?);
        Ok(())
    }

    /// Restore the moments and step count written by [`Self::named_tensors`].
    pub(crate) fn load_named(&mut self, prefix: &str, tensors: &HashMap<String, Tensor>) -> Result<()> {
        let get = |key: String| {
            tensors
                .get(&key)
                .ok_or_else(|| LearnError::Mismatch { field: "checkpoint", reason: format!("tensor {key} is missing") })
        };
        for k in 0..self.m.len() {
            for (name, dst) in [("m", &mut self.m[k]), ("v", &mut self.v[k])] {
                let src = get(format!("{prefix}.{name}.{k}"))?.to_vec1::<f32>()?;
                if src.len() != dst.len() {
                    return Err(LearnError::Mismatch {
                        field: "checkpoint",
                        reason: format!("{prefix}.{name}.{k} has {} values, the network {}", src.len(), dst.len()),
                    });
                }
                *dst = src;
            }
        }
        let t = get(format!("{prefix}.t"))?.to_vec1::<i64>()?;
        self.t = t.first().copied().and_then(|t| u64::try_from(t).ok()).unwrap_or(0);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adam_follows_pytorch_on_a_quadratic() {
        // torch 2.15: x = tensor([1., -2.]); Adam([x], lr=0.1); 3 steps on loss = sum(x²)
        // gives x = [0.7015863060951233, -1.7006233930587769].
        let x = Var::from_tensor(&Tensor::new(&[1.0f32, -2.0], &Device::Cpu).unwrap()).unwrap();
        let mut opt = Adam::new(vec![x.clone()], 1, 0.1, None);
        for _ in 0..3 {
            let loss = x.as_tensor().sqr().unwrap().sum_all().unwrap();
            opt.step(&loss.backward().unwrap()).unwrap();
        }
        let got = x.as_tensor().to_vec1::<f32>().unwrap();
        assert!((got[0] - 0.701_586_3).abs() < 1e-6 && (got[1] + 1.700_623_4).abs() < 1e-6, "{got:?}");
    }

    #[test]
    fn clipping_scales_each_member_s_gradient_to_the_norm() {
        // Two members of two values; g = [1, 1] for member 0 (norm √2, clipped to 0.5) and
        // [0.1, 0.1] for member 1 (norm 0.141, kept). Adam's first step is ±lr whatever the
        // scale, so clipping shows in the moments: m = 0.1 g_clipped.
        let x = Var::from_tensor(&Tensor::new(&[[3.0f32, 4.0], [1.0, 1.0]], &Device::Cpu).unwrap()).unwrap();
        let mut opt = Adam::new(vec![x.clone()], 2, 0.01, Some(0.5));
        let scale = Tensor::new(&[[1.0f32, 1.0], [0.1, 0.1]], &Device::Cpu).unwrap();
        let loss = (x.as_tensor() * scale).unwrap().sum_all().unwrap();
        let norms = opt.step(&loss.backward().unwrap()).unwrap();
        assert!((norms[0] - 2f64.sqrt()).abs() < 1e-6 && (norms[1] - 0.02f64.sqrt()).abs() < 1e-6);
        let clipped = 0.5 / 2f64.sqrt();
        assert!((f64::from(opt.m[0][0]) - 0.1 * clipped).abs() < 1e-6, "{:?}", opt.m);
        assert!((f64::from(opt.m[0][2]) - 0.01).abs() < 1e-6, "{:?}", opt.m);
    }
}
