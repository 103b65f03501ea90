//! Similarity transforms: `point_in_world = scale · (rotation · point_in_object) + translation`.

use nalgebra::{Point3, UnitQuaternion, Vector3};

/// A rotation, a uniform scale and a translation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity {
    pub scale: f64,
    pub rotation: UnitQuaternion<f64>,
    pub translation: Vector3<f64>,
}

impl Similarity {
    pub fn identity() -> Self {
        Self {
            scale: 1.0,
            rotation: UnitQuaternion::identity(),
            translation: Vector3::zeros(),
        }
    }

    pub fn apply(&self, point: [f64; 3]) -> [f64; 3] {
        let p = self.rotation * Point3::from(point).coords * self.scale + self.translation;
        [p.x, p.y, p.z]
    }

    /// Directions (normals) turn but do not scale or move.
    pub fn rotate(&self, direction: [f64; 3]) -> [f64; 3] {
        let d = self.rotation * Vector3::from(direction);
        [d.x, d.y, d.z]
    }

    /// `self ∘ other`: first `other`, then `self`.
    pub fn compose(&self, other: &Similarity) -> Similarity {
        Similarity {
            scale: self.scale * other.scale,
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation * self.scale + self.translation,
        }
    }

    pub fn inverse(&self) -> Similarity {
        let rotation = self.rotation.inverse();
        let scale = 1.0 / self.scale;
        Similarity {
            scale,
            rotation,
            translation: -(rotation * self.translation) * scale,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_undoes_and_compose_chains() {
        let a = Similarity {
            scale: 0.3,
            rotation: UnitQuaternion::from_euler_angles(0.1, -0.4, 1.2),
            translation: Vector3::new(0.5, -0.2, 0.1),
        };
        let b = Similarity {
            scale: 2.0,
            rotation: UnitQuaternion::from_euler_angles(-0.3, 0.2, 0.0),
            translation: Vector3::new(0.0, 1.0, -1.0),
        };
        let p = [0.1, 0.2, 0.3];
        let back = a.inverse().apply(a.apply(p));
        assert!((0..3).all(|i| (back[i] - p[i]).abs() < 1e-12));
        let chained = a.compose(&b).apply(p);
        let stepwise = a.apply(b.apply(p));
        assert!((0..3).all(|i| (chained[i] - stepwise[i]).abs() < 1e-12));
    }
}
