//! kestrel-core: the world model of cooperative multi-UAV inspection, pure and deterministic.
//! No I/O, no async, no clock: the same mission and seed give the same episode, bit for bit.
//!
//! # Layout
//!
//! - [`mission`]: the mission spec, the JSON document `kestrel eval --mission` and `POST /missions` take.
//! - [`geo`]: the local frame's WGS84 origin, local positions to latitude, longitude, height and back.
//! - [`validation`]: checks a spec; each error names its field.
//! - [`preset`]: seeded generators for `small`, `medium`, `paper-default` and `paper-hard`.
//! - [`defect`]: the defect categories.
//! - [`sphere`]: sphere mapping, element geometry and the projection F(p, d) (eq 5-7).
//! - [`imaging`]: Q_fine, Q_shot, the bandwidth factor g, Q_eff and Q_final (eq 8-12).
//! - `kinematics`: moves under a speed limit, separation and keep-out spheres (eq 14).
//! - `energy`: the energy books of a UAV (eq 3, 15).
//! - `wind`: the mean wind at a height and the Dryden gusts each UAV flies through.
//! - `occlusion`: whether another task point's sphere stands in a line of sight.
//! - `bandwidth`: sharing the uplink among UAVs uploading in one step (eq 19).
//! - [`screening`]: the `Screener` trait, c_coarse and the adaptive threshold (eq 10).
//! - [`surrogate`]: the training-time screener, sampling the real detector's measured scores.
//! - `feedback`: the closed loop at U0: weight updates and the fine-task priority queue.
//! - [`allocation`]: the replaceable strategy that hands task points to idle UAVs.
//! - [`plan`]: the ceiling (a lower bound on completion time) and the planner's routing: survey
//!   paths, the fleet's routes (vrp-core) and insertion of view slots as suspects arrive.
//! - [`action`], [`observation`], `reward`: the composite action, the local state's five groups,
//!   and the reward (eq 20-23).
//! - [`env`](mod@env): the multi-agent environment that ties them together.
//! - [`metrics`]: what an episode achieved and cost.
//! - [`policy`]: the `Policy` trait and the rule-based policies (Greedy-Fine).
//! - [`policy_name`]: which policy flies, by name: a rule-based method or a learner.
//! - [`eval`] and [`stats`]: evaluation over seeds with means and 95% intervals.
//! - [`train`]: a training run as a job asks for it (the learners are kestrel-learn's).
//! - [`job`]: one request type for every job kind U0 queues and a worker runs.

pub mod action;
pub mod allocation;
mod auction;
mod bandwidth;
pub mod defect;
mod energy;
pub mod env;
pub mod eval;
mod feedback;
pub mod geo;
pub mod imaging;
pub mod job;
mod kinematics;
pub mod metrics;
pub mod mission;
pub mod observation;
mod occlusion;
pub mod plan;
pub mod policy;
pub mod policy_name;
pub mod preset;
mod reward;
pub mod screening;
mod spec_error;
pub mod sphere;
pub mod stats;
pub mod surrogate;
pub mod train;
pub mod validation;
mod vector;
mod wind;

pub use action::{Action, Coop, Shoot};
pub use env::{EnvOptions, Environment};
pub use mission::{MissionSpec, Vec3};
pub use preset::Preset;
