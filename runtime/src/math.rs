//! Frames and numbers at the plan boundary: plan poses (f64, `[w, x, y, z]`) to rapier poses (f32,
//! glam), clamping of action vectors, and the small seeded RNG the resets draw from.

use rapier3d::math::{Pose, Rotation, Vector};
use zerobot_plan as plan;

/// A plan pose as a rapier pose. The quaternion is renormalised: the plan stores unit quaternions,
/// but f64 → f32 rounding would leave them a hair off.
pub fn pose_from_plan(pose: &plan::Pose) -> Pose {
    let [w, x, y, z] = pose.quat_wxyz;
    let rotation = Rotation::from_xyzw(x as f32, y as f32, z as f32, w as f32).normalize();
    Pose::from_parts(vec3_from_f64(pose.position), rotation)
}

pub fn vec3_from_f64(v: [f64; 3]) -> Vector {
    Vector::new(v[0] as f32, v[1] as f32, v[2] as f32)
}

/// `[w, x, y, z]`, the plan's quaternion order.
pub fn quat_wxyz(rotation: Rotation) -> [f32; 4] {
    [rotation.w, rotation.x, rotation.y, rotation.z]
}

/// The rotation angle of `rotation` in `[0, π]`.
pub fn rotation_angle(rotation: Rotation) -> f32 {
    let rotation = rotation.normalize();
    2.0 * rotation.w.abs().min(1.0).acos()
}

/// Scales `v` down (keeping its direction) so that its length is at most `max`.
pub fn clamp_norm(v: Vector, max: f32) -> Vector {
    let length = v.length();
    if length > max && length > 0.0 {
        v * (max / length)
    } else {
        v
    }
}

/// The rotation of the axis-angle vector `rotvec` (axis × angle, radians).
pub fn rotation_from_rotvec(rotvec: Vector) -> Rotation {
    let angle = rotvec.length();
    if angle < 1e-9 {
        Rotation::IDENTITY
    } else {
        Rotation::from_axis_angle(rotvec / angle, angle)
    }
}

pub fn pose_is_finite(pose: &Pose) -> bool {
    pose.translation.is_finite() && pose.rotation.is_finite()
}

/// The seeded generator shared with the compiler's real2sim stage.
pub use zerobot_plan::rng::SplitMix64;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_matches_the_reference_sequence() {
        // First outputs of the reference C implementation seeded with 0.
        let mut rng = SplitMix64::new(0);
        assert_eq!(rng.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(rng.next_u64(), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn clamp_norm_keeps_direction() {
        let v = clamp_norm(Vector::new(3.0, 4.0, 0.0), 1.0);
        assert!((v.length() - 1.0).abs() < 1e-6);
        assert!((v.x / v.y - 0.75).abs() < 1e-6);
    }

    #[test]
    fn rotation_angle_of_a_quarter_turn() {
        let r = Rotation::from_axis_angle(Vector::Z, std::f32::consts::FRAC_PI_2);
        assert!((rotation_angle(r) - std::f32::consts::FRAC_PI_2).abs() < 1e-5);
    }
}
