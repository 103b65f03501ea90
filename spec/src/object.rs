//! `object:` — the object to manipulate: its single RGB-D view, its meshes, its physics.

use schemars::JsonSchema;
use serde::Deserialize;

use crate::pose::{LookAtSpec, PoseSpec};
use crate::span::Sp;

/// The object the robot must move to the goal pose.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// Identifier of the object: lowercase letters, digits and `_`.
    pub name: Sp<String>,
    /// The single RGB-D view the object was observed in. Needed by real2sim (metric scale and
    /// initial pose by ICP) and by the `zb_noprior` and `acdc_nn` baselines.
    #[serde(default)]
    pub view: Option<ViewSpec>,
    /// The object's meshes.
    pub mesh: MeshSpec,
    /// Physical properties of the object in simulation.
    #[serde(default)]
    pub physics: Option<PhysicsSpec>,
}

/// One RGB-D image of the object with its segmentation mask and camera.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ViewSpec {
    /// Colour image (PNG), path relative to the task file. Input of the image-to-3D model.
    pub rgb: Sp<String>,
    /// Depth image: single-channel 16-bit PNG, depth along the optical axis in units of
    /// `depth_scale`; 0 means no reading. Path relative to the task file.
    pub depth: Sp<String>,
    /// Metres per depth unit. Default 0.001 (millimetres, the RealSense/ROS convention).
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub depth_scale: Option<Sp<f64>>,
    /// Object mask (PNG, same size as the depth image): nonzero pixels are the object.
    pub mask: Sp<String>,
    /// The camera that took the view.
    pub camera: Sp<CameraSpec>,
}

/// A pinhole camera: intrinsics and pose. Give exactly one of `world_from_camera` and `look_at`.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    /// Pinhole intrinsics in pixels.
    pub intrinsics: IntrinsicsSpec,
    /// The camera's pose in the world; the camera frame is OpenCV's (x right, y down, z forward).
    #[serde(default)]
    pub world_from_camera: Option<PoseSpec>,
    /// The camera's pose as eye, target and up.
    #[serde(default)]
    pub look_at: Option<LookAtSpec>,
}

/// Pinhole intrinsics: a pixel (u, v) at depth d back-projects to ((u−cx)/fx·d, (v−cy)/fy·d, d).
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct IntrinsicsSpec {
    /// Focal length along x, pixels.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub fx: Sp<f64>,
    /// Focal length along y, pixels.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub fy: Sp<f64>,
    /// Principal point x, pixels.
    pub cx: Sp<f64>,
    /// Principal point y, pixels.
    pub cy: Sp<f64>,
    /// Image width, pixels; every image of the view must have it.
    #[schemars(range(min = 1))]
    pub width: Sp<u32>,
    /// Image height, pixels; every image of the view must have it.
    #[schemars(range(min = 1))]
    pub height: Sp<u32>,
}

/// The object's meshes (OBJ, STL, PLY or GLB).
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    /// The mesh an image-to-3D model produced from the view. Its scale and frame are unknown:
    /// real2sim recovers them against the depth cloud. Give this or `generate: true`.
    #[serde(default)]
    pub generated: Option<Sp<String>>,
    /// Run the user's image-to-3D generator on the view's RGB image and mask to make the
    /// generated mesh (the program is a user setting, never part of the task file: the
    /// `ZEROBOT_IMAGE_TO_3D` environment variable or the `image_to_3d` entry of the zerobot
    /// config file; see docs/real2sim.md). Give this or `generated`.
    #[serde(default)]
    pub generate: Option<Sp<bool>>,
    /// The true (e.g. scanned) shape in metres: the `oracle_mesh` baseline and the
    /// sim-to-real stand-in evaluation use it.
    #[serde(default)]
    pub reference: Option<Sp<String>>,
}

impl MeshSpec {
    /// Where diagnostics about the generated mesh point: `generated`, else `generate`.
    pub fn generated_span(&self) -> Option<crate::span::Span> {
        self.generated
            .as_ref()
            .map(|g| g.span)
            .or(self.generate.as_ref().map(|g| g.span))
    }
}

/// Physical properties. As in the paper, the mass is a constant, not estimated.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PhysicsSpec {
    /// Mass in kilograms. Default 0.2.
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub mass: Option<Sp<f64>>,
    /// Coulomb friction coefficient. Default 0.8.
    #[serde(default)]
    #[schemars(range(min = 0))]
    pub friction: Option<Sp<f64>>,
    /// Restitution (bounciness), 0 to 1. Default 0.
    #[serde(default)]
    #[schemars(range(min = 0, max = 1))]
    pub restitution: Option<Sp<f64>>,
}
