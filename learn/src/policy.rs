//! A trained policy for execution, as plain forward passes, saved as safetensors with what it
//! was trained on. MADDPG-Fine runs one actor per UAV on that UAV's own observation
//! (decentralised), sampled as it was trained (`policy_head::execute`); IQL one Q-network per UAV, greedy over its discretised actions
//! (decentralised); Centralized-DDPG one actor on the joint observation (centralised: it needs
//! every UAV's state each step, which its evaluation counts as uplink); MAPPO one actor shared by
//! every UAV, its mode (`policy_head::mode`). It implements core's
//! [`Policy`], so evaluation, missions and workers run it like Greedy-Fine.

use std::collections::HashMap;
use std::path::Path;

use kestrel_core::Action;
use kestrel_core::observation::{FEATURES, LocalObservation};
use kestrel_core::policy::Policy;
use kestrel_core::policy_name::Learner;
use serde::{Deserialize, Serialize};

use crate::action_codec::decode_action;
use crate::action_set::IqlActions;
use crate::checkpoint;
use crate::env::ActionSpec;
use crate::error::{LearnError, Result};
use crate::nn::MlpSnapshot;
use crate::policy_head;
use crate::residual;

/// What a policy file says about itself.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PolicyInfo {
    /// Algorithm that trained it (`maddpg`, `iql`, `cddpg`, `mappo`).
    pub algo: String,
    /// Scenario it was trained on.
    pub scenario: String,
    /// Training seed.
    pub seed: u64,
    /// Training episodes.
    pub episodes: u64,
    /// Environment steps of training.
    pub steps: u64,
    /// Wall time of training, seconds.
    pub wall_s: f64,
    /// Width of one UAV's observation.
    pub obs_dim: usize,
    /// UAVs it was trained for.
    pub n_agents: usize,
    /// Discrete heads of one UAV's action.
    pub discrete: Vec<usize>,
    /// Standard deviation of the Gaussian on the move head when executing (the training
    /// noise; 0 for IQL and files from before it was recorded), see `policy_head::execute`.
    #[serde(default)]
    pub move_noise_std: f64,
    /// Continuous width of one UAV's action.
    pub continuous: usize,
    /// Its score on the validation missions when the run selected it (None: the run's last
    /// policy, not selected; see [`crate::validation`]).
    #[serde(default)]
    pub validation: Option<crate::validation::Score>,
    /// Each validation mission's completion time at that selection, so a resumed run gates the
    /// next checkpoint against the same missions ([`crate::validation::beats`]; empty in files from
    /// before they were recorded).
    #[serde(default)]
    pub validation_times: Vec<f64>,
    /// A residual on Greedy-Coop (`crate::residual`): each observation carries the rule's
    /// prior after the local features, the networks' outputs are added to it, and the
    /// actor-critics execute their mode (false: the networks alone).
    #[serde(default)]
    pub residual: bool,
}

impl PolicyInfo {
    /// One UAV's action shape.
    pub fn spec(&self) -> ActionSpec {
        ActionSpec { discrete: self.discrete.clone(), continuous: self.continuous }
    }
}

/// How the networks turn observations into actions.
#[derive(Clone, Debug)]
pub enum Executor {
    /// One actor per UAV on its own observation (MADDPG-Fine).
    Actors(Vec<MlpSnapshot>),
    /// One Q-network per UAV, greedy over the discretised actions (IQL).
    QNetworks(Vec<MlpSnapshot>),
    /// One actor on the joint observation (Centralized-DDPG).
    Joint(MlpSnapshot),
    /// One actor shared by every UAV on its own observation, executing its mode (MAPPO).
    Shared(MlpSnapshot),
}

impl Executor {
    fn kind(&self) -> &'static str {
        match self {
            Executor::Actors(_) => "actors",
            Executor::QNetworks(_) => "q_networks",
            Executor::Joint(_) => "joint",
            Executor::Shared(_) => "shared",
        }
    }

    fn nets(&self) -> Vec<&MlpSnapshot> {
        match self {
            Executor::Actors(v) | Executor::QNetworks(v) => v.iter().collect(),
            Executor::Joint(a) | Executor::Shared(a) => vec![a],
        }
    }
}

/// A trained policy.
#[derive(Clone, Debug)]
pub struct LearnedPolicy {
    /// Provenance and shapes.
    info: PolicyInfo,
    /// The networks.
    executor: Executor,
    /// IQL's action set (empty for the others).
    iql_actions: IqlActions,
    /// Scratch joint feature vector.
    features: Vec<f32>,
}

fn mismatch(reason: String) -> LearnError {
    LearnError::Mismatch { field: "policy", reason }
}

