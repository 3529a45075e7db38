//! The fleet's routes, solved by vrp-core (reinterpretcat/vrp): jobs with a place and a service
//! time, several vehicles with their own starts and open tours, and the makespan (the latest
//! finish over the fleet) as the objective, then the fleet's total time. vrp-core has no
//! makespan objective of its own, so `Makespan` is one, in its feature API.
//!
//! Every solve repeats exactly: vrp-core is patched for it (`vendor/vrp-core/KESTREL.md`), runs
//! the static heuristic for a fixed number of generations, and runs in a fresh one-thread pool
//! so its seeded generator starts from the same state.

use std::sync::Arc;

use vrp_core::models::common::TimeWindow;
use vrp_core::models::problem::{JobIdDimension, TravelTime};
use vrp_core::models::solution::Route;
use vrp_core::prelude::*;
use vrp_core::solver::get_static_heuristic;
use vrp_core::utils::Parallelism;

/// A routing problem in steps: every vehicle starts at time 0 at its own place and ends where
/// its last job does.
#[derive(Clone, Debug)]
pub struct Problem {
    /// Vehicles.
    pub vehicles: usize,
    /// Jobs, each with its service steps.
    pub service: Vec<f64>,
    /// Steps from vehicle v's start to job j: `start[v][j]`.
    pub start: Vec<Vec<f64>>,
    /// Steps from job a to job b: `travel[a][b]`.
    pub travel: Vec<Vec<f64>>,
}

/// Why no plan came out.
#[derive(Debug, thiserror::Error)]
#[error("vehicle routing: {0}")]
pub struct SolveError(String);

/// The routes: for each vehicle, the jobs it serves in order.
pub fn solve(problem: &Problem, generations: usize) -> Result<Vec<Vec<usize>>, SolveError> {
    if problem.service.is_empty() || problem.vehicles == 0 {
        return Ok(vec![Vec::new(); problem.vehicles]);
    }
    // A fresh pool per solve: vrp-core's repeatable generator is per thread, and rayon's global
    // pool would spread the search over threads in other states.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().map_err(|e| SolveError(e.to_string()))?;
    pool.install(|| solve_here(problem, generations)).map_err(|e| SolveError(e.to_string()))
}

fn solve_here(problem: &Problem, generations: usize) -> GenericResult<Vec<Vec<usize>>> {
    let (v, m) = (problem.vehicles, problem.service.len());
    // Locations: the vehicles' starts, then the jobs.
    let size = v + m;
    let mut durations = vec![0.0; size * size];
    for a in 0..v {
        for j in 0..m {
            durations[a * size + v + j] = problem.start[a][j];
        }
    }
    for a in 0..m {
        for b in 0..m {
            durations[(v + a) * size + v + b] = problem.travel[a][b];
        }
    }
    let transport: Arc<dyn TransportCost> = Arc::new(SimpleTransportCost::new(durations.clone(), durations)?);
    let goal = GoalContextBuilder::with_features(&[
        MinimizeUnassignedBuilder::new("min-unassigned").build()?,
        FeatureBuilder::default()
            .with_name("min-makespan")
            .with_objective(Makespan { transport: transport.clone() })
            .build()?,
        TransportFeatureBuilder::new("min-duration").set_transport_cost(transport.clone()).build_minimize_duration()?,
    ])?
    .build()?;
    let jobs = (0..m)
        .map(|j| {
            SingleBuilder::default()
                .id(&j.to_string())
                .location(v + j)?
                .duration(problem.service[j])?
                .times(vec![TimeWindow::max()])?
                .build_as_job()
        })
        .collect::<GenericResult<Vec<_>>>()?;
    let vehicles = (0..v)
        .map(|a| {
            VehicleBuilder::default()
                .id(&a.to_string())
                .add_detail(VehicleDetailBuilder::default().set_start_location(a).set_start_time(0.0).build()?)
                .build()
        })
        .collect::<GenericResult<Vec<_>>>()?;
    let problem_ = Arc::new(
        ProblemBuilder::default()
            .add_jobs(jobs.into_iter())
            .add_vehicles(vehicles.into_iter())
            .with_goal(goal)
            .with_transport_cost(transport)
            .with_logger(Arc::new(|_: &str| {}))
            .build()?,
    );
    let environment = Arc::new(Environment::new(
        Arc::new(DefaultRandom::new_repeatable()),
        None,
        Parallelism::new_with_cpus(1),
        Arc::new(|_: &str| {}),
        false,
    ));
    let config = VrpConfigBuilder::new(problem_.clone())
        .set_environment(environment.clone())
        .set_heuristic(Box::new(get_static_heuristic(problem_.clone(), environment)))
        .prebuild()?
        .with_max_generations(Some(generations))
        .build()?;
    let solution = Solver::new(problem_, config).solve()?;
    if !solution.unassigned.is_empty() {
        return Err(format!("{} jobs left unassigned", solution.unassigned.len()).into());
    }
    let mut routes = vec![Vec::new(); v];
    for route in &solution.routes {
        let Some(start) = route.tour.start() else { continue };
        let vehicle = start.place.location;
        for a in route.tour.all_activities() {
            if let Some(job) = &a.job {
                let id = job.dimens.get_job_id().and_then(|s| s.parse::<usize>().ok()).ok_or("a job without its id")?;
                routes[vehicle].push(id);
            }
        }
    }
    Ok(routes)
}

