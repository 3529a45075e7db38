//! The shortest survey of one task point: which of its coarse viewpoints to shoot from, and in
//! what order, so that every element still to capture is captured, starting where the UAV is
//! and ending towards where it goes next. Exact, by dynamic programming over the subsets of
//! viewpoints (a task point has 14), in flight steps with metres breaking ties.

use crate::plan::flight;
use crate::vector::Vec3;

/// Most viewpoints the exact search takes; a survey with more is ordered nearest first.
pub const MAX_EXACT: usize = 16;

/// One task point's survey as the planner sees it.
#[derive(Clone, Copy, Debug)]
pub struct Survey<'a> {
    /// The task point's centre, which the flight between its viewpoints goes round.
    pub centre: Vec3,
    /// Its coarse viewpoints.
    pub viewpoints: &'a [Vec3],
    /// What a shot from each viewpoint captures: a bitset over the task point's elements.
    pub coverage: &'a [Vec<u64>],
    /// Which viewpoints are used up already.
    pub used: &'a [bool],
    /// The elements still to capture: a bitset.
    pub uncaptured: &'a [u64],
    /// Metres a UAV flies in a step.
    pub step_reach: f64,
}

/// A planned survey: viewpoints in the order to shoot from them, and what flying it costs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SurveyPath {
    /// Viewpoint indices, in order.
    pub order: Vec<usize>,
    /// Steps from the start (or the first viewpoint) to the last viewpoint, and on to the exit.
    pub steps: u32,
    /// Metres of the same flight.
    pub metres: f64,
}

/// The shortest survey from `start` (or from whichever viewpoint is best, when `None`) that
/// captures everything `survey` still needs, with the flight on to `exit` counted when given.
pub fn plan(survey: &Survey<'_>, start: Option<Vec3>, exit: Option<Vec3>) -> SurveyPath {
    // Useful viewpoints: unused, and capturing something still needed.
    let useful: Vec<usize> = (0..survey.viewpoints.len())
        .filter(|&k| !survey.used[k] && overlaps(&survey.coverage[k], survey.uncaptured))
        .collect();
    if useful.is_empty() {
        return SurveyPath::default();
    }
    if useful.len() > MAX_EXACT {
        return nearest_first(survey, &useful, start, exit);
    }
    let m = useful.len();
    // Elements grouped by which useful viewpoints capture them: a survey is complete when every
    // group has one of its viewpoints shot.
    let mut groups: Vec<u32> = Vec::new();
    for (w, &need) in survey.uncaptured.iter().enumerate() {
        let mut bits = need;
        while bits != 0 {
            let b = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let mut g = 0u32;
            for (i, &k) in useful.iter().enumerate() {
                if survey.coverage[k].get(w).is_some_and(|c| c >> b & 1 == 1) {
                    g |= 1 << i;
                }
            }
            // Elements no viewpoint captures do not hold the survey up (it is done without them).
            if g != 0 && !groups.contains(&g) {
                groups.push(g);
            }
        }
    }
    let full = 1usize << m;
    // Costs as integers: steps in the high bits, quarter metres breaking ties in the low 16.
    let hop = |a: Vec3, b: Vec3| {
        let metres = flight::distance(a, b, Some(survey.centre));
        (flight::steps(metres, survey.step_reach) << 16).saturating_add((metres * 4.0).min(65_535.0) as u32)
    };
    // Every hop's cost once: between useful viewpoints, from the start, and on to the exit.
    let points: Vec<Vec3> = useful.iter().map(|&k| survey.viewpoints[k]).collect();
    let between: Vec<u32> =
        points.iter().flat_map(|&a| points.iter().map(move |&b| (a, b))).map(|(a, b)| hop(a, b)).collect();
    let first: Vec<u32> = points.iter().map(|&p| start.map_or(0, |s| hop(s, p))).collect();
    let out: Vec<u32> = points.iter().map(|&p| exit.map_or(0, |e| hop(p, e))).collect();
    // best[mask * m + last]: the cheapest flight that has shot the viewpoints in `mask`, ending at
    // `last`; parent: where it came from (mask << 8 | last).
    let mut best = vec![u32::MAX; full * m];
    let mut parent = vec![u32::MAX; full * m];
    let mut reached = vec![false; full];
    for i in 0..m {
        best[(1 << i) * m + i] = first[i];
        reached[1 << i] = true;
    }
    let mut finish: Option<(u32, usize, usize)> = None;
    for mask in 1..full {
        if !reached[mask] {
            continue;
        }
        // Which viewpoints still add something after the set `mask` has been shot.
        let open = groups.iter().filter(|&&g| g & mask as u32 == 0).fold(0u32, |a, &g| a | g);
        let mut lasts = mask as u32;
        while lasts != 0 {
            let last = lasts.trailing_zeros() as usize;
            lasts &= lasts - 1;
            let c = best[mask * m + last];
            if c == u32::MAX {
                continue;
            }
            if open == 0 {
                let total = c.saturating_add(out[last]);
                if finish.is_none_or(|(f, _, _)| total < f) {
                    finish = Some((total, mask, last));
                }
                continue;
            }
            let mut bits = open;
            while bits != 0 {
                let next = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let to_mask = mask | 1 << next;
                let to = to_mask * m + next;
                let c2 = c.saturating_add(between[last * m + next]);
                if c2 < best[to] {
                    best[to] = c2;
                    parent[to] = (mask as u32) << 8 | last as u32;
                    reached[to_mask] = true;
                }
            }
        }
    }
    let Some((_, mut mask, mut last)) = finish else { return nearest_first(survey, &useful, start, exit) };
    let mut order = Vec::new();
    loop {
        order.push(useful[last]);
        let p = parent[mask * m + last];
        if p == u32::MAX {
            break;
        }
        (mask, last) = ((p >> 8) as usize, (p & 0xff) as usize);
    }
    order.reverse();
    measured(survey, order, start, exit)
}