impl LearnedPolicy {
    /// Networks with their provenance, checked against the shapes `info` names.
    pub fn new(info: PolicyInfo, executor: Executor) -> Result<Self> {
        let spec = info.spec();
        let iql_actions = IqlActions::new(spec.clone());
        let (input, output) = match &executor {
            Executor::Actors(_) | Executor::Shared(_) => (info.obs_dim, spec.dim()),
            Executor::QNetworks(_) => (info.obs_dim, iql_actions.len()),
            Executor::Joint(_) => (info.n_agents * info.obs_dim, info.n_agents * spec.dim()),
        };
        let nets = executor.nets();
        if nets.is_empty() {
            return Err(mismatch("a policy needs at least one network".into()));
        }
        for net in nets {
            if net.input_dim() != input || net.output_dim() != output {
                return Err(mismatch(format!(
                    "a network maps {} inputs to {} outputs; this policy needs {input} to {output}",
                    net.input_dim(),
                    net.output_dim()
                )));
            }
        }
        Ok(LearnedPolicy { features: vec![0.0; info.n_agents.max(1) * info.obs_dim], info, executor, iql_actions })
    }

    /// Provenance and shapes.
    pub fn info(&self) -> &PolicyInfo {
        &self.info
    }

    /// Record how the policy flew the validation missions ([`PolicyInfo::validation`]).
    pub fn set_validation(&mut self, flown: &crate::validation::Flown) {
        self.info.validation = Some(flown.score);
        self.info.validation_times = flown.completion_times.clone();
    }

    /// The networks.
    pub fn executor(&self) -> &Executor {
        &self.executor
    }

    /// Write the policy file.
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut tensors = HashMap::new();
        let nets = self.executor.nets();
        for (i, net) in nets.iter().enumerate() {
            net.named_tensors(&format!("net{i}"), &mut tensors)?;
        }
        let meta = serde_json::json!({ "policy": self.info, "kind": self.executor.kind(), "nets": nets.len() });
        checkpoint::write(path, &tensors, &meta)
    }

    /// Read a policy file written by [`Self::save`].
    pub fn load(path: &Path) -> Result<Self> {
        let (tensors, meta) = checkpoint::read(path)?;
        let bad = |reason: String| LearnError::Checkpoint { path: path.to_path_buf(), reason };
        let info: PolicyInfo =
            serde_json::from_value(meta["policy"].clone()).map_err(|e| bad(format!("not a policy file: {e}")))?;
        let count = meta["nets"].as_u64().ok_or_else(|| bad("no network count".into()))?;
        let nets =
            (0..count).map(|i| MlpSnapshot::from_named(&format!("net{i}"), &tensors)).collect::<Result<Vec<_>>>()?;
        let executor = match meta["kind"].as_str() {
            Some("actors") => Executor::Actors(nets),
            Some("q_networks") => Executor::QNetworks(nets),
            Some("joint") => Executor::Joint(nets.into_iter().next().ok_or_else(|| bad("no network".into()))?),
            Some("shared") => Executor::Shared(nets.into_iter().next().ok_or_else(|| bad("no network".into()))?),
            other => return Err(bad(format!("unknown policy kind {other:?}"))),
        };
        LearnedPolicy::new(info, executor)
    }

    /// Read a policy file that flies inspection missions: [`Self::load`], then checked to take
    /// this build's local observation (a file from a build with other features is refused).
    pub fn load_for_missions(path: &Path) -> Result<Self> {
        let policy = Self::load(path)?;
        let want = policy.mission_obs_dim();
        if policy.info.obs_dim != want {
            return Err(mismatch(format!(
                "{} was trained on {}-wide observations ({}); this build's local observation has {want} values",
                path.display(),
                policy.info.obs_dim,
                policy.info.scenario
            )));
        }
        Ok(policy)
    }

    /// Width of one UAV's observation on a mission: the local features, then the rule's prior
    /// for a residual policy.
    fn mission_obs_dim(&self) -> usize {
        residual::observation_width(self.info.residual)
    }

    /// One UAV's action from its action vector: a residual's corrects the rule's move.
    fn decode(&self, v: &[f32], o: &LocalObservation) -> Action {
        if self.info.residual { residual::decode(v, o) } else { decode_action(v, o) }
    }

    /// One UAV's observation as this policy reads it, into `out` ([`Self::mission_obs_dim`] values).
    fn write_observation(&self, o: &LocalObservation, out: &mut [f32]) {
        o.write_features(o.space_scale, &mut out[..FEATURES]);
        if self.info.residual {
            residual::write_rule_prior(o, &mut out[FEATURES..]);
        }
    }

    /// UAV `i`'s action vector from its own features, for decentralised executors (None for a
    /// joint actor). UAV i of a fleet larger than the one trained uses network i mod N.
    fn own_action(&self, i: usize, features: &[f32]) -> Option<Vec<f32>> {
        let spec = self.info.spec();
        match &self.executor {
            Executor::Actors(actors) => {
                let mut raw = actors[i % actors.len()].forward(features);
                Some(if self.info.residual {
                    residual::add(&spec, &mut raw, features);
                    policy_head::act::<rand_chacha::ChaCha8Rng>(&spec, &raw, policy_head::Sampling::Greedy)
                } else {
                    policy_head::execute(&spec, &raw, features, i, self.info.move_noise_std)
                })
            }
            Executor::QNetworks(nets) => {
                let mut q = nets[i % nets.len()].forward(features);
                if self.info.residual {
                    residual::add_q_bonus(&mut q, &self.iql_actions, features);
                }
                let best = q.iter().enumerate().fold(0, |b, (k, v)| if *v > q[b] { k } else { b });
                Some(self.iql_actions.vector(best))
            }
            Executor::Shared(actor) => {
                let mut raw = actor.forward(features);
                if self.info.residual {
                    residual::add(&spec, &mut raw, features);
                }
                Some(policy_head::mode(&spec, &raw))
            }
            Executor::Joint(_) => None,
        }
    }

    /// The joint action vector (agent-major) for the joint feature vector, without exploration.
    pub fn act_features(&self, joint_features: &[f32]) -> Vec<f32> {
        match &self.executor {
            Executor::Joint(actor) => {
                let (spec, mut raw) = (self.info.spec(), actor.forward(joint_features));
                if self.info.residual {
                    residual::add_joint(&spec, &mut raw, joint_features);
                    return policy_head::joint_action(&spec, &raw, None);
                }
                let mut rng = policy_head::observation_rng(joint_features, 0);
                let noise = policy_head::Exploration::sample(self.info.move_noise_std);
                policy_head::joint_action(&spec, &raw, Some((&mut rng, noise)))
            }
            _ => joint_features
                .chunks_exact(self.info.obs_dim)
                .enumerate()
                .flat_map(|(i, o)| self.own_action(i, o).unwrap_or_default())
                .collect(),
        }
    }

    /// Whether each UAV acts on its own observation alone (MADDPG-Fine, IQL), so a worker can
    /// fly any subset of the fleet; a joint actor (Centralized-DDPG) needs every observation.
    pub fn decentralised(&self) -> bool {
        !matches!(self.executor, Executor::Joint(_))
    }

    /// UAV `uav`'s action from its local observation only (decentralised execution); None for
    /// a joint actor.
    pub fn act_uav(&mut self, uav: usize, o: &LocalObservation) -> Option<Action> {
        let mut features = std::mem::take(&mut self.features);
        features.clear();
        features.resize(self.mission_obs_dim(), 0.0);
        self.write_observation(o, &mut features);
        let action = self.own_action(uav, &features).map(|v| self.decode(&v, o));
        self.features = features;
        action
    }
}

