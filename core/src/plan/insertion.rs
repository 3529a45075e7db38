//! Cheapest insertion of a stop into the fleet's routes, deadlines kept: the planner's on-line
//! step, run as suspects arrive. Each route is timed once; inserting at a place then costs a
//! constant (the time the stop adds, checked against the least slack of the deadlines after it),
//! so one insertion is linear in the length of all routes.

use crate::plan::flight;
use crate::vector::Vec3;

/// One stop of a route as the timing sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leg {
    /// Where it is served (a viewpoint), or the centre of a task point for a survey not yet laid out.
    pub at: Vec3,
    /// How far from `at` the flight in and out ends: the viewpoints' distance from the centre for
    /// a survey not yet laid out, 0 for a viewpoint.
    pub radius: f64,
    /// The task point the flight to it goes round.
    pub around: Option<Vec3>,
    /// Steps spent there after arriving (a fine view's hold; a whole survey's flight).
    pub service: u32,
    /// Whether it is shot at the fine focal length: changing the camera takes a step of its own
    /// when the flight there takes only one.
    pub fine: bool,
    /// Steps from now by which it must be done, if it has a deadline.
    pub deadline: Option<u32>,
    /// It ends in a fine image sent over the shared uplink in the step it is done.
    pub uploads: bool,
}

/// Where a UAV's route begins.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Start {
    /// Where it will be when free.
    pub at: Vec3,
    /// Steps until it is free there.
    pub ready: u32,
    /// Its camera is at the fine focal length then.
    pub fine: bool,
    /// It sends a fine image when it is free (it is flying or exposing one now).
    pub uploads: bool,
}

/// Fine images each step will send over the shared uplink, as the routes are timed: more than
/// `cap` at once and U0 gets them degraded below Q_th (eq 9), and UAVs that retake them together
/// may keep failing together.
#[derive(Clone, Debug, Default)]
pub struct Uplink {
    /// Most fine images one step may send.
    pub cap: u32,
    /// Images planned per step from now.
    pub per_step: Vec<u32>,
}

impl Uplink {
    /// The uploads of every route.
    pub fn count(cap: u32, routes: &[(Start, &[Leg], &Timed)]) -> Self {
        let mut u = Uplink { cap, per_step: Vec::new() };
        for (start, legs, timed) in routes {
            if start.uploads {
                u.add(start.ready);
            }
            for (leg, &done) in legs.iter().zip(&timed.done) {
                if leg.uploads {
                    u.add(done);
                }
            }
        }
        u
    }

    fn add(&mut self, t: u32) {
        let t = t as usize;
        if self.per_step.len() <= t {
            self.per_step.resize(t + 1, 0);
        }
        self.per_step[t] += 1;
    }

    /// Whether one more image may go up `t` steps from now.
    fn room(&self, t: u32) -> bool {
        self.per_step.get(t as usize).is_none_or(|&n| n < self.cap)
    }
}

/// Steps of slack every deadline keeps in a plan: the flight round other UAVs and a retaken
/// view cost steps the timing does not see.
pub const MARGIN: u32 = 2;

/// The last place `leg` may go in `legs`. A leg with a deadline goes among the legs with
/// deadlines at the head of the route, before any survey stop: a UAV serves its view slots
/// before it resumes surveying, so what the deadlines depend on is timed exactly. A leg without
/// one goes anywhere.
fn last_place(legs: &[Leg], leg: &Leg) -> usize {
    if leg.deadline.is_none() {
        return legs.len();
    }
    legs.iter().position(|l| l.deadline.is_none()).unwrap_or(legs.len())
}

/// Steps from leg (or start) `a` to leg `b`: at least one, since a UAV shoots once a step, and
/// two when the camera must change first.
fn hop(a_at: Vec3, a_radius: f64, a_fine: bool, b: &Leg, reach: f64) -> u32 {
    let metres = (flight::distance(a_at, b.at, b.around) - a_radius - b.radius).max(0.0);
    flight::steps(metres, reach).max(1 + u32::from(a_fine != b.fine))
}

