//! Scenes for the physical tests and the benches, built in code from the task library's
//! reference meshes and scene files (not from a compiled plan).
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use zerobot_plan::*;
use zerobot_runtime::EnvConfig;

/// An untrained policy for `learner`'s envs (64 × 64 would be the default; 16 × 16 here, network
/// seed `seed`) on the plain backend, and fresh observation statistics.
pub fn untrained_policy(
    learner: &zerobot_runtime::learn::episodes::Learner,
    seed: u64,
) -> (
    zerobot_runtime::learn::net::ActorCritic,
    zerobot_runtime::learn::normalize::RunningMeanStd,
) {
    use burn::module::Module;
    let model = zerobot_runtime::learn::net::ActorCritic::new(
        learner.observation_size,
        learner.action_size,
        &[16, 16],
        -1.0,
        seed,
        &zerobot_runtime::learn::train::training_device(),
    )
    .valid();
    let stats = zerobot_runtime::learn::normalize::RunningMeanStd::new(learner.observation_size);
    (model, stats)
}

pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default()
}

/// The layout the compiler gives a task with a goal in the state (the tests vary the start).
fn observation(articulated: bool) -> Vec<ObservationPart> {
    zerobot_plan::observation_layout(true, articulated)
}

pub fn train_config(goal: Pose, success: SuccessConfig, articulated: bool) -> TrainConfig {
    TrainConfig {
        algorithm: Algorithm::Ppo,
        envs: 256,
        time_limit_s: 400.0,
        success_threshold: 0.8,
        seeds: vec![0],
        episode_steps: 0,
        checkpoint_every: 10,
        observation: observation(articulated),
        action_space: ActionSpace {
            kind: ActionKind::Contact,
            residual_on_goal_flow: true,
            flow_action_scale: 0.1,
            grasp_base_waits: false,
            max_step_translation: 0.02,
            max_step_rotation: 10f64.to_radians(),
            stages: vec![],
            contact_selection: ContactSelection::ValueSoftmax,
            sampler: SamplerConfig {
                candidates: 64,
                uniform_k: 0.1,
                temperature: 1.0,
                warmup_episodes: 2,
                warmup_k: 0.9,
                contact_margin: 0.005,
                selection_ema: 0.0,
                value_anchor: 0.0,
            },
        },
        reward: RewardConfig {
            kind: zerobot_plan::RewardKind::GoalFlow,
            flow_points: 400,
            contact_reward_scale: 0.0,
        },
        goal,
        success,
        ppo: None,
        cem: None,
    }
}

pub fn table() -> StaticBody {
    StaticBody {
        name: "table".into(),
        shape: Shape::Box {
            half_extents: [0.6, 0.5, 0.02],
        },
        world_from_body: Pose {
            position: [0.5, 0.0, -0.02],
            quat_wxyz: [1.0, 0.0, 0.0, 0.0],
        },
        friction: 0.8,
    }
}

pub fn sim_config(object: &str, world_from_object: Pose, mass: f64) -> SimConfig {
    let mesh = format!("tasks/assets/objects/{object}/reference.obj");
    SimConfig {
        physics_dt: defaults::PHYSICS_DT,
        control_dt: defaults::CONTROL_DT,
        substeps: (defaults::CONTROL_DT / defaults::PHYSICS_DT).round() as u32,
        solver_iterations: defaults::SOLVER_ITERATIONS,
        ccd: defaults::CCD,
        gravity: [0.0, 0.0, -9.81],
        object: ObjectBody {
            name: object.into(),
            mesh: ObjectMesh::Reference { path: mesh.clone() },
            mass,
            friction: 0.8,
            restitution: 0.0,
            max_convex_hulls: 16,
            assets: Some(ObjectAssets {
                mesh,
                hulls: String::new(),
                world_from_object,
                scale: 1.0,
                fitness: 1.0,
                rmse: 0.0,
                cache_key: String::new(),
                links: Vec::new(),
            }),
        },
        view: None,
        background: vec![table()],
        gripper: GripperConfig {
            urdf: "builtin:franka_hand".into(),
            grip_force: 70.0,
            home: None,
        },
        articulation: None,
        reset: ResetConfig {
            position_xy: [0.0, 0.0],
            yaw: [0.0, 0.0],
            drop_height: 0.005,
        },
        workspace: Aabb {
            min: [-0.5, -1.0, -0.3],
            max: [1.5, 1.0, 1.5],
        },
    }
}

