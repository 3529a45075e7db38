//! How an actor's raw outputs become an action ([`ActionSpec`]): each discrete head through a
//! Gumbel-softmax (a relaxed one-hot the critic can differentiate through, as MADDPG does for
//! discrete actions), the continuous part through tanh into [-1, 1]. The same function exists
//! twice: on tensors for training and on plain floats for execution.

use candle_core::{Device, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::action_set::argmax;
use crate::env::ActionSpec;
use crate::error::Result;

/// How far an exploring action departs from the actor's mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Exploration {
    /// Probability of a uniform-random action (the paper's ε-greedy).
    pub epsilon: f64,
    /// Standard deviation of the Gaussian added to the continuous part.
    pub noise_std: f64,
    /// Scale of the Gumbel noise on each head's logits (1: a sample of the softmax; 0: its mode).
    pub gumbel_scale: f64,
}

impl Exploration {
    /// A Gumbel-softmax sample of each head and N(0, `noise_std`) on the move, no ε.
    pub fn sample(noise_std: f64) -> Self {
        Exploration { epsilon: 0.0, noise_std, gumbel_scale: 1.0 }
    }
}

/// How [`act`] turns raw outputs into an action.
pub(crate) enum Sampling<'a, R: Rng> {
    /// Evaluation: each discrete head's softmax, the continuous part's tanh; no noise.
    Greedy,
    /// Training: with probability ε a uniform-random action, else each head's logits plus
    /// Gumbel noise (scaled) through the softmax and the continuous part plus N(0, σ), clipped.
    Explore {
        /// The run's generator.
        rng: &'a mut R,
        /// How much noise.
        noise: Exploration,
    },
}

/// Numerically stable softmax of `x` in place.
fn softmax_in_place(x: &mut [f32]) {
    let max = x.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut sum = 0.0;
    for v in x.iter_mut() {
        *v = (*v - max).exp();
        sum += *v;
    }
    x.iter_mut().for_each(|v| *v /= sum);
}

/// A standard Gumbel draw, −ln(−ln u).
fn gumbel(rng: &mut impl Rng) -> f32 {
    let u: f32 = rng.random_range(1e-10..1.0);
    -(-u.ln()).ln()
}

/// One agent's action from its actor's raw output.
pub(crate) fn act<R: Rng>(spec: &ActionSpec, raw: &[f32], sampling: Sampling<'_, R>) -> Vec<f32> {
    let mut a = raw.to_vec();
    let cont = spec.continuous_offset();
    match sampling {
        Sampling::Greedy => {
            for (o, n) in spec.heads() {
                softmax_in_place(&mut a[o..o + n]);
            }
            a[cont..].iter_mut().for_each(|v| *v = v.tanh());
        }
        Sampling::Explore { rng, noise: Exploration { epsilon, noise_std, gumbel_scale } } => {
            if epsilon > 0.0 && rng.random_bool(epsilon.min(1.0)) {
                for (o, n) in spec.heads() {
                    let pick = rng.random_range(0..n);
                    a[o..o + n].iter_mut().enumerate().for_each(|(k, v)| *v = f32::from(u8::from(k == pick)));
                }
                a[cont..].iter_mut().for_each(|v| *v = rng.random_range(-1.0..1.0));
            } else {
                for (o, n) in spec.heads() {
                    a[o..o + n].iter_mut().for_each(|v| *v += gumbel_scale as f32 * gumbel(rng));
                    softmax_in_place(&mut a[o..o + n]);
                }
                for v in &mut a[cont..] {
                    let z: f64 = rand_distr::Distribution::sample(&rand_distr::StandardNormal, rng);
                    *v = (v.tanh() + (noise_std * z) as f32).clamp(-1.0, 1.0);
                }
            }
        }
    }
    a
}

/// The index of a categorical draw from `logits` by the Gumbel-max trick: argmax(logit + g).
pub(crate) fn gumbel_max(logits: &[f32], rng: &mut impl Rng) -> usize {
    argmax(&logits.iter().map(|l| l + gumbel(rng)).collect::<Vec<_>>())
}

/// ln softmax(`logits`)\[k\], computed stably.
pub(crate) fn log_softmax_at(logits: &[f32], k: usize) -> f32 {
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let sum: f32 = logits.iter().map(|l| (l - max).exp()).sum();
    logits[k] - max - sum.ln()
}

/// A stochastic policy's mode (MAPPO executes it): each head's most likely choice one-hot, the
/// continuous part's tanh.
pub(crate) fn mode(spec: &ActionSpec, raw: &[f32]) -> Vec<f32> {
    let mut a = raw.to_vec();
    for (o, n) in spec.heads() {
        let pick = argmax(&raw[o..o + n]);
        a[o..o + n].iter_mut().enumerate().for_each(|(k, v)| *v = f32::from(u8::from(k == pick)));
    }
    let c = spec.continuous_offset();
    a[c..].iter_mut().for_each(|v| *v = v.tanh());
    a
}

