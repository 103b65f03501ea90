//! Poses, points and the camera's look-at form.

use schemars::JsonSchema;
use serde::Deserialize;

use crate::span::Sp;

/// A rigid pose: position in metres and a rotation, given either as a unit quaternion
/// `quat_wxyz: [w, x, y, z]` or as `rpy_deg: [roll, pitch, yaw]` in degrees (extrinsic X, then Y,
/// then Z: R = Rz(yaw)·Ry(pitch)·Rx(roll), the ROS convention). Give at most one of the two; with
/// neither the rotation is the identity.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    /// Position `[x, y, z]` in metres. Default `[0, 0, 0]`.
    #[serde(default)]
    pub position: Option<Sp<[f64; 3]>>,
    /// Rotation as a unit quaternion `[w, x, y, z]` (scalar first).
    #[serde(default)]
    pub quat_wxyz: Option<Sp<[f64; 4]>>,
    /// Rotation as roll, pitch, yaw in degrees: R = Rz(yaw)·Ry(pitch)·Rx(roll).
    #[serde(default)]
    pub rpy_deg: Option<Sp<[f64; 3]>>,
}

/// A camera pose by eye, target and up vector. The camera frame is OpenCV's optical frame
/// (x right, y down, z forward along the optical axis): z points from `eye` to `target`,
/// x = z × up, y = z × x.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LookAtSpec {
    /// Camera centre in the world, metres.
    pub eye: Sp<[f64; 3]>,
    /// A point on the optical axis in the world, metres.
    pub target: Sp<[f64; 3]>,
    /// The world's up direction for the image. Default `[0, 0, 1]`.
    #[serde(default)]
    pub up: Option<Sp<[f64; 3]>>,
}