/// A route timed: when each leg is done, and the least slack of the deadlines from each leg on.
#[derive(Clone, Debug, Default)]
pub struct Timed {
    /// Steps from now at which leg k is done.
    pub done: Vec<u32>,
    /// `slack[k]`: the least (deadline - done) over legs k.. that have deadlines (i64::MAX if none);
    /// one longer than the route, ending in i64::MAX.
    pub slack: Vec<i64>,
}

/// Times `legs` flown from `start` at `reach` metres a step.
pub fn time(start: &Start, legs: &[Leg], reach: f64) -> Timed {
    let mut done = Vec::with_capacity(legs.len());
    let (mut t, mut at, mut radius, mut fine) = (start.ready, start.at, 0.0, start.fine);
    for leg in legs {
        t = t.saturating_add(hop(at, radius, fine, leg, reach)).saturating_add(leg.service);
        done.push(t);
        (at, radius, fine) = (leg.at, leg.radius, leg.fine);
    }
    let mut slack = vec![i64::MAX; legs.len() + 1];
    for k in (0..legs.len()).rev() {
        let own = legs[k].deadline.map_or(i64::MAX, |d| i64::from(d) - i64::from(done[k]));
        slack[k] = own.min(slack[k + 1]);
    }
    Timed { done, slack }
}

/// `leg` placed at `pos` of a timed route: when it is done, and by how many steps every leg after
/// it is then late (`None` when it goes last).
fn placed(start: &Start, legs: &[Leg], timed: &Timed, pos: usize, leg: &Leg, reach: f64) -> (u32, Option<u32>) {
    let (prev_t, prev_at, prev_radius, prev_fine) = match pos.checked_sub(1) {
        None => (start.ready, start.at, 0.0, start.fine),
        Some(p) => (timed.done[p], legs[p].at, legs[p].radius, legs[p].fine),
    };
    let done = prev_t.saturating_add(hop(prev_at, prev_radius, prev_fine, leg, reach)).saturating_add(leg.service);
    let shift = legs.get(pos).map(|next| {
        let before = prev_t.saturating_add(hop(prev_at, prev_radius, prev_fine, next, reach));
        let after = done.saturating_add(hop(leg.at, leg.radius, leg.fine, next, reach));
        after.saturating_sub(before)
    });
    (done, shift)
}

/// The best place for `leg` in each route: (position, steps it adds, when the leg is done), the
/// fewest steps added first, then the earliest finish, then the lower position; `None` for a
/// route where no place keeps every deadline (ignored when `deadlines` is false).
pub fn best_per_route(
    routes: &[(Start, &[Leg], &Timed)],
    leg: &Leg,
    reach: f64,
    deadlines: bool,
    uplink: &Uplink,
) -> Vec<Option<(usize, u32, u32)>> {
    routes
        .iter()
        .map(|(start, legs, timed)| {
            let mut best: Option<(usize, u32, u32)> = None;
            for pos in 0..=last_place(legs, leg) {
                let (done, shift) = placed(start, legs, timed, pos, leg, reach);
                if deadlines && leg.deadline.is_some_and(|d| done.saturating_add(MARGIN) > d) {
                    continue;
                }
                if leg.uploads && !uplink.room(done) {
                    continue;
                }
                if deadlines && shift.is_some_and(|s| i64::from(s) + i64::from(MARGIN) > timed.slack[pos]) {
                    continue;
                }
                let prev_t = pos.checked_sub(1).map_or(start.ready, |p| timed.done[p]);
                let added = shift.unwrap_or(done.saturating_sub(prev_t));
                if best.is_none_or(|(_, a, d)| (added, done) < (a, d)) {
                    best = Some((pos, added, done));
                }
            }
            best
        })
        .collect()
}

