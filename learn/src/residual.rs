//! Residual policy learning on a rule (Silver et al. 2018, "Residual Policy Learning";
//! Johannink et al. 2019, "Residual Reinforcement Learning for Robot Control"): the learner's
//! network outputs a correction added to what the rule does, so a fleet starts exactly at its
//! teacher and moves only where its critic finds better (docs/model.md, "Residual learning").
//!
//! The rule is Greedy-Coop, the demonstrator. Its action at each UAV's observation travels *in*
//! the observation: the inspection environment appends its prior ([`prior_of`], [`WIDTH`]
//! values) to the UAV's 71 features. Replay, critics and targets then need nothing new, and a
//! learner composes its action from what it sees:
//!
//! - the discrete heads (shoot, coop): raw = network(o) + the rule's logits ([`LOGIT_MARGIN`] on
//!   its choice), through the same heads ([`add`], [`add_tensor`], [`add_joint_tensor`]);
//! - the move: a correction to the rule's velocity, v = v_rule + the move frame's velocity of the
//!   network's output ([`decode`]); an output in the dead zone is no correction.
//! - IQL: Q(o, ·) = network(o, ·) + [`Q_BONUS`] on the rule's choices with no move correction
//!   ([`rule_index`]).
//!
//! Every network's output layer starts at zero, and a residual policy executes its mode (no
//! Gumbel sample), so before any update it flies exactly as Greedy-Coop does; a run with
//! demonstrations validates that policy first, when they end.

use candle_core::Tensor;
use kestrel_core::Action;
use kestrel_core::observation::{FEATURES, LocalObservation};
use kestrel_core::policy::{GreedyCoop, Policy};

use crate::action_codec::{MoveFrame, action_spec, decode_action, encode_action};
use crate::action_set::IqlActions;
use crate::env::ActionSpec;
use crate::error::Result;

/// Width of the prior appended to each UAV's observation: one inspection action vector.
pub(crate) const WIDTH: usize = 9;

/// Logit of the rule's choice in each discrete head, against 0 for the others: with the
/// Gumbel noise that explores, the rule's choice is drawn with probability e⁵/(e⁵ + 2) ≈ 0.987 a
/// head, so exploration stays near the teacher while the softmax still passes a gradient.
pub(crate) const LOGIT_MARGIN: f32 = 5.0;

/// What IQL adds to the Q-value of the rule's action (the scale of DQfD's 0.8 margin): enough
/// to break ties at the zero-initialised start, small against returns the critic can learn.
pub(crate) const Q_BONUS: f32 = 1.0;

/// Fraction of a residual run over which exploration falls to none (the actor-critics' Gumbel
/// and move noise, IQL's ε): the last tenth, 200 of the paper's 2,000 episodes, flies the
/// policy's mode, so the training curve ends on what the run would ship.
pub(crate) const EXPLORE_FRACTION: f64 = 0.9;

/// Greedy-Coop's action at `o`.
fn rule(o: &LocalObservation) -> Action {
    let mut a = [Action::default()];
    GreedyCoop.act(std::slice::from_ref(o), &mut a);
    a[0]
}

/// The prior of an encoded action (`spec`'s layout, one-hot heads): [`LOGIT_MARGIN`] on each
/// head's choice, 0 on the others; the move's frame coordinates as they are (what the rule
/// flies, for the network to read; the move itself is corrected in [`decode`]).
pub(crate) fn prior_of(spec: &ActionSpec, action: &[f32]) -> Vec<f32> {
    let mut raw = action.to_vec();
    for (o, n) in spec.heads() {
        raw[o..o + n].iter_mut().for_each(|v| *v = if *v > 0.5 { LOGIT_MARGIN } else { 0.0 });
    }
    raw
}

/// Greedy-Coop's prior for a UAV at `o`, written into `out` ([`WIDTH`] values).
pub(crate) fn write_rule_prior(o: &LocalObservation, out: &mut [f32]) {
    out.copy_from_slice(&prior_of(&action_spec(), &encode_action(&rule(o), o)));
}

/// A residual action vector as the UAV at `o` flies it: the heads' choices, and the rule's
/// velocity plus the correction the move part asks for in `o`'s [`MoveFrame`].
pub(crate) fn decode(a: &[f32], o: &LocalObservation) -> Action {
    let chosen = decode_action(a, o);
    let m = &a[a.len() - 3..];
    let correction = MoveFrame::of(o).velocity([m[0], m[1], m[2]].map(f64::from));
    Action { movement: rule(o).movement + correction, ..chosen }
}

