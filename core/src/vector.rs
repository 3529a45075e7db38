//! The one vector type of the model.

use nalgebra::Vector3;

/// A point or direction in world coordinates (x east, y north, z up).
pub type Vec3 = Vector3<f64>;