/// The best place for `leg` among the routes: (route, position, steps it adds), as
/// [`best_per_route`] ranks them, the lower route breaking ties.
pub fn best(
    routes: &[(Start, &[Leg], &Timed)],
    leg: &Leg,
    reach: f64,
    deadlines: bool,
    uplink: &Uplink,
) -> Option<(usize, usize, u32)> {
    best_per_route(routes, leg, reach, deadlines, uplink)
        .into_iter()
        .enumerate()
        .filter_map(|(r, b)| b.map(|(pos, added, done)| (added, done, r, pos)))
        .min()
        .map(|(added, _, r, pos)| (r, pos, added))
}

/// One stop placed: which of the stops offered, in which route, at which position.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Choice {
    /// Index of the stop among those offered.
    pub stop: usize,
    /// The route it goes into.
    pub route: usize,
    /// Its position there.
    pub pos: usize,
}

/// How a leg ranks for [`choose`]: its regret, then the earlier deadline, then the fewer steps.
type RegretKey = (u32, std::cmp::Reverse<u32>, std::cmp::Reverse<u32>);

/// Which of `legs` to place next, and where, with every deadline kept. By regret (Potvin and
/// Rousseau 1993): the leg that would lose most by waiting, its second-best route adding the most
/// over its best (a leg only one route can take in time first), ties to the earlier deadline, then
/// the fewer steps added, then the earlier leg. Without `regret`, the first leg where it adds
/// least. `None` when no offered leg fits anywhere in time.
pub fn choose(
    routes: &[(Start, &[Leg], &Timed)],
    legs: &[Leg],
    reach: f64,
    uplink: &Uplink,
    regret: bool,
) -> Option<Choice> {
    let mut pick: Option<(RegretKey, Choice)> = None;
    for (k, leg) in legs.iter().enumerate().take(if regret { usize::MAX } else { 1 }) {
        let mut options: Vec<(u32, u32, usize, usize)> = best_per_route(routes, leg, reach, true, uplink)
            .into_iter()
            .enumerate()
            .filter_map(|(r, b)| b.map(|(pos, added, done)| (added, done, r, pos)))
            .collect();
        options.sort_unstable();
        let Some(&(added, _, route, pos)) = options.first() else { continue };
        let loss = options.get(1).map_or(u32::MAX, |o| o.0 - added);
        let key = (loss, std::cmp::Reverse(leg.deadline.unwrap_or(u32::MAX)), std::cmp::Reverse(added));
        if pick.is_none_or(|(best, _)| key > best) {
            pick = Some((key, Choice { stop: k, route, pos }));
        }
    }
    pick.map(|(_, c)| c)
}

