//! The whole lowering: checks every section, then builds the method's variant and one per
//! baseline.

use zerobot_spec::{Baseline, Diagnostic, TaskFile};

use super::articulation::lower_articulation;
use super::goal::{lower_goal, lower_stages, lower_success};
use super::object::{LoweredObject, lower_object};
use super::scene::{lower_background, lower_robot, lower_workspace};
use super::training::{lower_rates, lower_reset, lower_training};
use super::{Lowerer, check_name, check_version};
use crate::defaults;
use crate::files::PathPolicy;
use crate::plan::*;

/// What the lowering needs besides the parsed task.
pub struct LowerInput<'a> {
    pub task: &'a TaskFile,
    /// The task file's text (for spans).
    pub source: &'a str,
    /// The task file's path relative to the task directory (its file name).
    pub source_name: String,
    pub paths: &'a PathPolicy,
    /// The task directory relative to where the plan is written.
    pub base_dir: String,
}

/// Checks and lowers a parsed task into a plan, or returns every problem found.
pub fn lower_task(input: &LowerInput) -> Result<Plan, Vec<Diagnostic>> {
    let task = input.task;
    let mut lowerer = Lowerer::new(input.source, input.paths);
    check_version(&mut lowerer, task);
    check_name(&mut lowerer, "the task name", &task.name);

    let object = lower_object(&mut lowerer, &task.object);
    let background = lower_background(&mut lowerer, task.scene.as_ref());
    let workspace = lower_workspace(&mut lowerer, task.scene.as_ref());
    let gripper = lower_robot(&mut lowerer, task.robot.as_ref());
    let articulation = task
        .articulation
        .as_ref()
        .map(|a| lower_articulation(&mut lowerer, a));
    let joint_type = articulation
        .as_ref()
        .and_then(|a| a.as_ref().map(|a| a.joint_type));
    let goal = lower_goal(&mut lowerer, &task.goal);
    let success = lower_success(&mut lowerer, &task.goal, joint_type);
    let stages = lower_stages(&mut lowerer, &task.stages);
    let rates = lower_rates(&mut lowerer, task.sim.as_ref());
    let reset = lower_reset(&mut lowerer, task.randomize.as_ref(), rates.drop_height);
    let training = lower_training(&mut lowerer, task.training.as_ref());
    let baselines = lower_baselines(&mut lowerer, task, &object);

    let mut problems = std::mem::take(&mut lowerer.problems);
    if !problems.is_empty() {
        zerobot_spec::diagnostic::sort_diagnostics(&mut problems);
        return Err(problems);
    }
    // Every `None` below was reported above; with no problems they are all present.
    let missing = |what: &str| {
        vec![Diagnostic::new(
            "compiler::internal",
            task.name.span,
            format!("internal error: {what} was not lowered"),
        )]
    };
    let (Some(generated), Some(gripper), Some(goal)) = (object.generated.clone(), gripper, goal)
    else {
        return Err(missing("the object mesh, gripper or goal"));
    };
    let articulation = match articulation {
        Some(Some(a)) => Some(a),
        Some(None) => return Err(missing("the articulation")),
        None => None,
    };

    let policy_steps: u32 = stages.iter().map(|s| s.policy_steps).sum();
    let episode_steps = training.episode_steps.unwrap_or(policy_steps.max(1));
    let randomised = reset.position_xy != [0.0, 0.0] || reset.yaw != [0.0, 0.0];
    let observation = observation_layout(randomised, articulation.is_some());

    let sim = SimConfig {
        physics_dt: rates.physics_dt,
        control_dt: rates.control_dt,
        substeps: rates.substeps,
        solver_iterations: rates.solver_iterations,
        ccd: rates.ccd,
        gravity: defaults::GRAVITY,
        object: ObjectBody {
            name: object.name.clone(),
            mesh: generated,
            mass: object.mass,
            friction: object.friction,
            restitution: object.restitution,
            max_convex_hulls: defaults::MAX_CONVEX_HULLS,
            assets: None,
        },
        view: object.view.clone(),
        background,
        gripper,
        articulation,
        reset,
        workspace,
    };
    let train = TrainConfig {
        algorithm: Algorithm::Ppo,
        envs: training.envs,
        time_limit_s: training.time_limit_s,
        success_threshold: training.success_threshold,
        seeds: training.seeds.clone(),
        episode_steps,
        checkpoint_every: training.checkpoint_every,
        observation,
        action_space: ActionSpace {
            kind: ActionKind::Contact,
            residual_on_goal_flow: true,
            flow_action_scale: training.flow_action_scale,
            grasp_base_waits: training.grasp_base_waits,
            max_step_translation: training.max_step_translation,
            max_step_rotation: training.max_step_rotation,
            stages,
            contact_selection: ContactSelection::ValueSoftmax,
            sampler: training.sampler.clone(),
        },
        reward: RewardConfig {
            kind: RewardKind::GoalFlow,
            flow_points: training.flow_points,
            contact_reward_scale: 0.0,
        },
        goal,
        success,
        ppo: Some(training.ppo.clone()),
        cem: None,
    };
    let method = Variant {
        name: "zerobot".to_owned(),
        description:
            "ZeroBot: generated mesh, contact action space, residual actions on the goal flow"
                .to_owned(),
        sim,
        train,
    };
    let mut variants = vec![method.clone()];
    for baseline in baselines {
        variants.push(baseline_variant(&method, baseline, &object, &training.cem));
    }
    let mut inputs = lowerer.inputs;
    inputs.sort_by(|a, b| a.role.cmp(&b.role));
    Ok(Plan {
        plan_version: PLAN_VERSION,
        generator: generator(),
        task: TaskInfo {
            name: task.name.value.clone(),
            description: task.description.clone(),
            source: input.source_name.clone(),
            source_blake3: blake3::hash(input.source.as_bytes()).to_hex().to_string(),
        },
        base_dir: input.base_dir.clone(),
        inputs,
        variants,
    })
}

