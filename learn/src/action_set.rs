//! The discretised action set IQL learns and acts over: every discrete head's choices × a move
//! among the 26 unit directions of the 3×3×3 grid and "hold". Execution uses it as much as
//! training does, so it lives apart from the learner ([`crate::iql`]).

use crate::env::ActionSpec;

/// The discretised action set: every discrete head's choices × a move among the 26 unit
/// directions of the 3×3×3 grid (normalised) and "hold", at full speed.
#[derive(Clone, Debug)]
pub struct IqlActions {
    /// The continuous-action shape it covers.
    pub(crate) spec: ActionSpec,
    /// Move directions (the first is hold).
    moves: Vec<[f32; 3]>,
}

impl IqlActions {
    /// The set for `spec` (continuous part of width 3, or none).
    pub fn new(spec: ActionSpec) -> Self {
        let mut moves = vec![[0.0; 3]];
        if spec.continuous == 3 {
            for x in -1i8..=1 {
                for y in -1i8..=1 {
                    for z in -1i8..=1 {
                        if (x, y, z) != (0, 0, 0) {
                            let v = [f32::from(x), f32::from(y), f32::from(z)];
                            let norm = v.iter().map(|c| c * c).sum::<f32>().sqrt();
                            moves.push(v.map(|c| c / norm));
                        }
                    }
                }
            }
        }
        IqlActions { spec, moves }
    }

    /// Number of discrete actions.
    pub fn len(&self) -> usize {
        self.spec.discrete.iter().product::<usize>() * self.moves.len()
    }

    /// True if there is no action (never, for a valid spec).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The index of the action closest to `a` (same heads, nearest move direction).
    pub fn nearest(&self, a: &[f32]) -> usize {
        let mut k = 0;
        let mut stride = self.moves.len();
        for (o, n) in self.spec.heads() {
            k += argmax(&a[o..o + n]) * stride;
            stride *= n;
        }
        let c = self.spec.continuous_offset();
        let mv = if self.spec.continuous == 3 {
            let m = &a[c..c + 3];
            let speed = m.iter().map(|x| x * x).sum::<f32>().sqrt();
            if speed < 0.5 {
                0
            } else {
                let score: Vec<f32> = self.moves.iter().map(|d| d.iter().zip(m).map(|(p, q)| p * q).sum()).collect();
                argmax(&score)
            }
        } else {
            0
        };
        k + mv
    }

    /// The action vector (shape `spec`) of action index `k`.
    pub fn vector(&self, k: usize) -> Vec<f32> {
        let mut a = vec![0.0; self.spec.dim()];
        let (mut rest, mv) = (k / self.moves.len(), k % self.moves.len());
        for (o, n) in self.spec.heads() {
            a[o + rest % n] = 1.0;
            rest /= n;
        }
        let c = self.spec.continuous_offset();
        if self.spec.continuous == 3 {
            a[c..c + 3].copy_from_slice(&self.moves[mv]);
        }
        a
    }
}

/// Index of the largest value.
pub(crate) fn argmax(x: &[f32]) -> usize {
    x.iter().enumerate().fold(0, |best, (k, v)| if *v > x[best] { k } else { best })
}
