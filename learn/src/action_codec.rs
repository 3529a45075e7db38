//! The composite action as a learner's vector: shoot and coop as discrete heads of 3, move as a
//! velocity in [-1, 1]³ in the frame of the UAV's steering velocity to its viewpoint
//! ([`MoveFrame`]). The inspection environment decodes with it, and residual learners add to it.

use kestrel_core::observation::LocalObservation;
use kestrel_core::policy::steer;
use kestrel_core::{Action, Coop, Shoot, Vec3};

use crate::action_set::argmax;
use crate::env::ActionSpec;

/// Choices of a_shoot and a_coop.
const HEAD: usize = 3;

/// The composite action's shape: shoot (3), coop (3), move (3).
pub(crate) fn action_spec() -> ActionSpec {
    ActionSpec { discrete: vec![HEAD, HEAD], continuous: 3 }
}

/// The move head's frame (docs/model.md, "Learning"): axis 1 is the steering velocity to the
/// assigned viewpoint (the one Greedy-Fine flies, arriving exactly), axes 2 and 3 are unit
/// directions across it at full speed. Any velocity is reachable, as in a fixed frame, but
/// "go to the viewpoint" is a constant output (saturated along axis 1) instead of a function of
/// the offset.
#[derive(Clone, Copy, Debug)]
pub struct MoveFrame {
    /// Velocity of m = (1, 0, 0): `steer` to the target offset (shorter than the speed limit
    /// when the viewpoint is less than one step away, zero on it).
    toward: Vec3,
    /// Unit direction of axis 2, horizontal and across `toward`.
    side: Vec3,
    /// Unit direction of axis 3, across both.
    up: Vec3,
    /// The speed limit, the length of axes 2 and 3.
    speed: f64,
}

/// Move-head outputs at or beyond ± this count as ±1: a tanh head reaches 1 only in the
/// limit, and without this margin a learned actor could never land exactly on its viewpoint.
const SATURATION: f64 = 0.95;

/// Move-head outputs within ± this count as 0: a tanh head is never exactly 0 either, and a
/// residual sideways drift of millimetres keeps a UAV off the viewpoint it must image from.
const DEAD_ZONE: f64 = 0.05;

impl MoveFrame {
    /// The frame of a UAV from its local observation only.
    pub fn of(o: &LocalObservation) -> Self {
        let toward = steer(o, o.target_offset);
        let dir = toward.try_normalize(1e-9).or_else(|| o.target_offset.try_normalize(1e-9)).unwrap_or_else(Vec3::x);
        let side = dir.cross(&Vec3::z()).try_normalize(1e-6).unwrap_or_else(|| dir.cross(&Vec3::x()).normalize());
        MoveFrame { toward, side, up: side.cross(&dir), speed: o.max_speed }
    }

    /// The velocity of move-head output `m`, each coordinate in [-1, 1]: within ±`DEAD_ZONE`
    /// none, beyond ±`SATURATION` full scale, linear between.
    pub fn velocity(&self, m: [f64; 3]) -> Vec3 {
        let m = m.map(|x| x.signum() * ((x.abs() - DEAD_ZONE) / (SATURATION - DEAD_ZONE)).clamp(0.0, 1.0));
        self.toward * m[0] + (self.side * m[1] + self.up * m[2]) * self.speed
    }

    /// The move-head output of velocity `v`: 0 where a coordinate is 0, ±1 where it is full
    /// (so (1, 0, 0) for the steering velocity), between the thresholds where it is partial. A
    /// demonstration stored at a threshold itself would pull a cloned tanh head to just inside
    /// it (0.945: 0.5% short of the viewpoint every step, never landing); ±1 pulls it past.
    pub fn coordinates(&self, v: Vec3) -> [f64; 3] {
        let t = self.toward.norm_squared();
        let along = if t > 1e-12 { v.dot(&self.toward) / t } else { 0.0 };
        let rest = v - self.toward * along;
        let s = self.speed.max(1e-9);
        [along, rest.dot(&self.side) / s, rest.dot(&self.up) / s].map(|x| {
            let x = x.clamp(-1.0, 1.0);
            if x.abs() >= 1.0 - 1e-9 {
                x.signum()
            } else if x.abs() <= 1e-12 {
                0.0
            } else {
                x.signum() * (DEAD_ZONE + x.abs() * (SATURATION - DEAD_ZONE))
            }
        })
    }
}