pub use zerobot_plan::observation_layout;

fn lower_baselines(
    lowerer: &mut Lowerer,
    task: &TaskFile,
    object: &LoweredObject,
) -> Vec<Baseline> {
    let Some(list) = &task.baselines else {
        return Vec::new();
    };
    let mut chosen: Vec<Baseline> = Vec::new();
    for baseline in &list.value {
        let name = baseline.value.as_str();
        if chosen.contains(&baseline.value) {
            lowerer.report(
                Diagnostic::new(
                    "compiler::duplicate_baseline",
                    baseline.span,
                    format!("baseline `{name}` is listed twice"),
                )
                .label("listed again")
                .help("list each baseline once"),
            );
            continue;
        }
        let missing = match baseline.value {
            Baseline::ZbNoprior | Baseline::AcdcNn if task.object.view.is_none() => Some((
                "it builds its mesh from the object's depth view, and the task has no `object.view`",
                "add `object.view` (RGB, depth, mask, camera) or remove this baseline",
            )),
            Baseline::OracleMesh if task.object.mesh.reference.is_none() => Some((
                "it simulates the reference mesh, and the task has no `object.mesh.reference`",
                "add `object.mesh.reference` (the scanned or true mesh) or remove this baseline",
            )),
            _ => None,
        };
        if let Some((why, help)) = missing {
            lowerer.report(
                Diagnostic::new(
                    "compiler::baseline_inapplicable",
                    baseline.span,
                    format!("baseline `{name}` does not apply to this task: {why}"),
                )
                .label("cannot run here")
                .help(help),
            );
            continue;
        }
        // A reference mesh that failed to load was reported already; skip silently.
        if baseline.value == Baseline::OracleMesh && object.reference.is_none() {
            continue;
        }
        chosen.push(baseline.value);
    }
    chosen
}

fn baseline_variant(
    method: &Variant,
    baseline: Baseline,
    object: &LoweredObject,
    cem: &CemConfig,
) -> Variant {
    let mut variant = method.clone();
    variant.name = baseline.as_str().to_owned();
    let action = &mut variant.train.action_space;
    let (description, mesh) = match baseline {
        Baseline::ZbNoprior => (
            "ZB-NoPrior: Poisson surface from the single-view depth cloud, no 3D prior",
            Some(ObjectMesh::PoissonFromView),
        ),
        Baseline::AcdcNn => (
            "ACDC-NN stand-in: nearest library mesh by geometric similarity to the depth cloud, posed by ICP",
            Some(ObjectMesh::NearestInLibrary {
                library: defaults::ACDC_LIBRARY.to_owned(),
            }),
        ),
        Baseline::OracleMesh => (
            "Oracle: the reference (scanned) mesh",
            object
                .reference
                .clone()
                .map(|path| ObjectMesh::Reference { path }),
        ),
        Baseline::Nocontact => {
            cartesian(action);
            (
                "NoContAct: Cartesian policy from the home pose, no contact action space",
                None,
            )
        }
        Baseline::NocontactRew => {
            cartesian(action);
            variant.train.reward.contact_reward_scale = defaults::CONTACT_REWARD_SCALE;
            (
                "NoContAct-Rew: Cartesian policy plus a gripper–object contact reward",
                None,
            )
        }
        Baseline::TrajoptRew => {
            cartesian(action);
            variant.train.reward.contact_reward_scale = defaults::CONTACT_REWARD_SCALE;
            variant.train.algorithm = Algorithm::Cem;
            variant.train.ppo = None;
            variant.train.cem = Some(cem.clone());
            (
                "TrajOpt-Rew: open-loop CEM with covariance clamping and the contact reward",
                None,
            )
        }
        Baseline::CrlOctree => {
            action.contact_selection = ContactSelection::OctreeZoom;
            (
                "CRL-Octree: contact location by coarse-to-fine octree zoom",
                None,
            )
        }
        Baseline::ZerobotDir => {
            action.residual_on_goal_flow = false;
            (
                "ZeroBot-Dir: direct end-effector actions, no residual on the goal flow",
                None,
            )
        }
    };
    variant.description = description.to_owned();
    if let Some(mesh) = mesh {
        variant.sim.object.mesh = mesh;
    }
    variant
}

fn cartesian(action: &mut ActionSpace) {
    action.kind = ActionKind::Cartesian;
    action.contact_selection = ContactSelection::None;
    action.residual_on_goal_flow = false;
}
