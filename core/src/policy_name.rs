//! Which policy flies a mission or an evaluation, by the names the command line, REST, gRPC and
//! the policy files use: a rule-based method ([`Method`]) or a learner's policy ([`Learner`]).
//! Parsed once where a name comes in; everything past that point matches on the enum.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::env::EnvOptions;
use crate::eval::Method;

/// A learner of kestrel-learn, by the name its training jobs and policy files carry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Learner {
    /// MADDPG-Fine (Algorithm 2).
    Maddpg,
    /// Independent Q-learning.
    Iql,
    /// Centralized-DDPG.
    Cddpg,
    /// MAPPO: multi-agent PPO with a shared actor and a centralised value function.
    Mappo,
}

impl Learner {
    /// Every learner, in table order.
    pub const ALL: [Learner; 4] = [Learner::Maddpg, Learner::Iql, Learner::Cddpg, Learner::Mappo];

    /// Its name on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Learner::Maddpg => "maddpg",
            Learner::Iql => "iql",
            Learner::Cddpg => "cddpg",
            Learner::Mappo => "mappo",
        }
    }

    /// The learner called `name`.
    pub fn from_name(name: &str) -> Option<Learner> {
        Learner::ALL.into_iter().find(|l| l.name() == name)
    }

    /// Whether each UAV acts from its own observation, so workers can fly it: Centralized-DDPG's
    /// joint actor needs every UAV's observation at one controller, and runs in-process only.
    pub fn decentralised(self) -> bool {
        !matches!(self, Learner::Cddpg)
    }

    /// The environment switches it trains and runs under: Centralized-DDPG pays for its control
    /// uplink as bandwidth, the others run decentralised.
    pub fn env_options(self) -> EnvOptions {
        EnvOptions { control_uplink: self == Learner::Cddpg, ..EnvOptions::default() }
    }
}

/// A policy by name. The default is Greedy-Fine, the paper's baseline.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PolicyName {
    /// A rule-based method or an ablation.
    Rule(Method),
    /// A learner's trained policy.
    Learned(Learner),
}

impl Default for PolicyName {
    fn default() -> Self {
        PolicyName::Rule(Method::GreedyFine)
    }
}

impl PolicyName {
    /// Every policy, rule-based first.
    pub fn all() -> impl Iterator<Item = PolicyName> {
        Method::ALL.into_iter().map(PolicyName::Rule).chain(Learner::ALL.into_iter().map(PolicyName::Learned))
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            PolicyName::Rule(m) => m.name(),
            PolicyName::Learned(l) => l.name(),
        }
    }

    /// The policy called `name`.
    pub fn from_name(name: &str) -> Option<PolicyName> {
        PolicyName::all().find(|p| p.name() == name)
    }

    /// The environment switches of an episode it flies.
    pub fn options(self) -> EnvOptions {
        match self {
            PolicyName::Rule(m) => m.options(),
            PolicyName::Learned(l) => l.env_options(),
        }
    }

    /// Whether workers can fly it, each UAV from its own observation (every rule-based method,
    /// and the decentralised learners).
    pub fn decentralised(self) -> bool {
        match self {
            PolicyName::Rule(_) => true,
            PolicyName::Learned(l) => l.decentralised(),
        }
    }

    /// How the paper writes it (`MADDPG-Fine`, `Greedy-Fine`), and the short form under a
    /// figure's bar (`MADDPG`, `Greedy`).
    fn labels(self) -> (&'static str, &'static str) {
        match self {
            PolicyName::Learned(Learner::Maddpg) => ("MADDPG-Fine", "MADDPG"),
            PolicyName::Learned(Learner::Iql) => ("IQL", "IQL"),
            PolicyName::Learned(Learner::Cddpg) => ("Centralized-DDPG", "C-DDPG"),
            PolicyName::Learned(Learner::Mappo) => ("MAPPO", "MAPPO"),
            PolicyName::Rule(Method::GreedyFine) => ("Greedy-Fine", "Greedy"),
            PolicyName::Rule(Method::GreedyCoop) => ("Greedy-Coop", "G-Coop"),
            PolicyName::Rule(Method::GreedyU0) => ("Greedy-U0", "G-U0"),
            PolicyName::Rule(Method::Auction) => ("SSI auction", "SSI"),
            PolicyName::Rule(Method::Planner) => ("Planner", "Plan"),
            PolicyName::Rule(Method::NoScreening) => ("no screening", "no-scr"),
            PolicyName::Rule(Method::NoFeedback) => ("no feedback", "no-fb"),
        }
    }

    /// Its name as the paper writes it: `MADDPG-Fine`, `Greedy-Fine`, `SSI auction`.
    pub fn label(self) -> &'static str {
        self.labels().0
    }

    /// Its label shortened to fit under a figure's bar: `MADDPG`, `Greedy`, `SSI`.
    pub fn short_label(self) -> &'static str {
        self.labels().1
    }

    /// Every name, comma-separated, for help texts and errors.
    pub fn names() -> String {
        PolicyName::all().map(PolicyName::name).collect::<Vec<_>>().join(", ")
    }

    /// The names of the policies a networked mission can be flown with.
    pub fn mission_names() -> String {
        PolicyName::all().filter(|p| p.decentralised()).map(PolicyName::name).collect::<Vec<_>>().join(", ")
    }
}