/// A generator seeded by what an agent sees (its feature vector's bits, FNV-1a, and its index):
/// the same observation gives the same draw, so a stochastic policy executes reproducibly and a
/// worker flying one UAV acts exactly as the in-process run, with no seed to hand around.
pub(crate) fn observation_rng(features: &[f32], agent: usize) -> ChaCha8Rng {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for f in features {
        h = (h ^ u64::from(f.to_bits())).wrapping_mul(0x0000_0100_0000_01b3);
    }
    ChaCha8Rng::seed_from_u64(h ^ (agent as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15))
}

/// How a trained actor acts on board (docs/model.md, "Execution"): the behaviour policy it was
/// trained as, without ε: a Gumbel-softmax sample of each head and the move plus
/// N(0, `noise_std`), clipped, drawn from [`observation_rng`] of `features`.
pub(crate) fn execute(spec: &ActionSpec, raw: &[f32], features: &[f32], agent: usize, noise_std: f64) -> Vec<f32> {
    let mut rng = observation_rng(features, agent);
    act(spec, raw, Sampling::Explore { rng: &mut rng, noise: Exploration::sample(noise_std) })
}

/// Gumbel noise for raw outputs of shape `[members, batch, spec.dim()]` (zeros on the
/// continuous part).
pub(crate) fn gumbel_noise(spec: &ActionSpec, members: usize, batch: usize, rng: &mut impl Rng) -> Result<Tensor> {
    let dim = spec.dim();
    let cont = spec.continuous_offset();
    let mut g = vec![0.0f32; members * batch * dim];
    for row in g.chunks_exact_mut(dim) {
        row[..cont].iter_mut().for_each(|v| *v = gumbel(rng));
    }
    Ok(Tensor::from_vec(g, (members, batch, dim), &Device::Cpu)?)
}

/// The differentiable action of raw outputs (actions along the last dimension):
/// softmax(raw + g) per discrete head, tanh(raw) on the continuous part. `noise` from
/// [`gumbel_noise`]; None gives the softmax.
pub(crate) fn act_tensor(spec: &ActionSpec, raw: &Tensor, noise: Option<&Tensor>) -> Result<Tensor> {
    let last = raw.rank() - 1;
    let logits = match noise {
        Some(g) => (raw + g)?,
        None => raw.clone(),
    };
    let mut parts = Vec::with_capacity(spec.discrete.len() + 1);
    for (o, n) in spec.heads() {
        // candle_nn's fused softmax_last_dim has no backward pass: it would cut the critic's
        // gradient off from the actor without an error.
        parts.push(candle_nn::ops::softmax(&logits.narrow(last, o, n)?, last)?);
    }
    if spec.continuous > 0 {
        parts.push(raw.narrow(last, spec.continuous_offset(), spec.continuous)?.tanh()?);
    }
    Ok(Tensor::cat(&parts, last)?)
}

/// Behaviour-cloning loss of raw outputs toward demonstrated actions (both `[..., spec.dim()]`,
/// the demonstrations' discrete heads one-hot), one value per row: the cross-entropy of each
/// discrete head plus the squared error of the continuous part, summed. Cross-entropy rather
/// than squared error on the softmax: a rare choice (Greedy-Fine shoots on one step in seven)
/// still wins its argmax where the demonstrator took it (docs/model.md, "Demonstrations").
pub(crate) fn imitation_loss(spec: &ActionSpec, raw: &Tensor, want: &Tensor) -> Result<Tensor> {
    let last = raw.rank() - 1;
    let mut parts = Vec::with_capacity(spec.discrete.len() + 1);
    for (o, n) in spec.heads() {
        let log_p = candle_nn::ops::log_softmax(&raw.narrow(last, o, n)?, last)?;
        parts.push((log_p * want.narrow(last, o, n)?)?.sum(last)?.neg()?);
    }
    if spec.continuous > 0 {
        let c = spec.continuous_offset();
        let got = raw.narrow(last, c, spec.continuous)?.tanh()?;
        parts.push((got - want.narrow(last, c, spec.continuous)?)?.sqr()?.sum(last)?);
    }
    Ok(Tensor::stack(&parts, 0)?.sum(0)?)
}