/// Viewpoints in the order the environment would pick them on its own (most new elements first,
/// then nearest), for surveys too large for the exact search.
fn nearest_first(survey: &Survey<'_>, useful: &[usize], start: Option<Vec3>, exit: Option<Vec3>) -> SurveyPath {
    let mut need = survey.uncaptured.to_vec();
    let mut at = start.unwrap_or(survey.viewpoints[useful[0]]);
    let mut left: Vec<usize> = useful.to_vec();
    let mut order = Vec::new();
    loop {
        let pick = left
            .iter()
            .enumerate()
            .map(|(i, &k)| (i, gain(&survey.coverage[k], &need), (survey.viewpoints[k] - at).norm_squared()))
            .filter(|&(_, g, _)| g > 0)
            .min_by(|a, b| b.1.cmp(&a.1).then(a.2.total_cmp(&b.2)));
        let Some((i, _, _)) = pick else { break };
        let k = left.remove(i);
        for (n, c) in need.iter_mut().zip(&survey.coverage[k]) {
            *n &= !c;
        }
        at = survey.viewpoints[k];
        order.push(k);
    }
    measured(survey, order, start, exit)
}

/// `order` with its flight steps and metres.
fn measured(survey: &Survey<'_>, order: Vec<usize>, start: Option<Vec3>, exit: Option<Vec3>) -> SurveyPath {
    let points: Vec<Vec3> = start.into_iter().chain(order.iter().map(|&k| survey.viewpoints[k])).chain(exit).collect();
    let (mut steps, mut metres) = (0u32, 0.0);
    for w in points.windows(2) {
        let d = flight::distance(w[0], w[1], Some(survey.centre));
        steps = steps.saturating_add(flight::steps(d, survey.step_reach));
        metres += d;
    }
    SurveyPath { order, steps, metres }
}

fn overlaps(a: &[u64], b: &[u64]) -> bool {
    a.iter().zip(b).any(|(x, y)| x & y != 0)
}

fn gain(a: &[u64], b: &[u64]) -> u32 {
    a.iter().zip(b).map(|(x, y)| (x & y).count_ones()).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Four viewpoints round a centre, each capturing its own quarter of 8 elements, and a fifth
    /// far off capturing everything the first two do.
    fn square() -> (Vec<Vec3>, Vec<Vec<u64>>) {
        let vps = vec![
            Vec3::new(20.0, 0.0, 0.0),
            Vec3::new(0.0, 20.0, 0.0),
            Vec3::new(-20.0, 0.0, 0.0),
            Vec3::new(0.0, -20.0, 0.0),
            Vec3::new(300.0, 300.0, 0.0),
        ];
        let cov = vec![vec![0b0000_0011], vec![0b0000_1100], vec![0b0011_0000], vec![0b1100_0000], vec![0b0000_1111]];
        (vps, cov)
    }

    #[test]
    fn the_exact_survey_goes_round_once_and_skips_what_adds_nothing() {
        let (vps, cov) = square();
        let used = vec![false; 5];
        let s = Survey {
            centre: Vec3::zeros(),
            viewpoints: &vps,
            coverage: &cov,
            used: &used,
            uncaptured: &[0xff],
            step_reach: 15.0,
        };
        let path = plan(&s, Some(Vec3::new(25.0, 0.0, 0.0)), None);
        // From next to viewpoint 0, once round: 0, 1, 2, 3 (or 0, 3, 2, 1), never the far one.
        assert_eq!(path.order.len(), 4, "{path:?}");
        assert_eq!(path.order[0], 0);
        assert_eq!(path.order[2], 2);
        assert!(!path.order.contains(&4));
        // Quarter arcs of radius 20 (31.4 m, 3 steps each) after a 5 m hop (1 step).
        assert_eq!(path.steps, 1 + 3 * 3);
        // What is captured already is not flown for.
        let done = plan(&Survey { uncaptured: &[0b1111_0000], ..s }, Some(Vec3::new(0.0, -25.0, 0.0)), None);
        assert_eq!(done.order, vec![3, 2]);
        let used = vec![true, false, true, false, false];
        let left = plan(&Survey { used: &used, ..s }, None, None);
        assert!(left.order.iter().all(|k| !used[*k]));
    }

    #[test]
    fn nearest_first_covers_what_the_exact_search_covers() {
        let (vps, cov) = square();
        let used = vec![false; 5];
        let s = Survey {
            centre: Vec3::zeros(),
            viewpoints: &vps,
            coverage: &cov,
            used: &used,
            uncaptured: &[0xff],
            step_reach: 15.0,
        };
        let greedy = nearest_first(&s, &[0, 1, 2, 3, 4], Some(Vec3::new(25.0, 0.0, 0.0)), None);
        let covered = greedy.order.iter().fold(0u64, |a, &k| a | cov[k][0]);
        assert_eq!(covered, 0xff);
        assert!(greedy.steps >= plan(&s, Some(Vec3::new(25.0, 0.0, 0.0)), None).steps);
    }
}
