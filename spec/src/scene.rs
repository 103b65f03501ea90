//! `scene:` — the static background, and `robot:` — the gripper.

use schemars::JsonSchema;
use serde::Deserialize;

use crate::pose::PoseSpec;
use crate::span::Sp;

/// The static background the object rests on and collides with.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SceneSpec {
    /// Static bodies: each names exactly one shape (`box`, `ramp`, `cylinder` or `mesh`).
    #[serde(default)]
    pub background: Option<Sp<Vec<BackgroundSpec>>>,
    /// The workspace: an object whose centre leaves this box is reset. Default
    /// min `[-0.5, -1.0, -0.3]`, max `[1.5, 1.0, 1.5]`.
    #[serde(default)]
    pub workspace: Option<WorkspaceSpec>,
}

/// One static body of the background.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BackgroundSpec {
    /// Unique name (e.g. `table`).
    pub name: Sp<String>,
    /// A box: the frame is at its centre.
    #[serde(default, rename = "box")]
    pub box_shape: Option<BoxShape>,
    /// A wedge (triangular prism) rising along +x: the frame is at the centre of its bounding
    /// box; the slope runs from height 0 at x = −length/2 to `height` at x = +length/2.
    #[serde(default)]
    pub ramp: Option<RampShape>,
    /// An upright cylinder (axis z), the frame at its centre.
    #[serde(default)]
    pub cylinder: Option<CylinderShape>,
    /// A triangle mesh, used as is (metres, in the body's frame).
    #[serde(default)]
    pub mesh: Option<MeshShape>,
    /// Pose of the body's frame in the world. Default: identity.
    #[serde(default)]
    pub pose: Option<PoseSpec>,
    /// Coulomb friction coefficient. Default 0.8.
    #[serde(default)]
    #[schemars(range(min = 0))]
    pub friction: Option<Sp<f64>>,
}

/// A box by its full extents.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BoxShape {
    /// Full size `[x, y, z]` in metres; every entry positive.
    pub size: Sp<[f64; 3]>,
}

/// A wedge.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RampShape {
    /// Extent along x (the slope direction), metres.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub length: Sp<f64>,
    /// Extent along y, metres.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub width: Sp<f64>,
    /// Height at the high end, metres.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub height: Sp<f64>,
}

/// An upright cylinder.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CylinderShape {
    /// Radius, metres.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub radius: Sp<f64>,
    /// Full height, metres.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub height: Sp<f64>,
}

/// A mesh file (OBJ, STL, PLY or GLB).
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MeshShape {
    /// Path relative to the task file.
    pub path: Sp<String>,
    /// Uniform scale applied to the file's coordinates. Default 1.
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub scale: Option<Sp<f64>>,
}

/// An axis-aligned box in the world.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WorkspaceSpec {
    /// Lower corner `[x, y, z]`, metres.
    pub min: Sp<[f64; 3]>,
    /// Upper corner `[x, y, z]`, metres; above `min` on every axis.
    pub max: Sp<[f64; 3]>,
}

/// The gripper. By default zerobot's built-in Franka-hand-like parallel gripper.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// A parallel-jaw gripper URDF of the built-in one's structure (a palm and two prismatic
    /// fingers), path relative to the task file. Default: the built-in `franka_hand`.
    #[serde(default)]
    pub urdf: Option<Sp<String>>,
    /// Where the gripper starts (the Cartesian baselines start every episode here). Default:
    /// 0.3 m above the object's initial position, pointing down.
    #[serde(default)]
    pub home: Option<PoseSpec>,
    /// Grip force limit of each finger, newtons. Default 70.
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub grip_force: Option<Sp<f64>>,
}
