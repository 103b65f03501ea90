//! `articulation:` — an object with a joint, such as a microwave door.

use schemars::JsonSchema;
use serde::Deserialize;

use crate::pose::PoseSpec;
use crate::span::Sp;

/// The articulated object: a URDF, the joint to track, and the tracked link. As in the paper the
/// articulation parameters are given, not inferred.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ArticulationSpec {
    /// The object's URDF, path relative to the task file.
    pub urdf: Sp<String>,
    /// The joint to track: a revolute or prismatic joint of the URDF.
    pub joint: Sp<String>,
    /// The link whose pose is part of the state (e.g. the door).
    pub tracked_link: Sp<String>,
    /// Joint limits `[lower, upper]` overriding the URDF's: degrees for a revolute joint,
    /// metres for a prismatic one.
    #[serde(default)]
    pub limits: Option<Sp<[f64; 2]>>,
    /// Pose of the URDF's root link in the world.
    pub world_from_base: PoseSpec,
    /// The root link is fixed to the world. Default true.
    #[serde(default)]
    pub fixed_base: Option<Sp<bool>>,
}