/// The action vector (shape [`action_spec`]) of a UAV's [`Action`] taken at observation `o`:
/// one-hot heads, the move in `o`'s [`MoveFrame`].
pub(crate) fn encode_action(a: &Action, o: &LocalObservation) -> Vec<f32> {
    let mut v = vec![0.0; action_spec().dim()];
    v[a.shoot as usize] = 1.0;
    v[HEAD + a.coop as usize] = 1.0;
    for (k, m) in MoveFrame::of(o).coordinates(a.movement).into_iter().enumerate() {
        v[2 * HEAD + k] = m as f32;
    }
    v
}

/// One UAV's [`Action`] from its action vector (shape [`action_spec`]) at observation `o`.
pub(crate) fn decode_action(a: &[f32], o: &LocalObservation) -> Action {
    let m = &a[2 * HEAD..2 * HEAD + 3];
    Action {
        shoot: Shoot::from_index(argmax(&a[..HEAD])),
        coop: Coop::from_index(argmax(&a[HEAD..2 * HEAD])),
        movement: MoveFrame::of(o).velocity([m[0], m[1], m[2]].map(f64::from)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn observation(target: Vec3) -> LocalObservation {
        LocalObservation { target_offset: target, max_speed: 15.0, time_step: 1.0, ..Default::default() }
    }

    #[test]
    fn an_encoded_action_decodes_to_itself() {
        let o = observation(Vec3::new(100.0, 40.0, -20.0));
        let a = Action { shoot: Shoot::AdjustResolution, coop: Coop::Request, movement: Vec3::new(3.0, -10.0, 0.5) };
        let back = decode_action(&encode_action(&a, &o), &o);
        assert_eq!((back.shoot, back.coop), (a.shoot, a.coop));
        assert!((back.movement - a.movement).norm() < 1e-5, "{:?} vs {:?}", back.movement, a.movement);
    }

    #[test]
    fn greedy_fine_moves_are_the_frame_first_axis() {
        for target in
            [Vec3::new(300.0, -20.0, 5.0), Vec3::new(4.0, 3.0, 0.0), Vec3::new(0.0, 0.0, -50.0), Vec3::zeros()]
        {
            let o = observation(target);
            let greedy = steer(&o, o.target_offset);
            let m = MoveFrame::of(&o).coordinates(greedy);
            if target.norm() > 0.0 {
                assert!((m[0] - 1.0).abs() < 1e-9 && m[1].abs() < 1e-9 && m[2].abs() < 1e-9, "{target:?}: {m:?}");
            }
            for (full, drift) in [(SATURATION, 0.0), (0.99, DEAD_ZONE), (1.0, -0.01)] {
                let v = MoveFrame::of(&o).velocity([full, drift, -drift]);
                assert!((v - greedy).norm() < 1e-9, "{target:?}");
            }
        }
    }

    #[test]
    fn the_frame_axes_are_orthonormal_and_across_the_steering_direction() {
        let f = MoveFrame::of(&observation(Vec3::new(0.0, 0.0, 80.0)));
        assert!((f.side.norm() - 1.0).abs() < 1e-9 && (f.up.norm() - 1.0).abs() < 1e-9);
        assert!(
            f.side.dot(&f.up).abs() < 1e-9 && f.side.dot(&f.toward).abs() < 1e-9 && f.up.dot(&f.toward).abs() < 1e-9
        );
    }
}
