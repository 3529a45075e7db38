//! Multi-layer perceptrons: trained through candle's autodiff ([`MlpStack`]), executed on board by a
//! plain forward pass over a copy of the weights ([`MlpSnapshot`]), which costs microseconds for
//! one observation where a tensor graph costs tens of them.

use std::collections::HashMap;

use candle_core::{DType, Device, Tensor, Var};
use rand::Rng;

use crate::error::{LearnError, Result};

/// One fully connected layer of every member: `y_k = x_k W_kᵀ + b_k`, `W` stored
/// `[members, out, in]` (each member as PyTorch stores an `nn.Linear`).
#[derive(Debug)]
struct Layer {
    /// Weights `[members, out, in]`.
    weight: Var,
    /// Biases `[members, 1, out]`.
    bias: Var,
}

/// `members` ReLU MLPs of the same widths (one per agent), evaluated together as batched matrix
/// products: one tensor operation serves every agent, where separate networks would cost one
/// each (tensor operations, not arithmetic, bound small networks on the CPU).
#[derive(Debug)]
pub(crate) struct MlpStack {
    /// Networks in the stack.
    members: usize,
    /// Layer widths, input first.
    sizes: Vec<usize>,
    /// The layers.
    layers: Vec<Layer>,
}

impl MlpStack {
    /// `members` networks of the given widths (input first), each initialised as PyTorch's
    /// `nn.Linear`: weights and biases uniform in ±1/√fan_in, member by member from `rng`.
    pub(crate) fn new(members: usize, sizes: &[usize], rng: &mut impl Rng) -> Result<Self> {
        let mut draws: Vec<(Vec<f32>, Vec<f32>)> = vec![(Vec::new(), Vec::new()); sizes.len() - 1];
        for _ in 0..members {
            for (k, w) in sizes.windows(2).enumerate() {
                let (fan_in, fan_out) = (w[0], w[1]);
                let bound = 1.0 / (fan_in as f32).sqrt();
                draws[k].0.extend((0..fan_out * fan_in).map(|_| rng.random_range(-bound..bound)));
                draws[k].1.extend((0..fan_out).map(|_| rng.random_range(-bound..bound)));
            }
        }
        let layers = draws
            .into_iter()
            .zip(sizes.windows(2))
            .map(|((w, b), s)| {
                Ok(Layer {
                    weight: Var::from_tensor(&Tensor::from_vec(w, (members, s[1], s[0]), &Device::Cpu)?)?,
                    bias: Var::from_tensor(&Tensor::from_vec(b, (members, 1, s[1]), &Device::Cpu)?)?,
                })
            })
            .collect::<Result<_>>()?;
        Ok(MlpStack { members, sizes: sizes.to_vec(), layers })
    }