/// Where `leg`, which no place can fit in time, misses its deadline by least without making
/// any other leg late: the place where it is done soonest among those that keep every other
/// deadline, else the last place it may go.
pub fn soonest(routes: &[(Start, &[Leg], &Timed)], leg: &Leg, reach: f64) -> Option<(usize, usize, u32)> {
    let mut best: Option<(u32, usize, usize)> = None;
    for (r, (start, legs, timed)) in routes.iter().enumerate() {
        for pos in 0..=last_place(legs, leg) {
            let (done, shift) = placed(start, legs, timed, pos, leg, reach);
            if shift.is_some_and(|s| i64::from(s) + i64::from(MARGIN) > timed.slack[pos]) {
                continue;
            }
            if best.is_none_or(|(d, _, _)| done < d) {
                best = Some((done, r, pos));
            }
        }
    }
    best.map(|(done, r, pos)| (r, pos, done)).or_else(|| {
        routes
            .iter()
            .enumerate()
            .min_by_key(|(_, (_, legs, _))| legs.len())
            .map(|(r, (_, legs, _))| (r, last_place(legs, leg), 0))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stop(x: f64, deadline: Option<u32>) -> Leg {
        Leg { at: Vec3::new(x, 0.0, 0.0), radius: 0.0, around: None, service: 1, fine: true, deadline, uploads: false }
    }

    fn start(x: f64) -> Start {
        Start { at: Vec3::new(x, 0.0, 0.0), ready: 0, fine: true, uploads: false }
    }

    #[test]
    fn a_stop_goes_where_it_adds_least_and_a_deadline_moves_it() {
        let a = vec![stop(30.0, None), stop(90.0, None)];
        let b: Vec<Leg> = Vec::new();
        let (sa, sb) = (start(0.0), start(300.0));
        let (ta, tb) = (time(&sa, &a, 15.0), time(&sb, &b, 15.0));
        // 2 steps to x=30 and a hold, then 4 steps and a hold.
        assert_eq!(ta.done, vec![3, 8]);
        let routes = [(sa, a.as_slice(), &ta), (sb, b.as_slice(), &tb)];
        // At x=60 it costs route 0 two steps and a hold between its stops.
        assert_eq!(best(&routes, &stop(60.0, None), 15.0, true, &Uplink::default()), Some((0, 1, 1 + 2 + 2 - 4)));
        // Due within 3 steps, only route 0's first place can make it... none can: x=60 is 4 steps
        // from 0. Route 1 at x=300 is 16 steps off. So no place keeps the deadline.
        assert_eq!(best(&routes, &stop(60.0, Some(3)), 15.0, true, &Uplink::default()), None);
        assert!(best(&routes, &stop(60.0, Some(3)), 15.0, false, &Uplink::default()).is_some());
        // A stop that would push a deadline of route 0 too late goes to route 1.
        let tight = vec![stop(30.0, None), stop(90.0, Some(8))];
        let tt = time(&sa, &tight, 15.0);
        let routes = [(sa, tight.as_slice(), &tt), (sb, b.as_slice(), &tb)];
        let (r, _, _) = best(&routes, &stop(60.0, None), 15.0, true, &Uplink::default()).unwrap();
        assert_eq!(r, 0, "appending after x=90 keeps the deadline");
        let (r, pos, _) = best(&routes, &stop(250.0, None), 15.0, true, &Uplink::default()).unwrap();
        assert_eq!((r, pos), (1, 0));
    }

    #[test]
    fn the_stop_only_one_route_can_serve_in_time_is_placed_first() {
        // Two stops near route 0's UAV; the urgent one fits only there, the other anywhere.
        let (sa, sb) = (start(0.0), start(60.0));
        let empty: Vec<Leg> = Vec::new();
        let (ta, tb) = (time(&sa, &empty, 15.0), time(&sb, &empty, 15.0));
        let routes = [(sa, empty.as_slice(), &ta), (sb, empty.as_slice(), &tb)];
        let legs = [stop(30.0, None), stop(10.0, Some(4))];
        let c = choose(&routes, &legs, 15.0, &Uplink::default(), true).unwrap();
        assert_eq!(c, Choice { stop: 1, route: 0, pos: 0 });
        // Without regret the first stop goes first.
        assert_eq!(choose(&routes, &legs, 15.0, &Uplink::default(), false).unwrap().stop, 0);
        // A full uplink in the step the urgent view would be done leaves it nowhere to go.
        let crowded = Uplink { cap: 1, per_step: vec![0, 0, 1, 1, 1] };
        let uploading = [Leg { uploads: true, ..stop(10.0, Some(4)) }];
        assert_eq!(choose(&routes, &uploading, 15.0, &crowded, true), None);
    }

    #[test]
    fn changing_the_camera_costs_a_step_when_the_flight_takes_one() {
        let coarse = Leg { fine: false, ..stop(10.0, None) };
        let t = time(&start(0.0), &[coarse], 15.0);
        assert_eq!(t.done, vec![2 + 1]);
        let t = time(&Start { fine: false, ..start(0.0) }, &[coarse], 15.0);
        assert_eq!(t.done, vec![1 + 1]);
    }
}
