//! Planning and its ceiling: what the best mission could be, and a planner that flies close to it.
//!
//! # Layout
//!
//! - [`bound`]: a lower bound on a mission's completion time, valid for every policy that faces
//!   the given fine tasks.
//! - [`flight`]: how far and how many steps the greedy flight takes between two points.
//! - [`survey`]: the shortest survey of one task point over its coarse viewpoints (exact).
//! - [`solver`]: the fleet's routes over task points with vrp-core, minimising the makespan.
//! - [`insertion`]: the cheapest feasible place for a new stop in the fleet's routes.
//!
//! The planner service that flies these plans is `env/planner.rs` (`FineService::Planner`).

pub mod bound;
pub mod flight;
pub mod insertion;
pub mod solver;
pub mod survey;

pub use bound::{FineWork, LowerBound, lower_bound};