/// Every UAV's slice of a joint raw action through the action heads (greedy without `explore`).
pub(crate) fn joint_action(
    spec: &ActionSpec,
    raw: &[f32],
    explore: Option<(&mut ChaCha8Rng, Exploration)>,
) -> Vec<f32> {
    let mut explore = explore;
    raw.chunks_exact(spec.dim())
        .flat_map(|slice| match explore.as_mut() {
            Some((rng, noise)) => act(spec, slice, Sampling::Explore { rng: &mut **rng, noise: *noise }),
            None => act::<ChaCha8Rng>(spec, slice, Sampling::Greedy),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn spec() -> ActionSpec {
        ActionSpec { discrete: vec![3, 2], continuous: 2 }
    }

    #[test]
    fn greedy_actions_are_the_tensor_actions() {
        let raw = vec![0.5f32, -1.0, 2.0, 0.1, 0.3, 0.7, -3.0];
        let plain = act::<ChaCha8Rng>(&spec(), &raw, Sampling::Greedy);
        let t = Tensor::from_vec(raw, (1, 7), &Device::Cpu).unwrap();
        let tensor = act_tensor(&spec(), &t, None).unwrap().to_vec2::<f32>().unwrap();
        for (p, q) in plain.iter().zip(&tensor[0]) {
            assert!((p - q).abs() < 1e-6);
        }
        assert!((plain[0] + plain[1] + plain[2] - 1.0).abs() < 1e-6);
        assert!(plain[6] > -1.0 && plain[6] < -0.99);
    }

    #[test]
    fn gradients_pass_through_every_head() {
        let raw = candle_core::Var::from_tensor(
            &Tensor::new(&[[0.5f32, -1.0, 2.0, 0.1, 0.3, 0.7, -3.0]], &Device::Cpu).unwrap(),
        )
        .unwrap();
        let weights = Tensor::new(&[[1.0f32, -2.0, 0.5, 1.5, -1.0, 2.0, 1.0]], &Device::Cpu).unwrap();
        let a = act_tensor(&spec(), raw.as_tensor(), None).unwrap();
        let grads = (a * weights).unwrap().sum_all().unwrap().backward().unwrap();
        let g = grads.get(raw.as_tensor()).expect("a gradient").to_vec2::<f32>().unwrap();
        assert!(g[0].iter().all(|v| v.abs() > 1e-4), "every raw output moves the action: {g:?}");
    }

    #[test]
    fn imitation_loss_is_cross_entropy_plus_squared_error_and_least_at_the_demonstration() {
        let raw = Tensor::new(&[[0.5f32, -1.0, 2.0, 0.1, 0.3, 0.2, -0.4]], &Device::Cpu).unwrap();
        let want = Tensor::new(&[[1.0f32, 0.0, 0.0, 0.0, 1.0, 0.0, 0.5]], &Device::Cpu).unwrap();
        let got = imitation_loss(&spec(), &raw, &want).unwrap().to_vec1::<f32>().unwrap();
        let ce = |x: &[f32], k: usize| -(x[k] - x.iter().map(|v| v.exp()).sum::<f32>().ln());
        let expected = ce(&[0.5, -1.0, 2.0], 0)
            + ce(&[0.1, 0.3], 1)
            + (0.2f32.tanh() - 0.0).powi(2)
            + ((-0.4f32).tanh() - 0.5).powi(2);
        assert!((got[0] - expected).abs() < 1e-5, "{got:?} against {expected}");
        // Raw outputs that pick the demonstrated action cost less.
        let close = Tensor::new(&[[4.0f32, -4.0, -4.0, -4.0, 4.0, 0.0, 0.549]], &Device::Cpu).unwrap();
        let near = imitation_loss(&spec(), &close, &want).unwrap().to_vec1::<f32>().unwrap();
        assert!(near[0] < 0.01 && near[0] < got[0], "{near:?}");
    }

    #[test]
    fn execution_is_a_function_of_the_observation() {
        let raw = vec![0.2f32, 0.1, 0.0, 0.3, -0.2, 0.5, -0.4];
        let (a, b) = ([1.0f32, 2.0, 3.0], [1.0f32, 2.0, 3.0001]);
        let once = execute(&spec(), &raw, &a, 0, 0.1);
        assert_eq!(once, execute(&spec(), &raw, &a, 0, 0.1), "same observation, same action");
        let draws: Vec<Vec<f32>> = (0..20).map(|k| execute(&spec(), &raw, &[k as f32], 0, 0.1)).collect();
        assert!(draws.iter().any(|d| *d != draws[0]), "other observations, other draws");
        assert_ne!(once, execute(&spec(), &raw, &b, 0, 0.1));
        assert_ne!(once, execute(&spec(), &raw, &a, 1, 0.1), "each agent its own draw");
    }

    #[test]
    fn exploration_keeps_heads_on_the_simplex_and_motion_in_bounds() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let raw = vec![0.0f32, 0.0, 0.0, 5.0, -5.0, 3.0, 0.0];
        let mut random_one_hots = 0;
        for _ in 0..2000 {
            let noise = Exploration { epsilon: 0.2, noise_std: 0.3, gumbel_scale: 1.0 };
            let a = act(&spec(), &raw, Sampling::Explore { rng: &mut rng, noise });
            assert!((a[0] + a[1] + a[2] - 1.0).abs() < 1e-5 && (a[3] + a[4] - 1.0).abs() < 1e-5);
            assert!(a[5..].iter().all(|v| (-1.0..=1.0).contains(v)));
            if a[..3].iter().all(|v| *v == 0.0 || *v == 1.0) {
                random_one_hots += 1;
            }
        }
        // ε = 0.2 of 2000 draws: about 400 uniform-random actions.
        assert!((300..500).contains(&random_one_hots), "{random_one_hots}");
    }
}