/// A name that is no policy; says which are.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown policy '{0}'; choose one of {names}", names = PolicyName::names())]
pub struct UnknownPolicy(pub String);

impl FromStr for PolicyName {
    type Err = UnknownPolicy;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        PolicyName::from_name(name).ok_or_else(|| UnknownPolicy(name.to_string()))
    }
}

impl TryFrom<String> for PolicyName {
    type Error = UnknownPolicy;

    fn try_from(name: String) -> Result<Self, UnknownPolicy> {
        PolicyName::from_name(&name).ok_or(UnknownPolicy(name))
    }
}

impl fmt::Display for PolicyName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.name())
    }
}

impl fmt::Display for Learner {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.name())
    }
}

impl Serialize for Learner {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Learner {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        let names: Vec<&str> = Learner::ALL.iter().map(|l| l.name()).collect();
        Learner::from_name(&name).ok_or_else(|| {
            serde::de::Error::custom(format!("unknown learner '{name}'; choose one of {}", names.join(", ")))
        })
    }
}

impl Serialize for PolicyName {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for PolicyName {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        name.parse().map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_parses_back_to_its_policy() {
        for p in PolicyName::all() {
            assert_eq!(p.name().parse::<PolicyName>(), Ok(p));
            assert_eq!(serde_json::to_string(&p).unwrap(), format!("\"{p}\""));
        }
        for l in Learner::ALL {
            assert_eq!(serde_json::from_value::<Learner>(serde_json::to_value(l).unwrap()).unwrap(), l);
        }
        let e = serde_json::from_str::<Learner>(r#""ppo""#).unwrap_err().to_string();
        assert!(e.contains("unknown learner 'ppo'; choose one of maddpg, iql, cddpg, mappo"), "{e}");
        assert_eq!(PolicyName::all().count(), Method::ALL.len() + Learner::ALL.len());
        assert_eq!(PolicyName::default().name(), "greedy-fine");
    }

    #[test]
    fn an_unknown_name_lists_the_known_ones_and_cddpg_flies_in_process_only() {
        let e = "greedy".parse::<PolicyName>().unwrap_err().to_string();
        assert!(e.contains("'greedy'") && e.contains("greedy-fine") && e.contains("cddpg"), "{e}");
        assert!(!PolicyName::mission_names().contains("cddpg"));
        assert!(PolicyName::mission_names().contains("maddpg"));
        assert!(PolicyName::Learned(Learner::Cddpg).options().control_uplink);
    }
}