    /// Forward pass: `[members, B, in]` → `[members, B, out]`, member k on slice k.
    pub(crate) fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.forward_with(x, false)
    }

    /// Forward pass with the parameters held constant: gradients reach `x` only (a critic
    /// judging an actor's action, whose own weights that backward pass must not touch; a target
    /// network).
    pub(crate) fn forward_frozen(&self, x: &Tensor) -> Result<Tensor> {
        self.forward_with(x, true)
    }

    /// The bias enters as `1 · b`, a matrix product with a column of ones, rather than a
    /// broadcast addition: candle's backward pass turns a broadcast into a strided reduction
    /// over the batch, several times slower than the product's.
    /// Held constant, the bias is broadcast (no reduction follows).
    fn forward_with(&self, x: &Tensor, frozen: bool) -> Result<Tensor> {
        let ones = self.ones(x.dim(0)?, x.dim(1)?, frozen)?;
        let first = self.affine(0, &x.matmul(&self.weight(0, frozen)?.transpose(1, 2)?)?, ones.as_ref())?;
        self.forward_after_first(first, ones.as_ref(), frozen)
    }

    /// The column of ones a trainable bias is multiplied by (none when `frozen`).
    fn ones(&self, members: usize, batch: usize, frozen: bool) -> Result<Option<Tensor>> {
        Ok(if frozen { None } else { Some(Tensor::ones((members, batch, 1), DType::F32, &Device::Cpu)?) })
    }

    /// Layer `k`'s weights, detached when `frozen`.
    fn weight(&self, k: usize, frozen: bool) -> Result<Tensor> {
        let w = self.layers[k].weight.as_tensor();
        Ok(if frozen { w.detach() } else { w.clone() })
    }

    /// `wx + b_k` for `wx` of shape `[members, B, out_k]`: `wx + ones · b_k` when trainable
    /// (see [`Self::forward_with`] for why), a broadcast of the detached bias when `ones` is None.
    fn affine(&self, k: usize, wx: &Tensor, ones: Option<&Tensor>) -> Result<Tensor> {
        let b = self.layers[k].bias.as_tensor();
        Ok(match ones {
            Some(ones) => (wx + ones.matmul(b)?)?,
            None => wx.broadcast_add(&b.detach())?,
        })
    }

    /// The layers after the first, from the first layer's output before its activation.
    fn forward_after_first(&self, first: Tensor, ones: Option<&Tensor>, frozen: bool) -> Result<Tensor> {
        let mut h = first;
        for k in 1..self.layers.len() {
            h = h.relu()?;
            h = self.affine(k, &h.matmul(&self.weight(k, frozen)?.transpose(1, 2)?)?, ones)?;
        }
        Ok(h)
    }

    /// The first layer of every member on one input `[B, in]` that they all see (MADDPG's
    /// critics on the joint state and action), before its activation: `[members, B, out]`. One
    /// product `[B, in] × [in, members · out]` where a batched product would run one per member.
    pub(crate) fn first_layer_shared(&self, x: &Tensor, frozen: bool) -> Result<Tensor> {
        self.affine(0, &self.shared_product(x, frozen)?, self.ones(self.members, x.dim(0)?, frozen)?.as_ref())
    }

    /// `x W_kᵀ` of the first layer for every member k at once, `[members, B, out]`.
    fn shared_product(&self, x: &Tensor, frozen: bool) -> Result<Tensor> {
        let (members, out, input) = (self.members, self.sizes[1], self.sizes[0]);
        let w = self.weight(0, frozen)?.reshape((members * out, input))?;
        Ok(x.matmul(&w.t()?)?.reshape((x.dim(0)?, members, out))?.transpose(0, 1)?.contiguous()?)
    }

    /// [`Self::forward`] (or, `frozen`, [`Self::forward_frozen`]) of one input `[B, in]` that
    /// every member sees: `[members, B, out]`.
    pub(crate) fn forward_shared(&self, x: &Tensor, frozen: bool) -> Result<Tensor> {
        let ones = self.ones(self.members, x.dim(0)?, frozen)?;
        let first = self.affine(0, &self.shared_product(x, frozen)?, ones.as_ref())?;
        self.forward_after_first(first, ones.as_ref(), frozen)
    }

    /// The rest of a forward pass from a first-layer output computed elsewhere (a shared first
    /// layer with a per-member correction), held constant when `frozen`.
    pub(crate) fn forward_from_first(&self, first: Tensor, frozen: bool) -> Result<Tensor> {
        let ones = self.ones(first.dim(0)?, first.dim(1)?, frozen)?;
        self.forward_after_first(first, ones.as_ref(), frozen)
    }

    /// Member k's first-layer weights on inputs `offset(k) .. offset(k) + width`, stacked:
    /// `[members, out, width]`, detached when `frozen`.
    pub(crate) fn first_layer_columns(
        &self,
        offset: impl Fn(usize) -> usize,
        width: usize,
        frozen: bool,
    ) -> Result<Tensor> {
        let w = self.weight(0, frozen)?;
        let cols = (0..self.members)
            .map(|k| w.get(k)?.narrow(1, offset(k), width))
            .collect::<candle_core::Result<Vec<_>>>()?;
        Ok(Tensor::stack(&cols, 0)?)
    }

    /// Sets the output layer's weights and biases to zero: every member outputs 0 whatever its
    /// input, while its gradient still reaches the output layer (a residual starts as no change,
    /// [`crate::residual`]).
    pub(crate) fn zero_output_layer(&self) -> Result<()> {
        if let Some(l) = self.layers.last() {
            l.weight.set(&l.weight.as_tensor().zeros_like()?)?;
            l.bias.set(&l.bias.as_tensor().zeros_like()?)?;
        }
        Ok(())
    }

    /// The trainable variables, in a fixed order (weight, bias per layer), each with the
    /// members along its first dimension.
    pub(crate) fn vars(&self) -> Vec<Var> {
        self.layers.iter().flat_map(|l| [l.weight.clone(), l.bias.clone()]).collect()
    }

    /// A stack with the same widths and a copy of these weights (the target networks).
    pub(crate) fn duplicate(&self) -> Result<Self> {
        let layers = self
            .layers
            .iter()
            .map(|l| {
                Ok(Layer {
                    weight: Var::from_tensor(&l.weight.as_tensor().copy()?)?,
                    bias: Var::from_tensor(&l.bias.as_tensor().copy()?)?,
                })
            })
            .collect::<Result<_>>()?;
        Ok(MlpStack { members: self.members, sizes: self.sizes.clone(), layers })
    }

    /// Polyak averaging toward `source`: θ ← (1 − τ) θ + τ θ_source (the soft target update).
    pub(crate) fn soft_update(&self, source: &MlpStack, tau: f64) -> Result<()> {
        for (dst, src) in self.vars().iter().zip(source.vars()) {
            let mixed = ((dst.as_tensor() * (1.0 - tau))? + (src.as_tensor() * tau)?)?;
            dst.set(&mixed)?;
        }
        Ok(())
    }

    /// The parameters under `prefix` (`{prefix}.{k}.weight`, `{prefix}.{k}.bias`), for a checkpoint.
    pub(crate) fn named_tensors(&self, prefix: &str, out: &mut HashMap<String, Tensor>) {
        for (k, l) in self.layers.iter().enumerate() {
            out.insert(format!("{prefix}.{k}.weight"), l.weight.as_tensor().clone());
            out.insert(format!("{prefix}.{k}.bias"), l.bias.as_tensor().clone());
        }
    }

    /// Overwrite the parameters from a checkpoint's tensors, checking every name and shape.
    pub(crate) fn load_named(&self, prefix: &str, tensors: &HashMap<String, Tensor>) -> Result<()> {
        for (k, l) in self.layers.iter().enumerate() {
            for (name, var) in [("weight", &l.weight), ("bias", &l.bias)] {
                let key = format!("{prefix}.{k}.{name}");
                let t = tensors.get(&key).ok_or_else(|| LearnError::Mismatch {
                    field: "checkpoint",
                    reason: format!("tensor {key} is missing"),
                })?;
                if t.dims() != var.dims() {
                    return Err(LearnError::Mismatch {
                        field: "checkpoint",
                        reason: format!("tensor {key} has shape {:?}, the network needs {:?}", t.dims(), var.dims()),
                    });
                }
                var.set(&t.to_dtype(DType::F32)?)?;
            }
        }
        Ok(())
    }

    /// A plain copy of member `k`'s weights for execution without a tensor graph.
    pub(crate) fn snapshot(&self, k: usize) -> Result<MlpSnapshot> {
        let mut weights = Vec::with_capacity(self.layers.len());
        let mut biases = Vec::with_capacity(self.layers.len());
        for l in &self.layers {
            weights.push(l.weight.as_tensor().get(k)?.flatten_all()?.to_vec1::<f32>()?);
            biases.push(l.bias.as_tensor().get(k)?.flatten_all()?.to_vec1::<f32>()?);
        }
        Ok(MlpSnapshot::from_layers(self.sizes.clone(), weights, biases))
    }

    /// Plain copies of every member.
    pub(crate) fn snapshots(&self) -> Result<Vec<MlpSnapshot>> {
        (0..self.members).map(|k| self.snapshot(k)).collect()
    }
}

