//! Energy books of one UAV (eq 3 and eq 15): remaining energy and what each kind of work cost.
//! Every spend is capped at what remains, so energy never goes negative and
//! start = remaining + flight + hover + shots holds exactly up to rounding.

use serde::{Deserialize, Serialize};

/// One UAV's energy account.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergyLedger {
    /// Energy at the start of the episode.
    pub start: f64,
    /// Energy left now, B_i(t).
    pub remaining: f64,
    /// Spent on flight distance (e_fly · |a_move|).
    pub flight: f64,
    /// Spent on time aloft (eq 3's Δt term).
    pub hover: f64,
    /// Spent on imaging (e_shoot per shot).
    pub shots: f64,
}

/// What a unit of energy was spent on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Spend {
    /// Flight distance.
    Flight,
    /// Time aloft.
    Hover,
    /// One imaging operation.
    Shot,
}

impl EnergyLedger {
    /// A full battery of `start`.
    pub fn new(start: f64) -> Self {
        EnergyLedger { start, remaining: start, ..Default::default() }
    }

    /// Spends up to `amount` (at most what remains) and returns what was actually spent.
    pub fn spend(&mut self, kind: Spend, amount: f64) -> f64 {
        let spent = amount.max(0.0).min(self.remaining);
        self.remaining -= spent;
        match kind {
            Spend::Flight => self.flight += spent,
            Spend::Hover => self.hover += spent,
            Spend::Shot => self.shots += spent,
        }
        spent
    }

    /// Total spent so far.
    pub fn used(&self) -> f64 {
        self.flight + self.hover + self.shots
    }

    /// True when nothing is left: the UAV is grounded.
    pub fn depleted(&self) -> bool {
        self.remaining <= 1e-12
    }
}