/// The residual action vector of the rule's own action at `o`: its heads one-hot, no move
/// correction (what a demonstration stores).
pub(crate) fn rule_action(o: &LocalObservation) -> Vec<f32> {
    let mut v = encode_action(&rule(o), o);
    let c = action_spec().continuous_offset();
    v[c..].iter_mut().for_each(|m| *m = 0.0);
    v
}

/// Width of one UAV's observation: the local features, then the rule's prior when `residual`.
pub(crate) fn observation_width(residual: bool) -> usize {
    if residual { FEATURES + WIDTH } else { FEATURES }
}

/// [`add`] for a joint actor: every UAV's slice of `raw` (agent-major) plus the prior its slice
/// of `joint_obs` carries.
pub(crate) fn add_joint(spec: &ActionSpec, raw: &mut [f32], joint_obs: &[f32]) {
    let n = (raw.len() / spec.dim()).max(1);
    for (r, o) in raw.chunks_exact_mut(spec.dim()).zip(joint_obs.chunks_exact(joint_obs.len() / n)) {
        add(spec, r, o);
    }
}

/// The prior an observation carries: its last `width` values.
fn prior(obs: &[f32], width: usize) -> &[f32] {
    &obs[obs.len() - width..]
}

/// raw += the heads' logits of the prior `obs` carries (raw is one agent's action vector in
/// `spec`'s layout; its move part stays the network's correction).
pub(crate) fn add(spec: &ActionSpec, raw: &mut [f32], obs: &[f32]) {
    let p = prior(obs, raw.len());
    let c = spec.continuous_offset();
    raw[..c].iter_mut().zip(p).for_each(|(r, q)| *r += q);
}

/// 1 on the heads, 0 on the move: which prior values [`add`] adds.
fn heads_mask(spec: &ActionSpec, like: &Tensor) -> Result<Tensor> {
    let c = spec.continuous_offset();
    let mask: Vec<f32> = (0..spec.dim()).map(|k| if k < c { 1.0 } else { 0.0 }).collect();
    Ok(Tensor::from_vec(mask, spec.dim(), like.device())?)
}

/// [`add`] on tensors: `raw` `[.., act]`, `obs` `[.., obs_dim]`, the prior the last `act` values
/// of each observation.
pub(crate) fn add_tensor(spec: &ActionSpec, raw: &Tensor, obs: &Tensor) -> Result<Tensor> {
    let last = obs.rank() - 1;
    let (od, ad) = (obs.dim(last)?, raw.dim(last)?);
    let logits = obs.narrow(last, od - ad, ad)?.broadcast_mul(&heads_mask(spec, raw)?)?;
    Ok((raw + logits)?)
}

/// [`add`] for a joint actor: raw outputs `[1, B, N·act]` plus every UAV's prior from the joint
/// observation `[1, B, N·obs_dim]` (agent-major).
pub(crate) fn add_joint_tensor(spec: &ActionSpec, raw: &Tensor, obs: &Tensor, n: usize) -> Result<Tensor> {
    let (b, ad, od) = (raw.dim(1)?, spec.dim(), obs.dim(2)? / n);
    let per_uav = obs.reshape((1, b, n, od))?.narrow(3, od - ad, ad)?;
    let logits = per_uav.broadcast_mul(&heads_mask(spec, raw)?)?.reshape((1, b, n * ad))?;
    Ok((raw + logits)?)
}

/// The index in `actions` of the rule's action that `obs` carries as its prior: its heads'
/// choices with no move correction.
pub(crate) fn rule_index(actions: &IqlActions, obs: &[f32]) -> usize {
    let mut a = prior(obs, actions.spec.dim()).to_vec();
    let c = actions.spec.continuous_offset();
    a[c..].iter_mut().for_each(|m| *m = 0.0);
    actions.nearest(&a)
}

/// IQL's Q-values with the rule's bonus: `q[rule_index] += Q_BONUS`.
pub(crate) fn add_q_bonus(q: &mut [f32], actions: &IqlActions, obs: &[f32]) {
    q[rule_index(actions, obs)] += Q_BONUS;
}