/// The weights of one member of an [`MlpStack`] as plain vectors; its forward pass is the same
/// function.
#[derive(Clone, Debug)]
pub struct MlpSnapshot {
    /// Layer widths, input first.
    sizes: Vec<usize>,
    /// Per layer, the weights transposed to `[in, out]`, so the forward pass is a sum of
    /// scaled rows (which the compiler vectorises; a row-times-column dot product it cannot).
    weights_t: Vec<Vec<f32>>,
    /// Biases per layer.
    biases: Vec<Vec<f32>>,
}

impl MlpSnapshot {
    /// From per-layer `[out, in]` weights and biases.
    fn from_layers(sizes: Vec<usize>, weights: Vec<Vec<f32>>, biases: Vec<Vec<f32>>) -> Self {
        let weights_t = weights
            .iter()
            .enumerate()
            .map(|(k, w)| {
                let (fan_in, fan_out) = (sizes[k], sizes[k + 1]);
                let mut t = vec![0.0; w.len()];
                for o in 0..fan_out {
                    for i in 0..fan_in {
                        t[i * fan_out + o] = w[o * fan_in + i];
                    }
                }
                t
            })
            .collect();
        MlpSnapshot { sizes, weights_t, biases }
    }

    /// The weights as PyTorch would store them (`{prefix}.{k}.weight` `[out, in]`,
    /// `{prefix}.{k}.bias` `[out]`).
    pub fn named_tensors(&self, prefix: &str, out: &mut HashMap<String, Tensor>) -> Result<()> {
        for (k, (wt, b)) in self.weights_t.iter().zip(&self.biases).enumerate() {
            let (fan_in, fan_out) = (self.sizes[k], self.sizes[k + 1]);
            let w = Tensor::from_slice(wt, (fan_in, fan_out), &Device::Cpu)?.t()?.contiguous()?;
            out.insert(format!("{prefix}.{k}.weight"), w);
            out.insert(format!("{prefix}.{k}.bias"), Tensor::from_slice(b, fan_out, &Device::Cpu)?);
        }
        Ok(())
    }

