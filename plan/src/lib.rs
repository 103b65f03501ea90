//! The plan: the contract between the compiler and the runtime. Plain data, versioned,
//! documented in `docs/plan.md`. Every default is resolved by the compiler; the runtime never
//! reads YAML, and depends on this crate, not on the compiler.
//!
//! Units: metres, seconds, kilograms, radians (angles in the plan are always radians, even where
//! the task file takes degrees). Quaternions are `[w, x, y, z]` and unit length. Paths are
//! relative to `base_dir`, which is relative to the directory holding `plan.json`.
//!
//! Besides the types, the crate holds what both sides read of the files a plan points at:
//! - [`inputs`]: meshes (OBJ, STL, PLY, glTF/GLB) and URDFs, read behind a size limit and a panic
//!   guard;
//! - [`hulls`]: the convex hull file the compiler writes and the runtime collides with;
//! - [`files`]: the atomic file write every writer uses;
//! - [`rng`]: the seeded generator both sides draw from (so that results never change with a
//!   crate upgrade);
//! - [`observation_layout`]: the state vector's parts, named and sized once.

// Errors carry the paths and the help that a user reads: their size does not matter here.
#![allow(clippy::result_large_err)]

pub mod defaults;
pub mod files;
pub mod hulls;
pub mod inputs;
pub mod rng;

use serde::{Deserialize, Serialize};

