//! The networks of an actor-critic learner: actors and critics as stacks, their target copies
//! and Adam optimizers, in one checkpoint layout. MADDPG-Fine has one member per UAV,
//! Centralized-DDPG one member for the whole fleet.

use std::collections::HashMap;

use candle_core::Tensor;
use rand_chacha::ChaCha8Rng;

use crate::adam::Adam;
use crate::error::Result;
use crate::nn::MlpStack;

/// The networks' shape and optimisation: what every actor-critic learner's arguments give them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct NetworkArgs<'a> {
    /// Hidden layer widths of actors and critics.
    pub hidden: &'a [usize],
    /// Adam learning rate of the actors.
    pub actor_lr: f64,
    /// Adam learning rate of the critics.
    pub critic_lr: f64,
    /// Gradient-norm clip of each member.
    pub max_grad_norm: f64,
}

/// Actors, critics, targets and optimizers.
pub(crate) struct ActorCritic {
    /// π(o) → raw action outputs.
    pub actors: MlpStack,
    /// Q(o, a).
    pub critics: MlpStack,
    /// Target actors π'.
    pub target_actors: MlpStack,
    /// Target critics Q'.
    pub target_critics: MlpStack,
    /// Adam of the actors (each member clipped alone).
    pub actor_opt: Adam,
    /// Adam of the critics.
    pub critic_opt: Adam,
}

impl ActorCritic {
    /// `members` actors `actor_in → act_out` and critics `critic_in → 1`, hidden widths and
    /// learning rates from `args`, targets equal to the networks.
    pub(crate) fn new(
        members: usize,
        (actor_in, act_out): (usize, usize),
        critic_in: usize,
        args: NetworkArgs<'_>,
        rng: &mut ChaCha8Rng,
    ) -> Result<Self> {
        let widths = |input: usize, output: usize| -> Vec<usize> {
            std::iter::once(input).chain(args.hidden.iter().copied()).chain(std::iter::once(output)).collect()
        };
        let actors = MlpStack::new(members, &widths(actor_in, act_out), rng)?;
        let critics = MlpStack::new(members, &widths(critic_in, 1), rng)?;
        Ok(ActorCritic {
            target_actors: actors.duplicate()?,
            target_critics: critics.duplicate()?,
            actor_opt: Adam::new(actors.vars(), members, args.actor_lr, Some(args.max_grad_norm)),
            critic_opt: Adam::new(critics.vars(), members, args.critic_lr, Some(args.max_grad_norm)),
            actors,
            critics,
        })
    }

    /// Actors (and their targets) whose output layers are zero, so they output nothing but
    /// what is added to them (a residual's start, [`crate::residual`]).
    pub(crate) fn zero_actor_outputs(&self) -> Result<()> {
        self.actors.zero_output_layer()?;
        self.target_actors.zero_output_layer()
    }

    /// Soft target updates of both.
    pub(crate) fn soft_update(&self, tau: f64) -> Result<()> {
        self.target_actors.soft_update(&self.actors, tau)?;
        self.target_critics.soft_update(&self.critics, tau)
    }

    /// Every network and optimizer moment, named.
    pub(crate) fn tensors(&self) -> Result<HashMap<String, Tensor>> {
        let mut out = HashMap::new();
        self.actors.named_tensors("actor", &mut out);
        self.critics.named_tensors("critic", &mut out);
        self.target_actors.named_tensors("target_actor", &mut out);
        self.target_critics.named_tensors("target_critic", &mut out);
        self.actor_opt.named_tensors("actor_opt", &mut out)?;
        self.critic_opt.named_tensors("critic_opt", &mut out)?;
        Ok(out)
    }

    /// Overwrite every network and moment from a checkpoint's tensors.
    pub(crate) fn load(&mut self, t: &HashMap<String, Tensor>) -> Result<()> {
        self.actors.load_named("actor", t)?;
        self.critics.load_named("critic", t)?;
        self.target_actors.load_named("target_actor", t)?;
        self.target_critics.load_named("target_critic", t)?;
        self.actor_opt.load_named("actor_opt", t)?;
        self.critic_opt.load_named("critic_opt", t)
    }
}