    /// Read back what [`Self::named_tensors`] wrote, checking that the layers chain.
    pub fn from_named(prefix: &str, tensors: &HashMap<String, Tensor>) -> Result<Self> {
        let (mut sizes, mut weights, mut biases) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0.. {
            let Some(w) = tensors.get(&format!("{prefix}.{k}.weight")) else { break };
            let bad = |reason: String| LearnError::Mismatch { field: "policy", reason };
            let (fan_out, fan_in) = w.dims2().map_err(|_| bad(format!("{prefix}.{k}.weight is not a matrix")))?;
            if sizes.last().is_some_and(|&prev| prev != fan_in) {
                return Err(bad(format!(
                    "{prefix}.{k}.weight takes {fan_in} inputs, the layer before gives {}",
                    sizes[k]
                )));
            }
            let b = tensors
                .get(&format!("{prefix}.{k}.bias"))
                .ok_or_else(|| bad(format!("{prefix}.{k}.bias is missing")))?;
            if b.dims() != [fan_out] {
                return Err(bad(format!("{prefix}.{k}.bias has shape {:?}, needs [{fan_out}]", b.dims())));
            }
            if sizes.is_empty() {
                sizes.push(fan_in);
            }
            sizes.push(fan_out);
            weights.push(w.to_dtype(DType::F32)?.flatten_all()?.to_vec1::<f32>()?);
            biases.push(b.to_dtype(DType::F32)?.to_vec1::<f32>()?);
        }
        if weights.is_empty() {
            return Err(LearnError::Mismatch { field: "policy", reason: format!("no layers under {prefix}") });
        }
        Ok(MlpSnapshot::from_layers(sizes, weights, biases))
    }

    /// Input width.
    pub fn input_dim(&self) -> usize {
        self.sizes[0]
    }

    /// Output width.
    pub fn output_dim(&self) -> usize {
        self.sizes[self.sizes.len() - 1]
    }