/// Bumped whenever a field changes meaning or is removed. Version 2 added `object.assets`, the
/// real2sim stage's metric mesh, convex hulls and initial pose.
pub const PLAN_VERSION: u32 = 2;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    pub plan_version: u32,
    /// The zerobot build that wrote the plan, e.g. `zerobot 0.1.0`.
    pub generator: String,
    pub task: TaskInfo,
    /// The directory the paths below are relative to, relative to the plan's own directory.
    pub base_dir: String,
    /// Every input file with its content hash: a plan is reproducible from exactly these.
    pub inputs: Vec<InputFile>,
    /// The method first (`zerobot`), then each baseline in the order the task lists them.
    pub variants: Vec<Variant>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskInfo {
    pub name: String,
    pub description: Option<String>,
    /// The task file, relative to `base_dir`.
    pub source: String,
    pub source_blake3: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputFile {
    /// What the file is, as a key path of the task file, e.g. `object.mesh.generated`.
    pub role: String,
    pub path: String,
    pub bytes: u64,
    pub blake3: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variant {
    /// `zerobot` or a baseline name (`zb_noprior`, `acdc_nn`, …).
    pub name: String,
    pub description: String,
    pub sim: SimConfig,
    pub train: TrainConfig,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    pub position: [f64; 3],
    pub quat_wxyz: [f64; 4],
}

/// `SimConfig::ccd` of a plan that does not name it: compiled before 2026-12-22, when CCD was
/// always on.
fn ccd_in_older_plans() -> bool {
    true
}

impl Pose {
    pub const IDENTITY: Pose = Pose {
        position: [0.0; 3],
        quat_wxyz: [1.0, 0.0, 0.0, 0.0],
    };
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    pub physics_dt: f64,
    pub control_dt: f64,
    /// Physics steps per control step (`control_dt / physics_dt`).
    pub substeps: u32,
    pub solver_iterations: u32,
    /// rapier's continuous collision detection: fast dynamic bodies swept against fixed ones. A
    /// plan written before the key existed was simulated with it on, and reads so.
    #[serde(default = "ccd_in_older_plans")]
    pub ccd: bool,
    pub gravity: [f64; 3],
    pub object: ObjectBody,
    pub view: Option<ViewConfig>,
    pub background: Vec<StaticBody>,
    pub gripper: GripperConfig,
    pub articulation: Option<ArticulationConfig>,
    pub reset: ResetConfig,
    pub workspace: Aabb,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectBody {
    pub name: String,
    pub mesh: ObjectMesh,
    pub mass: f64,
    pub friction: f64,
    pub restitution: f64,
    /// Collision geometry: a convex decomposition with at most this many hulls.
    pub max_convex_hulls: u32,
    /// What the real2sim stage built for this variant; `null` in a plan compiled without it
    /// (`zerobot validate`, or a task without a view).
    pub assets: Option<ObjectAssets>,
}

/// The simulation assets of a variant's object, built by real2sim. Paths are relative to the
/// plan's directory (they live in the build directory, not the task library).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectAssets {
    /// The metric mesh (OBJ, metres) in the object frame: origin at its bounding-box centre.
    pub mesh: String,
    /// Its convex decomposition (text, object frame; see `real2sim::decompose`), what the
    /// simulator collides with.
    pub hulls: String,
    /// The object's initial pose in the world, as the alignment recovered it.
    pub world_from_object: Pose,
    /// Scale applied to the source mesh's coordinates to make it metric.
    pub scale: f64,
    /// Fraction of the view's cloud points within the inlier distance of the fitted mesh.
    pub fitness: f64,
    /// RMS distance of those inliers, metres.
    pub rmse: f64,
    /// Content hash of everything the assets were built from (the cache key).
    pub cache_key: String,
    /// An articulated object's links cut from this mesh (`geometry: fitted`), root first.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub links: Vec<LinkAsset>,
}

/// Where a variant's object mesh comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "source", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObjectMesh {
    /// The image-to-3D mesh; scale and `world_from_object` are recovered by real2sim (ICP
    /// against the view's depth cloud).
    Generated { path: String },
    /// The mesh the user's image-to-3D generator makes from the view's RGB image and mask
    /// (`object.mesh.generate: true`); then as `generated`.
    ImageTo3d,
    /// The reference (scanned) mesh, metric, in the object frame.
    Reference { path: String },
    /// A Poisson surface reconstructed from the view's partial cloud (ZB-NoPrior).
    PoissonFromView,
    /// The nearest mesh of a library by geometric similarity to the cloud (ACDC-NN stand-in).
    NearestInLibrary { library: String },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViewConfig {
    pub rgb: String,
    pub depth: String,
    pub mask: String,
    pub depth_scale: f64,
    pub intrinsics: Intrinsics,
    /// OpenCV optical frame: x right, y down, z forward.
    pub world_from_camera: Pose,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: u32,
    pub height: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StaticBody {
    pub name: String,
    pub shape: Shape,
    pub world_from_body: Pose,
    pub friction: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    Box {
        half_extents: [f64; 3],
    },
    /// A wedge rising along +x, frame at the centre of its bounding box.
    Ramp {
        length: f64,
        width: f64,
        height: f64,
    },
    Cylinder {
        radius: f64,
        half_height: f64,
    },
    Mesh {
        path: String,
        scale: f64,
    },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GripperConfig {
    /// `builtin:franka_hand` or a path to a URDF.
    pub urdf: String,
    /// Grip force limit per finger, newtons.
    pub grip_force: f64,
    /// Start pose of the Cartesian baselines; `null` means 0.3 m above the object, pointing down.
    pub home: Option<Pose>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArticulationConfig {
    pub urdf: String,
    pub joint: String,
    pub joint_type: JointType,
    pub tracked_link: String,
    /// `[lower, upper]`: radians (revolute) or metres (prismatic).
    pub limits: [f64; 2],
    pub world_from_base: Pose,
    pub fixed_base: bool,
    /// The URDF's root link (no joint moves it).
    #[serde(default)]
    pub root_link: String,
    /// `fitted`: the links are the variant's fitted mesh cut by `segmentation`
    /// (`object.assets.links`); `urdf`: the URDF's own meshes.
    #[serde(default)]
    pub geometry: LinkGeometry,
    /// The given segmentation: per moving link, the box (root-link frame, rest configuration)
    /// whose triangles it gets.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub segmentation: Vec<LinkRegion>,
}

/// What an articulated object's links are made of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LinkGeometry {
    Fitted,
    /// The URDF's meshes (also what a plan without this field meant).
    #[default]
    Urdf,
}

/// A moving link's region of the fitted mesh.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkRegion {
    pub link: String,
    /// Box centre in the root link's frame, metres.
    pub center: [f64; 3],
    /// Box half extents, metres.
    pub half_extents: [f64; 3],
    /// The link's frame in the root link's frame at rest (every joint at its rest value).
    pub root_from_link: Pose,
    /// The joint that moves the link: a point on its axis and its direction, root-link frame.
    pub joint_origin: [f64; 3],
    pub joint_axis: [f64; 3],
}

/// One link's part of a fitted mesh, in the link's frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkAsset {
    pub link: String,
    /// OBJ, metres, in the link's frame (relative to the plan's directory).
    pub mesh: String,
    /// The part's convex decomposition (link frame), what the link collides with.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub hulls: String,
    pub triangles: usize,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointType {
    Revolute,
    Prismatic,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResetConfig {
    /// Full extent `[x, y]` of the square the initial position is drawn from (0 = fixed).
    pub position_xy: [f64; 2],
    /// Range of yaw added to the observed yaw, radians.
    pub yaw: [f64; 2],
    pub drop_height: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Aabb {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    pub algorithm: Algorithm,
    pub envs: u32,
    pub time_limit_s: f64,
    pub success_threshold: f64,
    pub seeds: Vec<u64>,
    pub episode_steps: u32,
    pub checkpoint_every: u32,
    /// The state vector's parts in order, with their sizes.
    pub observation: Vec<ObservationPart>,
    pub action_space: ActionSpace,
    pub reward: RewardConfig,
    pub goal: Pose,
    pub success: SuccessConfig,
    pub ppo: Option<PpoConfig>,
    pub cem: Option<CemConfig>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Algorithm {
    Ppo,
    /// Cross-entropy method over open-loop action sequences (TrajOpt-Rew).
    Cem,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationPart {
    pub name: String,
    pub size: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionSpace {
    pub kind: ActionKind,
    /// Policy actions are residuals on the down-scaled goal-flow vector (ZeroBot-Res).
    pub residual_on_goal_flow: bool,
    pub flow_action_scale: f64,
    /// While a grasp's fingers close, its action has no goal-flow base: only the residuals move
    /// the gripper, until the fingers squeeze the object or close on nothing (at most the
    /// motors' closing ramp). Left out of the plan when false, so plans from before the key
    /// read, and hash, as they did.
    #[serde(default, skip_serializing_if = "is_false")]
    pub grasp_base_waits: bool,
    pub max_step_translation: f64,
    pub max_step_rotation: f64,
    pub stages: Vec<StageConfig>,
    pub contact_selection: ContactSelection,
    pub sampler: SamplerConfig,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionKind {
    /// Contact action space: teleport into a sampled contact, then the policy acts.
    Contact,
    /// 6-D end-effector deltas from the home pose only (NoContAct baselines).
    Cartesian,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactSelection {
    /// p = (1−K)·softmax(V/T) + K/N over sampled candidates; argmax at test.
    ValueSoftmax,
    /// Coarse-to-fine zoom over an octree of contact locations (CRL-Octree).
    OctreeZoom,
    /// No contact selection (Cartesian action spaces).
    None,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageConfig {
    pub name: String,
    /// The contact types the stage samples, each once, in the task file's order.
    pub contacts: Vec<ContactKind>,
    pub policy_steps: u32,
}

/// A contact type a stage may allow (written `push` / `grasp` in the plan, as in the task file).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactKind {
    /// The closed gripper approaching along the inward surface normal.
    Push,
    /// The open gripper whose closing axis spans the object at the contact point.
    Grasp,
}

impl ContactKind {
    pub fn from_name(name: &str) -> Option<ContactKind> {
        match name {
            "push" => Some(ContactKind::Push),
            "grasp" => Some(ContactKind::Grasp),
            _ => None,
        }
    }

    /// The name the plan and the task format write: `push` or `grasp`.
    pub fn name(self) -> &'static str {
        match self {
            ContactKind::Push => "push",
            ContactKind::Grasp => "grasp",
        }
    }

    /// Whether the gripper arrives open (grasp) or closed (push).
    pub fn open(self) -> bool {
        self == ContactKind::Grasp
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SamplerConfig {
    pub candidates: u32,
    pub uniform_k: f64,
    pub temperature: f64,
    pub warmup_episodes: u32,
    pub warmup_k: f64,
    pub contact_margin: f64,
    /// Decay per PPO update of the moving average of V's parameters that scores the candidates;
    /// 0: V itself (the paper's; a plan without the key, and a plan.json keeps it out).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub selection_ema: f64,
    /// Weight of the value anchor (V's values of untaken candidates held at their values before
    /// the update in V's loss); 0: none (the paper's; a plan without the key, and a plan.json keeps
    /// it out).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub value_anchor: f64,
}

fn is_zero(value: &f64) -> bool {
    *value == 0.0
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardConfig {
    pub kind: RewardKind,
    pub flow_points: u32,
    /// Weight of the gripper–object contact reward (NoContAct-Rew, TrajOpt-Rew); 0 otherwise.
    pub contact_reward_scale: f64,
}

/// The reward's kind: the one the paper uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RewardKind {
    /// −mean‖T_goal·T_obj⁻¹·p − p‖ over surface points p.
    GoalFlow,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuccessConfig {
    pub position_tolerance: Option<f64>,
    /// Radians.
    pub rotation_tolerance: Option<f64>,
    pub mean_flow_below: Option<f64>,
    pub com_raised_at_least: Option<f64>,
    /// Radians (revolute) or metres (prismatic).
    pub joint_at_least: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PpoConfig {
    pub learning_rate: f64,
    pub gamma: f64,
    pub gae_lambda: f64,
    pub clip: f64,
    pub rollout_steps: u32,
    pub epochs: u32,
    pub minibatches: u32,
    pub value_coef: f64,
    pub entropy_coef: f64,
    pub max_grad_norm: f64,
    pub hidden: Vec<u32>,
    pub normalize_observations: bool,
    pub normalize_rewards: bool,
    /// An update stops after the first epoch whose mean approximate KL exceeds this; `None`
    /// (absent in plans from before the key): every epoch runs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_kl: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CemConfig {
    /// Sequences drawn per iteration (one env each).
    pub population: u32,
    /// How many of the best returns the Gaussian is refitted to.
    pub elites: u32,
    /// The run's iteration budget (it also stops at the time limit or the success threshold).
    pub iterations: u32,
    /// Lower bound on each action dimension's standard deviation (covariance clamping).
    pub min_std: f64,
}

/// Every state-vector part a plan may name, with its size: the one table the compiler lowers
/// from and the runtime writes by.
pub const OBSERVATION_PARTS: [(&str, u32); 11] = [
    ("object_position", 3),
    ("object_quat_wxyz", 4),
    ("left_finger_position", 3),
    ("right_finger_position", 3),
    ("gripper_quat_wxyz", 4),
    ("gripper_closed", 1),
    ("goal_position", 3),
    ("goal_quat_wxyz", 4),
    ("joint_position", 1),
    ("tracked_link_position", 3),
    ("tracked_link_quat_wxyz", 4),
];

/// The size of the state-vector part `name`; `None` for a name no plan may use.
pub fn observation_part_size(name: &str) -> Option<u32> {
    OBSERVATION_PARTS
        .iter()
        .find(|(part, _)| *part == name)
        .map(|&(_, size)| size)
}

/// The paper's state vector, plus the goal when the start is randomised and the articulation's
/// state when there is one.
pub fn observation_layout(randomised: bool, articulated: bool) -> Vec<ObservationPart> {
    let mut names = vec![
        "object_position",
        "object_quat_wxyz",
        "left_finger_position",
        "right_finger_position",
        "gripper_quat_wxyz",
        "gripper_closed",
    ];
    if randomised {
        names.extend(["goal_position", "goal_quat_wxyz"]);
    }
    if articulated {
        names.extend([
            "joint_position",
            "tracked_link_position",
            "tracked_link_quat_wxyz",
        ]);
    }
    names
        .into_iter()
        .map(|name| ObservationPart {
            name: name.to_owned(),
            size: observation_part_size(name).unwrap_or(0),
        })
        .collect()
}

/// Why a `plan.json` could not be used.
#[derive(Debug, thiserror::Error)]
pub enum PlanReadError {
    #[error("cannot read {path}: {reason}")]
    Io { path: String, reason: String },
    #[error("{path} is not a zerobot plan: {reason}")]
    NotAPlan { path: String, reason: String },
    #[error(
        "{path} was made by {generator} with plan version {found}; this zerobot ({this}) reads plan version {PLAN_VERSION}\n  help: recompile it with `zerobot compile {task}`{run_hint}"
    )]
    Version {
        path: String,
        generator: String,
        found: u64,
        this: String,
        task: String,
        /// How to redo the run, where the plan is a run's copy.
        run_hint: String,
    },
    #[error(
        "{path} (plan version {PLAN_VERSION}) does not match this zerobot's plan format: {reason}"
    )]
    Invalid { path: String, reason: String },
}

/// The generator string this build writes into plans.
pub fn generator() -> String {
    format!("zerobot {}", env!("CARGO_PKG_VERSION"))
}

/// Reads a `plan.json`, checking its `plan_version` before anything else: a plan of another
/// version (an old build's, or a newer one's) is refused with who made it and how to remake it,
/// not with the first field that fails to parse.
pub fn read_plan(path: &std::path::Path) -> Result<Plan, PlanReadError> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| PlanReadError::Io {
        path: shown.clone(),
        reason: e.to_string(),
    })?;
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| PlanReadError::NotAPlan {
            path: shown.clone(),
            reason: format!("not JSON ({e})"),
        })?;
    let Some(found) = value
        .get("plan_version")
        .and_then(serde_json::Value::as_u64)
    else {
        return Err(PlanReadError::NotAPlan {
            path: shown,
            reason: "it has no `plan_version`".to_owned(),
        });
    };
    if found != u64::from(PLAN_VERSION) {
        let text_of = |pointer: &str| {
            value
                .pointer(pointer)
                .and_then(serde_json::Value::as_str)
                .map(str::to_owned)
        };
        let is_run_copy = path
            .parent()
            .is_some_and(|dir| dir.join("run.json").is_file());
        return Err(PlanReadError::Version {
            path: shown,
            generator: text_of("/generator").unwrap_or_else(|| "an unknown zerobot".to_owned()),
            found,
            this: generator(),
            task: text_of("/task/source").unwrap_or_else(|| "TASK.yaml".to_owned()),
            run_hint: if is_run_copy {
                " and train the run again (a run cannot resume across plan versions)".to_owned()
            } else {
                String::new()
            },
        });
    }
    serde_json::from_value(value).map_err(|e| PlanReadError::Invalid {
        path: shown,
        reason: e.to_string(),
    })
}

fn is_false(value: &bool) -> bool {
    !*value
}
