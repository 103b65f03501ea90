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
    /// What the simulated links are made of: `fitted` (default: the fitted object mesh, cut into
    /// links by `segmentation`, as in the paper) or `urdf` (the URDF's own link meshes).
    #[serde(default)]
    pub geometry: Option<Sp<ArticulationGeometry>>,
    /// The given segmentation of the fitted mesh into links (for `geometry: fitted`): one region
    /// per moving link; what no region holds belongs to the root link.
    #[serde(default)]
    pub segmentation: Option<Sp<Vec<LinkRegionSpec>>>,
}

/// What the simulated links are made of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ArticulationGeometry {
    /// The fitted object mesh (generated, reference or the partial-view baseline's), cut into
    /// links by the segmentation.
    Fitted,
    /// The URDF's link meshes: every variant simulates the same geometry.
    Urdf,
}

/// One link's part of the fitted mesh: the triangles whose centroids lie in its region.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LinkRegionSpec {
    /// A link of the URDF that a joint moves (not the root).
    pub link: Sp<String>,
    /// The region: a box in the root link's frame (the frame `world_from_base` places), with the
    /// object in the view's configuration (every joint at its rest value).
    #[serde(rename = "box")]
    pub region: Sp<RegionBoxSpec>,
}

/// An axis-aligned box in the root link's frame.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RegionBoxSpec {
    /// Centre `[x, y, z]`, metres.
    pub center: Sp<[f64; 3]>,
    /// Full side lengths `[x, y, z]`, metres, each > 0.
    pub size: Sp<[f64; 3]>,
}
