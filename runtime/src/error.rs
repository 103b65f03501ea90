//! The runtime's error values: building a scene from the plan, and driving the envs.

use std::path::PathBuf;

/// Why the scene of a variant could not be built from its plan.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    #[error("variant `{name}` is not in the plan (it has: {available})")]
    UnknownVariant { name: String, available: String },
    #[error(
        "the plan's object has no simulation assets (`object.assets` is null); compile the task with its real2sim stage"
    )]
    MissingObjectAssets,
    #[error(
        "the articulated object is built from the fitted mesh's parts (`articulation.geometry: fitted`), and the plan has none: compile the task with its assets (not `--no-assets`), or set `geometry: urdf` to simulate the URDF's meshes"
    )]
    MissingLinkParts,
    #[error("cannot load the mesh `{path}`: {reason}")]
    Mesh { path: PathBuf, reason: String },
    #[error("the mesh `{path}` has no convex hull (all its points are coplanar or it is empty)")]
    DegenerateHull { path: PathBuf },
    #[error("cannot build a triangle mesh collider from `{path}`: {reason}")]
    TriMesh { path: PathBuf, reason: String },
    #[error("cannot read the URDF `{path}`: {reason}")]
    Urdf { path: String, reason: String },
    #[error(
        "the gripper URDF `{path}` {problem}; it needs a palm link and two prismatic finger joints"
    )]
    GripperStructure { path: String, problem: String },
    #[error("the articulation URDF `{path}` {problem}")]
    ArticulationStructure { path: String, problem: String },
    #[error("invalid scene value: {0}")]
    Invalid(String),
}

/// Why a call on the vector env was refused. The envs are left as they were.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvError {
    #[error("got {got} actions for {envs} envs")]
    ActionCount { got: usize, envs: usize },
    #[error("got {got} seeds for {envs} envs")]
    SeedCount { got: usize, envs: usize },
    #[error("the action of env {env} has a NaN or infinite component")]
    NonFiniteAction { env: usize },
    #[error("env index {env} is out of range: there are {envs} envs")]
    EnvIndex { env: usize, envs: usize },
    #[error("the teleport pose is not finite or its quaternion is not unit length")]
    InvalidPose,
    #[error("the observation gives {got} link poses; the articulation has {links} links")]
    ObservedLinks { got: usize, links: usize },
    #[error("the observation has no object pose (`object`), and the scene's object is free")]
    ObservedObjectMissing,
    #[error("teleport refused: the gripper at that pose would touch the {what}")]
    TeleportCollides { what: &'static str },
    #[error("the snapshot was taken from a different scene")]
    ForeignSnapshot,
}