/// When a route's last job ends (its start, for an empty route): open tours end there.
fn route_end(route: &Route) -> Float {
    route.tour.end().map_or(0.0, |a| a.schedule.departure)
}

/// The makespan as a vrp-core objective: the latest end over the routes, and, for an insertion,
/// how much later its route then ends.
struct Makespan {
    /// The travel times, for an insertion's estimate.
    transport: Arc<dyn TransportCost>,
}

impl FeatureObjective for Makespan {
    fn fitness(&self, solution: &InsertionContext) -> Cost {
        solution.solution.routes.iter().map(|r| route_end(r.route())).fold(0.0, Float::max)
    }

    fn estimate(&self, move_ctx: &MoveContext<'_>) -> Cost {
        match move_ctx {
            MoveContext::Route { route_ctx, .. } => route_end(route_ctx.route()),
            MoveContext::Activity { route_ctx, activity_ctx, .. } => {
                let route = route_ctx.route();
                let (prev, target) = (activity_ctx.prev, activity_ctx.target);
                let leave = prev.schedule.departure;
                let arrive = leave
                    + self.transport.duration(
                        route,
                        prev.place.location,
                        target.place.location,
                        TravelTime::Departure(leave),
                    );
                let done = arrive.max(target.place.time.start) + target.place.duration;
                match activity_ctx.next {
                    None => (done - route_end(route)).max(0.0),
                    Some(next) => {
                        let at_next = done
                            + self.transport.duration(
                                route,
                                target.place.location,
                                next.place.location,
                                TravelTime::Departure(done),
                            );
                        (at_next - next.schedule.arrival).max(0.0)
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Jobs on a line at 0, 10, ..., 10(m-1); two vehicles at either end.
    fn line(m: usize) -> Problem {
        let xs: Vec<f64> = (0..m).map(|j| 10.0 * j as f64).collect();
        let starts = [-5.0, 10.0 * m as f64 - 5.0];
        Problem {
            vehicles: 2,
            service: vec![1.0; m],
            start: starts.iter().map(|s| xs.iter().map(|x| (x - s).abs()).collect()).collect(),
            travel: xs.iter().map(|a| xs.iter().map(|b| (a - b).abs()).collect()).collect(),
        }
    }

    #[test]
    fn two_vehicles_split_a_line_between_them_and_each_job_is_served_once() {
        let routes = solve(&line(10), 200).unwrap();
        let mut all: Vec<usize> = routes.iter().flatten().copied().collect();
        all.sort_unstable();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
        // Each vehicle takes the half next to it, in order along the line.
        assert_eq!(routes[0], vec![0, 1, 2, 3, 4]);
        assert_eq!(routes[1], vec![9, 8, 7, 6, 5]);
    }

    #[test]
    fn a_solve_repeats_exactly() {
        // Forty jobs on a pseudo-random field, seven vehicles: a paper-default-sized problem.
        let mut s = 7u64;
        let mut next = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 * 1000.0
        };
        let pts: Vec<(f64, f64)> = (0..47).map(|_| (next(), next())).collect();
        let d = |a: (f64, f64), b: (f64, f64)| ((a.0 - b.0).hypot(a.1 - b.1) / 15.0).ceil();
        let problem = Problem {
            vehicles: 7,
            service: (0..40).map(|j| 10.0 + (j % 5) as f64).collect(),
            start: pts[..7].iter().map(|&a| pts[7..].iter().map(|&b| d(a, b)).collect()).collect(),
            travel: pts[7..].iter().map(|&a| pts[7..].iter().map(|&b| d(a, b)).collect()).collect(),
        };
        let first = solve(&problem, 150).unwrap();
        assert_eq!(solve(&problem, 150).unwrap(), first);
    }
}