/// The object's true world pose from `tasks/assets/<task>/scene.json`.
pub fn scene_pose(task: &str) -> Pose {
    let path = repo_root().join(format!("tasks/assets/{task}/scene.json"));
    let text = std::fs::read_to_string(&path).expect("scene.json");
    let scene: serde_json::Value = serde_json::from_str(&text).expect("scene.json is JSON");
    let pose = &scene["object"]["world_from_object"];
    let array = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .expect("array")
            .iter()
            .map(|x| x.as_f64().expect("number"))
            .collect()
    };
    let p = array(&pose["position"]);
    let q = array(&pose["quat_wxyz"]);
    Pose {
        position: [p[0], p[1], p[2]],
        quat_wxyz: [q[0], q[1], q[2], q[3]],
    }
}

fn config(sim: SimConfig, train: TrainConfig) -> EnvConfig {
    EnvConfig {
        sim,
        train,
        plan_dir: repo_root(),
        base_dir: repo_root(),
    }
}

fn position_success(tolerance: f64) -> SuccessConfig {
    SuccessConfig {
        position_tolerance: Some(tolerance),
        rotation_tolerance: None,
        mean_flow_below: None,
        com_raised_at_least: None,
        joint_at_least: None,
    }
}

/// slide_bowl: the bowl at its scene.json pose on the table, goal 15 cm towards the robot.
pub fn slide_bowl() -> EnvConfig {
    let goal = Pose {
        position: [-0.15, 0.0, 0.0],
        quat_wxyz: [1.0, 0.0, 0.0, 0.0],
    };
    config(
        sim_config("bowl", scene_pose("slide_bowl"), 0.2),
        train_config(goal, position_success(0.03), false),
    )
}

/// The can standing upright on the table at (0.55, 0), goal 10 cm up.
pub fn can_upright() -> EnvConfig {
    let pose = Pose {
        position: [0.55, 0.0, 0.061],
        quat_wxyz: [1.0, 0.0, 0.0, 0.0],
    };
    let goal = Pose {
        position: [0.0, 0.0, 0.1],
        quat_wxyz: [1.0, 0.0, 0.0, 0.0],
    };
    let success = SuccessConfig {
        // Out of reach of the tests' 10 cm lift, so the episode runs on.
        com_raised_at_least: Some(0.15),
        ..position_success(0.03)
    };
    config(
        sim_config("can", pose, 0.2),
        train_config(goal, success, false),
    )
}

/// The tea bottle (24 cm tall, 7 cm across, its neck 2.6 cm across for the top 4 cm) standing
/// on the table at (0.55, 0), goal 10 cm along −x (towards the robot), one grasp stage of 10
/// steps, the default flow scale.
pub fn bottle_pull() -> EnvConfig {
    let pose = Pose {
        position: [0.55, 0.0, 0.1205],
        quat_wxyz: [1.0, 0.0, 0.0, 0.0],
    };
    let goal = Pose {
        position: [-0.10, 0.0, 0.0],
        quat_wxyz: [1.0, 0.0, 0.0, 0.0],
    };
    let mut train = train_config(goal, position_success(0.03), false);
    train.action_space.stages = vec![StageConfig {
        name: "pull".into(),
        contacts: vec![ContactKind::Grasp],
        policy_steps: 10,
    }];
    train.action_space.flow_action_scale = defaults::FLOW_ACTION_SCALE;
    config(sim_config("bottle", pose, 0.2), train)
}

/// open_microwave: the microwave URDF fixed at its scene pose, the door hinge tracked.
pub fn open_microwave() -> EnvConfig {
    let mut sim = sim_config("microwave", scene_pose("open_microwave"), 1.0);
    sim.articulation = Some(ArticulationConfig {
        urdf: "tasks/assets/objects/microwave/microwave.urdf".into(),
        joint: "door_hinge".into(),
        joint_type: JointType::Revolute,
        tracked_link: "door".into(),
        limits: [0.0, 1.75],
        world_from_base: Pose {
            position: [0.65, 0.0, 0.14],
            quat_wxyz: [1.0, 0.0, 0.0, 0.0],
        },
        fixed_base: true,
        root_link: "body".into(),
        geometry: zerobot_plan::LinkGeometry::Urdf,
        segmentation: Vec::new(),
    });
    let success = SuccessConfig {
        joint_at_least: Some(60f64.to_radians()),
        ..position_success(1.0)
    };
    config(sim, train_config(Pose::IDENTITY, success, true))
}