/// The bonus of every agent's rule action over a batch of joint observations `[B, N·obs_dim]`,
/// as a `[N, B, |actions|]` tensor (zeros but [`Q_BONUS`] at each rule index).
pub(crate) fn q_bonus_tensor(actions: &IqlActions, joint_obs: &Tensor, n: usize) -> Result<Tensor> {
    let rows: Vec<Vec<f32>> = joint_obs.to_vec2()?;
    let (b, a) = (rows.len(), actions.len());
    let mut bonus = vec![0.0f32; n * b * a];
    for (k, row) in rows.iter().enumerate() {
        let od = row.len() / n;
        for (i, obs) in row.chunks_exact(od).enumerate() {
            bonus[(i * b + k) * a + rule_index(actions, obs)] = Q_BONUS;
        }
    }
    Ok(Tensor::from_vec(bonus, (n, b, a), joint_obs.device())?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy_head::{self, Sampling};
    use candle_core::Device;
    use kestrel_core::Vec3;
    use kestrel_core::observation::AssignmentKind;
    use rand_chacha::ChaCha8Rng;

    fn observations() -> Vec<LocalObservation> {
        let o = LocalObservation {
            target_offset: Vec3::new(120.0, -30.0, 10.0),
            max_speed: 15.0,
            time_step: 1.0,
            active: true,
            assignment: AssignmentKind::Coarse,
            ..Default::default()
        };
        let near = LocalObservation { target_offset: Vec3::new(3.0, 1.0, 0.0), ..o.clone() };
        let idle =
            LocalObservation { assignment: AssignmentKind::Idle, target_offset: Vec3::new(0.5, 0.0, 0.0), ..o.clone() };
        vec![o, near, idle]
    }

    #[test]
    fn the_prior_alone_executes_as_the_rule() {
        let spec = action_spec();
        for o in observations() {
            let mut obs = vec![0.0f32; 4];
            obs.extend(vec![0.0; WIDTH]);
            write_rule_prior(&o, &mut obs[4..]);
            let mut raw = vec![0.0f32; spec.dim()];
            add(&spec, &mut raw, &obs);
            let v = policy_head::act::<ChaCha8Rng>(&spec, &raw, Sampling::Greedy);
            let (got, want) = (decode(&v, &o), rule(&o));
            assert_eq!((got.shoot, got.coop, got.movement), (want.shoot, want.coop, want.movement));
            assert_eq!(decode(&rule_action(&o), &o), want, "a demonstration decodes to the rule's action");
        }
    }

    #[test]
    fn a_move_output_corrects_the_rule_velocity() {
        let o = observations().remove(0);
        let mut a = rule_action(&o);
        a[6..].copy_from_slice(&[-1.0, 1.0, 0.0]);
        let frame = MoveFrame::of(&o);
        let want = rule(&o).movement + frame.velocity([-1.0, 1.0, 0.0]);
        assert!((decode(&a, &o).movement - want).norm() < 1e-9);
    }

    #[test]
    fn tensor_and_plain_priors_agree() {
        let spec = ActionSpec { discrete: vec![2], continuous: 1 };
        let (n, od, ad) = (2, 5, 3);
        let obs: Vec<f32> = (0..n * od).map(|k| k as f32 * 0.1).collect();
        let raw: Vec<f32> = (0..n * ad).map(|k| k as f32).collect();
        let plain: Vec<f32> = (0..n)
            .flat_map(|i| {
                let mut r = raw[i * ad..(i + 1) * ad].to_vec();
                add(&spec, &mut r, &obs[i * od..(i + 1) * od]);
                r
            })
            .collect();
        assert_eq!(plain[2], raw[2], "the move part is not added to");
        let t_obs = Tensor::from_vec(obs.clone(), (1, 1, n * od), &Device::Cpu).unwrap();
        let t_raw = Tensor::from_vec(raw.clone(), (1, 1, n * ad), &Device::Cpu).unwrap();
        let joint =
            add_joint_tensor(&spec, &t_raw, &t_obs, n).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
        assert_eq!(joint, plain);
        let per_agent = add_tensor(
            &spec,
            &Tensor::from_vec(raw, (n, 1, ad), &Device::Cpu).unwrap(),
            &Tensor::from_vec(obs, (n, 1, od), &Device::Cpu).unwrap(),
        )
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1::<f32>()
        .unwrap();
        assert_eq!(per_agent, plain);
    }

    #[test]
    fn the_q_bonus_sits_on_the_rule_action() {
        let actions = IqlActions::new(action_spec());
        for o in observations() {
            let mut obs = vec![0.0f32; 4 + WIDTH];
            write_rule_prior(&o, &mut obs[4..]);
            let mut q = vec![0.0f32; actions.len()];
            add_q_bonus(&mut q, &actions, &obs);
            let best = crate::action_set::argmax(&q);
            assert_eq!(decode(&actions.vector(best), &o), rule(&o));
            let t = Tensor::from_vec(obs.clone(), (1, obs.len()), &Device::Cpu).unwrap();
            let bonus = q_bonus_tensor(&actions, &t, 1).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
            assert_eq!(bonus, q);
        }
    }
}
