//! Defect categories the screener knows (section 3.3: cracks, corrosion, loosening, deformation).

use serde::{Deserialize, Serialize};

/// A defect category, in the order of the screener's class outputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DefectClass {
    /// A crack; directional, so its orientation matters for imaging.
    Crack,
    /// Surface corrosion.
    Corrosion,
    /// A loose fastener or joint.
    Loosening,
    /// A bent or dented member.
    Deformation,
}

impl DefectClass {
    /// All classes, indexed as the screener's outputs are.
    pub const ALL: [DefectClass; 4] =
        [DefectClass::Crack, DefectClass::Corrosion, DefectClass::Loosening, DefectClass::Deformation];
    /// Number of classes K of eq 10.
    pub const COUNT: usize = 4;

    /// Position of this class in the screener's output vector.
    pub fn index(self) -> usize {
        self as usize
    }

    /// Stable lower-case name, as in JSON and metric names.
    pub fn name(self) -> &'static str {
        match self {
            DefectClass::Crack => "crack",
            DefectClass::Corrosion => "corrosion",
            DefectClass::Loosening => "loosening",
            DefectClass::Deformation => "deformation",
        }
    }

    /// The class of a [`DefectClass::name`], if it is one.
    pub fn from_name(name: &str) -> Option<DefectClass> {
        DefectClass::ALL.into_iter().find(|c| c.name() == name)
    }
}