    /// Forward pass on one input; `x.len()` must be [`Self::input_dim`].
    pub fn forward(&self, x: &[f32]) -> Vec<f32> {
        let mut h = x.to_vec();
        let last = self.weights_t.len() - 1;
        for (k, (w, b)) in self.weights_t.iter().zip(&self.biases).enumerate() {
            let mut next = b.clone();
            for (xi, row) in h.iter().zip(w.chunks_exact(b.len())) {
                for (o, wi) in next.iter_mut().zip(row) {
                    *o += xi * wi;
                }
            }
            if k < last {
                next.iter_mut().for_each(|v| *v = v.max(0.0));
            }
            h = next;
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_plain_forward_pass_is_each_member_s_tensor_forward_pass() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let stack = MlpStack::new(3, &[13, 32, 16, 5], &mut rng).unwrap();
        let x: Vec<f32> = (0..3 * 4 * 13).map(|_| rng.random_range(-2.0..2.0)).collect();
        let batch = Tensor::from_vec(x.clone(), (3, 4, 13), &Device::Cpu).unwrap();
        let want = stack.forward(&batch).unwrap().to_vec3::<f32>().unwrap();
        for (k, member) in want.iter().enumerate() {
            let snap = stack.snapshot(k).unwrap();
            for (r, expected) in member.iter().enumerate() {
                let row = &x[(k * 4 + r) * 13..(k * 4 + r + 1) * 13];
                for (g, e) in snap.forward(row).iter().zip(expected) {
                    assert!((g - e).abs() < 1e-5, "member {k}: {g} vs {e}");
                }
            }
        }
    }

    #[test]
    fn a_soft_update_moves_a_target_by_tau() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let online = MlpStack::new(2, &[3, 4, 1], &mut rng).unwrap();
        let target = MlpStack::new(2, &[3, 4, 1], &mut rng).unwrap();
        let before = target.snapshot(1).unwrap().weights_t[0][0];
        let source = online.snapshot(1).unwrap().weights_t[0][0];
        target.soft_update(&online, 0.25).unwrap();
        let after = target.snapshot(1).unwrap().weights_t[0][0];
        assert!((after - (0.75 * before + 0.25 * source)).abs() < 1e-6);
        let copy = online.duplicate().unwrap();
        assert_eq!(copy.snapshot(0).unwrap().weights_t, online.snapshot(0).unwrap().weights_t);
    }

    fn close(a: &Tensor, b: &Tensor) -> f32 {
        (a - b).unwrap().abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap()
    }

    #[test]
    fn a_shared_input_gives_each_member_s_forward_pass() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let stack = MlpStack::new(4, &[11, 16, 8, 1], &mut rng).unwrap();
        let x: Vec<f32> = (0..5 * 11).map(|_| rng.random_range(-2.0..2.0)).collect();
        let x = Tensor::from_vec(x, (5, 11), &Device::Cpu).unwrap();
        let each = x.unsqueeze(0).unwrap().repeat((4, 1, 1)).unwrap();
        for frozen in [false, true] {
            let want = if frozen { stack.forward_frozen(&each) } else { stack.forward(&each) }.unwrap();
            assert!(close(&stack.forward_shared(&x, frozen).unwrap(), &want) < 1e-5);
        }
    }

    #[test]
    fn a_first_layer_correction_equals_the_forward_pass_on_the_changed_input() {
        // Member k sees the shared input with its own block (columns 3 + 2k, 3 + 2k + 1) replaced:
        // MADDPG's critic on (o, a_1..π_k..a_N).
        let mut rng = ChaCha8Rng::seed_from_u64(10);
        let (members, width, input) = (3, 2, 3 + 3 * 2);
        let stack = MlpStack::new(members, &[input, 16, 1], &mut rng).unwrap();
        let x: Vec<f32> = (0..4 * input).map(|_| rng.random_range(-1.0..1.0)).collect();
        let x = Tensor::from_vec(x, (4, input), &Device::Cpu).unwrap();
        let z: Vec<f32> = (0..members * 4 * width).map(|_| rng.random_range(-1.0..1.0)).collect();
        let z = Tensor::from_vec(z, (members, 4, width), &Device::Cpu).unwrap();
        let offset = |k: usize| 3 + k * width;
        let changed: Vec<Tensor> = (0..members)
            .map(|k| {
                let (before, after) = (
                    x.narrow(1, 0, offset(k)).unwrap(),
                    x.narrow(1, offset(k) + width, input - offset(k) - width).unwrap(),
                );
                Tensor::cat(&[&before, &z.get(k).unwrap(), &after], 1).unwrap()
            })
            .collect();
        let want = stack.forward_frozen(&Tensor::stack(&changed, 0).unwrap()).unwrap();
        let own: Vec<Tensor> = (0..members).map(|k| x.narrow(1, offset(k), width).unwrap()).collect();
        let change = (z - Tensor::stack(&own, 0).unwrap()).unwrap();
        let cols = stack.first_layer_columns(offset, width, true).unwrap();
        let first = (stack.first_layer_shared(&x, true).unwrap()
            + change.matmul(&cols.transpose(1, 2).unwrap()).unwrap())
        .unwrap();
        assert!(close(&stack.forward_from_first(first, true).unwrap(), &want) < 1e-5);
    }
}