/// The learned policies of a folder in the shipped layout (`<algo>-<scenario>.safetensors`),
/// for picking one per mission by its fleet size.
#[derive(Clone, Debug, Default)]
pub struct PolicyLibrary {
    /// Every policy that loaded, with its file.
    policies: Vec<(std::path::PathBuf, LearnedPolicy)>,
}

impl PolicyLibrary {
    /// Loads every `*.safetensors` policy in `dir` that flies missions; files that do not load
    /// are skipped with a warning (a missing folder is an empty library).
    pub fn load(dir: &Path) -> Self {
        let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(dir)
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e == "safetensors"))
            .collect();
        files.sort();
        let policies = files
            .into_iter()
            .filter_map(|path| match LearnedPolicy::load_for_missions(&path) {
                Ok(p) => Some((path, p)),
                Err(e) => {
                    tracing::warn!(file = %path.display(), error = %e, "skipping a policy file");
                    None
                }
            })
            .collect();
        PolicyLibrary { policies }
    }

    /// Algorithms with a decentralised policy here, each once, in file order.
    pub fn decentralised_algos(&self) -> Vec<String> {
        let mut algos: Vec<String> = Vec::new();
        for (_, p) in self.policies.iter().filter(|(_, p)| p.decentralised()) {
            if !algos.contains(&p.info.algo) {
                algos.push(p.info.algo.clone());
            }
        }
        algos
    }

    /// `learner`'s policy trained for a fleet of `fleet` UAVs, else the one trained for the
    /// largest fleet; with its file.
    pub fn pick(&self, learner: Learner, fleet: usize) -> Option<(&Path, &LearnedPolicy)> {
        let of_algo = self.policies.iter().filter(|(_, p)| p.info.algo == learner.name());
        of_algo
            .clone()
            .find(|(_, p)| p.info.n_agents == fleet)
            .or_else(|| of_algo.max_by_key(|(_, p)| p.info.n_agents))
            .map(|(path, p)| (path.as_path(), p))
    }
}

impl Policy for LearnedPolicy {
    fn name(&self) -> &str {
        &self.info.algo
    }

    fn act(&mut self, observations: &[LocalObservation], actions: &mut [Action]) {
        let mut features = std::mem::take(&mut self.features);
        features.clear();
        // A joint actor takes exactly the fleet it was trained for: missing UAVs read as zeros,
        // extra ones hold position.
        let slots = match self.executor {
            Executor::Joint(_) => self.info.n_agents,
            _ => observations.len(),
        };
        let width = self.mission_obs_dim();
        features.resize(slots * width, 0.0);
        for (o, chunk) in observations.iter().zip(features.chunks_mut(width)) {
            self.write_observation(o, chunk);
        }
        let d = self.info.spec().dim();
        let joint = self.act_features(&features);
        actions.iter_mut().for_each(|a| *a = Action::default());
        for ((o, a), v) in observations.iter().zip(actions.iter_mut()).zip(joint.chunks_exact(d)) {
            *a = self.decode(v, o);
        }
        self.features = features;
    }
}
