//! The composite action of one UAV (section 4.1): a_i = {a_shoot, a_coop, a_move}.

use serde::{Deserialize, Serialize};

use crate::vector::Vec3;

/// Imaging action a_shoot ∈ {0, 1, 2}.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Shoot {
    /// 0: no imaging.
    #[default]
    None = 0,
    /// 1: capture an image along the gimbal's aim.
    Capture = 1,
    /// 2: adjust resolution: switch between the coarse (shortest) and fine (longest) focal length.
    AdjustResolution = 2,
}

/// Cooperation action a_coop ∈ {0, 1, 2}.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Coop {
    /// 0: act alone.
    #[default]
    Alone = 0,
    /// 1: ask neighbours for help with the current fine task.
    Request = 1,
    /// 2: accept the nearest open help request within communication range.
    Accept = 2,
}

/// One UAV's composite action.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Action {
    /// a_shoot.
    pub shoot: Shoot,
    /// a_coop.
    pub coop: Coop,
    /// a_move: desired velocity (clipped to the speed limit; eq 14 multiplies it by Δt).
    pub movement: Vec3,
}

impl Shoot {
    /// From the integer the paper uses; anything else is "no imaging".
    pub fn from_index(i: usize) -> Shoot {
        match i {
            1 => Shoot::Capture,
            2 => Shoot::AdjustResolution,
            _ => Shoot::None,
        }
    }
}

impl Coop {
    /// From the integer the paper uses; anything else is "alone".
    pub fn from_index(i: usize) -> Coop {
        match i {
            1 => Coop::Request,
            2 => Coop::Accept,
            _ => Coop::Alone,
        }
    }
}
