//! Rotations as the task file writes them.

use nalgebra::{Quaternion, Rotation3, UnitQuaternion, Vector3};

/// Quaternions whose norm is this far from 1 are refused rather than silently normalised.
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

/// R = Rz(yaw)·Ry(pitch)·Rx(roll), angles in degrees.
pub fn rotation_from_rpy_deg(rpy: [f64; 3]) -> UnitQuaternion<f64> {
    let [roll, pitch, yaw] = rpy.map(f64::to_radians);
    UnitQuaternion::from_euler_angles(roll, pitch, yaw)
}

pub fn quaternion_from_wxyz(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
}

/// `[w, x, y, z]` with w ≥ 0, so that one rotation has one spelling in the plan.
pub fn wxyz(q: &UnitQuaternion<f64>) -> [f64; 4] {
    let c = q.coords; // [x, y, z, w]
    let sign = if c[3] < 0.0 { -1.0 } else { 1.0 };
    [c[3] * sign, c[0] * sign, c[1] * sign, c[2] * sign].map(clean_zero)
}

/// Turns -0.0 into 0.0, so equal plans print equal bytes.
pub fn clean_zero(x: f64) -> f64 {
    if x == 0.0 { 0.0 } else { x }
}

/// The camera rotation of a look-at pose (OpenCV frame), or `None` when the view direction is
/// degenerate (eye on target, or looking along `up`).
pub fn look_at(eye: [f64; 3], target: [f64; 3], up: [f64; 3]) -> Option<UnitQuaternion<f64>> {
    let forward = Vector3::from(target) - Vector3::from(eye);
    let up = Vector3::from(up);
    if forward.norm() < 1e-9 || up.norm() < 1e-9 {
        return None;
    }
    let z = forward.normalize();
    let x = z.cross(&up);
    if x.norm() < 1e-6 {
        return None;
    }
    let x = x.normalize();
    let y = z.cross(&x);
    let rotation = Rotation3::from_basis_unchecked(&[x, y, z]);
    Some(UnitQuaternion::from_rotation_matrix(&rotation))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_is_extrinsic_xyz() {
        let q = rotation_from_rpy_deg([0.0, 0.0, 90.0]);
        let x_turned = q * Vector3::x();
        assert!((x_turned - Vector3::y()).norm() < 1e-12);
        let q = rotation_from_rpy_deg([90.0, 0.0, 90.0]);
        // Roll first about world x (y → z), then yaw about world z.
        let y_turned = q * Vector3::y();
        assert!((y_turned - Vector3::z()).norm() < 1e-12);
    }

    #[test]
    fn look_at_points_the_optical_axis_at_the_target() {
        let q = look_at([0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 0.0, 1.0]).expect("valid");
        assert!((q * Vector3::z() - Vector3::x()).norm() < 1e-12);
        // Image y (down) is world −z, image x (right) is world −y.
        assert!((q * Vector3::y() + Vector3::z()).norm() < 1e-12);
        assert!((q * Vector3::x() + Vector3::y()).norm() < 1e-12);
        assert!(look_at([0.0; 3], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]).is_none());
    }

    #[test]
    fn wxyz_keeps_w_non_negative() {
        let q = quaternion_from_wxyz([-1.0, 0.0, 0.0, 0.0]);
        assert_eq!(wxyz(&q), [1.0, 0.0, 0.0, 0.0]);
    }
}
