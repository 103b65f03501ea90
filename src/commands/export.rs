//! `zerobot export RUN_DIR -o policy/`: what a robot-side program needs to run a trained policy,
//! as one directory (docs/deploy.md):
//!
//! - `policy.onnx`: raw state vector `[batch, n]` → the policy's mean action `[batch, a]` (before
//!   the clip to ±1 and the scaling; the observation normaliser is inside the graph);
//! - `value.onnx`: raw state vector → V(s) `[batch, 1]` (what contacts are chosen by);
//! - `mesh.obj`: the mesh the policy was trained on (object frame, metres), the one the pose
//!   tracker must track;
//! - `manifest.json`: the observation layout, the normaliser, the action scaling and the contact
//!   stages, the gripper, the goal, and every file's BLAKE3 hash.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use serde::Serialize;
use zerobot_compiler::plan::{ActionKind, Algorithm};
use zerobot_runtime::learn::episodes::Learner;
use zerobot_runtime::learn::train::{load_policy, write_atomic};
use zerobot_runtime::math::quat_wxyz;
use zerobot_runtime::onnx::{MlpGraph, Normalizer, dense_layers, mlp_model};

use crate::commands::train::{read_run, run_env_config};

/// The manifest's format version.
pub const MANIFEST_FORMAT: u32 = 1;

#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct ExportArgs {
    #[command(subcommand)]
    pub what: Option<ExportCommand>,
    /// A run directory written by `zerobot train` (its policy is exported).
    #[arg(required = true)]
    pub run_dir: Option<PathBuf>,
    /// The directory to write (it must not exist, or be empty).
    #[arg(short, long, required = true)]
    pub output: Option<PathBuf>,
}

#[derive(Debug, clap::Subcommand)]
pub enum ExportCommand {
    /// A task's compiled scene as MJCF, for MuJoCo: the object's convex pieces with the plan's
    /// mass and friction, the background, the gripper with its joints, limits and drives, the
    /// same time step and solver iterations (docs/benchmarks.md).
    Mjcf(ExportMjcfArgs),
}

#[derive(Debug, clap::Args)]
pub struct ExportMjcfArgs {
    /// The task file.
    pub task: PathBuf,
    /// The plan variant whose scene to export.
    #[arg(long, default_value = "zerobot")]
    pub variant: String,
    /// The MJCF file to write.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Where the plan and its assets are built. Default: build/<task name>.
    #[arg(long)]
    pub build_dir: Option<PathBuf>,
    #[command(flatten)]
    pub path_flags: crate::cli::PathFlags,
}

/// Writes the MJCF of `config`'s scene to `output`; returns what the export approximates.
pub fn write_mjcf(
    config: &zerobot_runtime::EnvConfig,
    name: &str,
    output: &Path,
) -> Result<Vec<String>, String> {
    let context = zerobot_runtime::env::EnvContext::new(config).map_err(|e| e.to_string())?;
    let (xml, notes) =
        zerobot_runtime::mjcf::scene_mjcf(&context.scene, name).map_err(|e| e.to_string())?;
    if let Some(dir) = output.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    write_atomic(output, xml.as_bytes()).map_err(|e| e.to_string())?;
    Ok(notes)
}

fn export_mjcf(args: &ExportMjcfArgs) -> ExitCode {
    let Ok(prepared) = crate::commands::prepare(
        &args.task,
        args.build_dir.as_deref(),
        &args.variant,
        &args.path_flags,
    ) else {
        return ExitCode::FAILURE;
    };
    let name = format!("{} ({})", prepared.plan.task.name, args.variant);
    match write_mjcf(&prepared.config, &name, &args.output) {
        Ok(notes) => {
            for note in notes {
                eprintln!("note: {note}");
            }
            println!("exported the scene of {name} → {}", args.output.display());
            ExitCode::SUCCESS
        }
        Err(message) => {
            eprintln!("error: {}: {message}", args.task.display());
            ExitCode::FAILURE
        }
    }
}

#[derive(Debug, Serialize)]
struct Manifest {
    format: u32,
    task: String,
    variant: String,
    seed: u64,
    git_revision: String,
    files: Vec<FileEntry>,
    policy: NetworkEntry,
    value: NetworkEntry,
    observation: ObservationEntry,
    action: ActionEntry,
    contact: Option<ContactEntry>,
    gripper: GripperEntry,
    /// The goal relative to the object's start: `position` added in the world frame, the
    /// rotation applied on the left (`world_from_goal = (p0 + t, R · R0)`).
    goal: PoseEntry,
    /// The trained mesh's flow centroid (object frame): the residual's goal-flow vector is the
    /// motion of this point from the tracked pose to the goal.
    flow_centroid: [f32; 3],
    /// Control steps per episode.
    episode_steps: u32,
    /// One control step, seconds.
    control_dt_s: f64,
}

#[derive(Debug, Serialize)]
struct FileEntry {
    path: String,
    blake3: String,
    bytes: u64,
}

#[derive(Debug, Serialize)]
struct NetworkEntry {
    file: String,
    input: String,
    output: String,
    hidden: Vec<usize>,
    activation: &'static str,
}

#[derive(Debug, Serialize)]
struct ObservationEntry {
    size: usize,
    /// In order: each part's name, offset and size. Quaternions are `[w, x, y, z]`.
    parts: Vec<PartEntry>,
    /// Inside the ONNX graphs already: `z = clip((x − mean) · inv_std, −clip, clip)`.
    normalizer: NormalizerEntry,
}

#[derive(Debug, Serialize)]
struct PartEntry {
    name: String,
    offset: usize,
    size: u32,
}

#[derive(Debug, Serialize)]
struct NormalizerEntry {
    mean: Vec<f32>,
    inv_std: Vec<f32>,
    clip: f32,
}

#[derive(Debug, Serialize)]
struct ActionEntry {
    /// `contact` (a contact, then end-effector deltas) or `cartesian` (deltas from the home pose).
    kind: &'static str,
    size: usize,
    /// Each output of the policy: `dx dy dz` (TCP translation, world frame) `rx ry rz` (TCP
    /// rotation vector, world frame), and for `cartesian` `close` (> 0 closes the gripper).
    layout: Vec<&'static str>,
    /// The command from an output `a`: `clip(a, −1, 1)` times these per step…
    max_step_translation_m: f64,
    max_step_rotation_rad: f64,
    /// …plus, when `residual_on_goal_flow`, `flow_action_scale` times the goal-flow vector
    /// (translation and rotation; a push uses the translation's horizontal part only).
    residual_on_goal_flow: bool,
    flow_action_scale: f64,
    /// When true (the plan's `action_space.grasp_base_waits`), a grasp's goal-flow term is
    /// left out while its fingers close: from the grasp's first
    /// action, at most while the motors' target ramps to closed, both fingers more than 1 mm
    /// short of closed and not yet squeezing with their full force (both motors' targets
    /// 3.5 mm past the fingers).
    grasp_base_waits: bool,
    /// The command's translation and rotation are then clamped to these norms.
    clamp_translation_m: f64,
    clamp_rotation_rad: f64,
}

#[derive(Debug, Serialize)]
struct ContactEntry {
    /// Per stage: allowed contact types and its policy steps; a contact is chosen at the start
    /// of each stage segment.
    stages: Vec<StageEntry>,
    /// Candidates sampled on the trained mesh per decision; the one with the highest V(s′)
    /// (the state with the gripper at the contact) is taken.
    candidates: u32,
    selection: &'static str,
}

#[derive(Debug, Serialize)]
struct StageEntry {
    contacts: Vec<String>,
    policy_steps: u32,
}

#[derive(Debug, Serialize)]
struct GripperEntry {
    /// Finger joint values, metres.
    open: f32,
    closed: f32,
    /// The tool centre point in the palm frame (commands move the TCP).
    palm_from_tcp: PoseEntry,
}

#[derive(Debug, Serialize)]
struct PoseEntry {
    position: [f32; 3],
    quat_wxyz: [f32; 4],
}

fn pose_entry(pose: &zerobot_runtime::Pose) -> PoseEntry {
    PoseEntry {
        position: pose.translation.to_array(),
        quat_wxyz: quat_wxyz(pose.rotation),
    }
}

pub fn export(args: &ExportArgs) -> ExitCode {
    if let Some(ExportCommand::Mjcf(mjcf)) = &args.what {
        return export_mjcf(mjcf);
    }
    let (Some(run_dir), Some(output)) = (&args.run_dir, &args.output) else {
        eprintln!("error: give a run directory and -o DIR, or `zerobot export mjcf TASK -o FILE`");
        return ExitCode::from(2);
    };
    match export_run(run_dir, output) {
        Ok(files) => {
            println!(
                "exported {} → {} ({})",
                run_dir.display(),
                output.display(),
                files.join(", ")
            );
            ExitCode::SUCCESS
        }
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}

/// Writes the export of `run_dir` into `output`; returns the files written.
pub fn export_run(run_dir: &Path, output: &Path) -> Result<Vec<String>, String> {
    if output.is_file() {
        return Err(format!("{} is a file, not a directory", output.display()));
    }
    if output.is_dir()
        && std::fs::read_dir(output)
            .map_err(|e| format!("{}: {e}", output.display()))?
            .next()
            .is_some()
    {
        return Err(format!(
            "{} is not empty; choose another -o or remove it",
            output.display()
        ));
    }
    let (info, plan) = read_run(run_dir)?;
    let config = run_env_config(&plan, &info)?;
    if config.train.algorithm == Algorithm::Cem {
        return Err(format!(
            "{} learned an open-loop action sequence ({}), not a policy: there is no network to \
             export",
            run_dir.display(),
            info.variant
        ));
    }
    let learner = Learner::new(&config, 1, Some(1)).map_err(|e| e.to_string())?;
    let (model, state) = load_policy(
        run_dir,
        &config,
        learner.observation_size,
        learner.action_size,
    )
    .map_err(|e| e.to_string())?;
    let model = burn::module::Module::valid(&model);
    let normalizer = Normalizer::from_running(&state.observations);
    let policy_layers = dense_layers(&model.policy);
    // The network the policy chooses contacts by: the selection critic when the run has one.
    let value_layers = dense_layers(model.contact_critic());
    let hidden: Vec<usize> = policy_layers.iter().skip(1).map(|l| l.input).collect();
    let metadata = [
        ("zerobot.task", plan.task.name.as_str()),
        ("zerobot.variant", info.variant.as_str()),
        ("zerobot.git_revision", info.git_revision.as_str()),
    ];
    let policy_onnx = mlp_model(
        &MlpGraph {
            name: "zerobot_policy",
            input: "state",
            output: "action_mean",
            normalizer: Some(&normalizer),
            layers: &policy_layers,
            doc: "ZeroBot policy: raw state vector to the mean action (before clip and scaling)",
        },
        &metadata,
    )
    .map_err(|e| format!("the policy network: {e}"))?;
    let value_onnx = mlp_model(
        &MlpGraph {
            name: "zerobot_value",
            input: "state",
            output: "value",
            normalizer: Some(&normalizer),
            layers: &value_layers,
            doc: "ZeroBot value: raw state vector to V(s), the critic contacts are chosen by",
        },
        &metadata,
    )
    .map_err(|e| format!("the value network: {e}"))?;
    let mesh_bytes = match &config.sim.object.assets {
        Some(assets) => {
            let path = config.plan_dir.join(&assets.mesh);
            Some(std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?)
        }
        None => None,
    };

    let context = learner.vec_env.context();
    let scene = &context.scene;
    let space = &config.train.action_space;
    let mut offset = 0;
    let parts = config
        .train
        .observation
        .iter()
        .map(|p| {
            let entry = PartEntry {
                name: p.name.clone(),
                offset,
                size: p.size,
            };
            offset += p.size as usize;
            entry
        })
        .collect();
    let contact_mode = space.kind == ActionKind::Contact;
    let mut files: Vec<(&str, Vec<u8>)> =
        vec![("policy.onnx", policy_onnx), ("value.onnx", value_onnx)];
    if let Some(mesh) = mesh_bytes {
        files.push(("mesh.obj", mesh));
    }
    let manifest = Manifest {
        format: MANIFEST_FORMAT,
        task: plan.task.name.clone(),
        variant: info.variant.clone(),
        seed: info.seed,
        git_revision: info.git_revision.clone(),
        files: files
            .iter()
            .map(|(name, bytes)| FileEntry {
                path: (*name).to_string(),
                blake3: blake3::hash(bytes).to_hex().to_string(),
                bytes: bytes.len() as u64,
            })
            .collect(),
        policy: NetworkEntry {
            file: "policy.onnx".into(),
            input: "state".into(),
            output: "action_mean".into(),
            hidden: hidden.clone(),
            activation: "tanh",
        },
        value: NetworkEntry {
            file: "value.onnx".into(),
            input: "state".into(),
            output: "value".into(),
            hidden,
            activation: "tanh",
        },
        observation: ObservationEntry {
            size: learner.observation_size,
            parts,
            normalizer: NormalizerEntry {
                mean: normalizer.mean.clone(),
                inv_std: normalizer.inv_std.clone(),
                clip: normalizer.clip,
            },
        },
        action: ActionEntry {
            kind: if contact_mode { "contact" } else { "cartesian" },
            size: learner.action_size,
            layout: if contact_mode {
                vec!["dx", "dy", "dz", "rx", "ry", "rz"]
            } else {
                vec!["dx", "dy", "dz", "rx", "ry", "rz", "close"]
            },
            max_step_translation_m: space.max_step_translation,
            max_step_rotation_rad: space.max_step_rotation,
            residual_on_goal_flow: space.residual_on_goal_flow,
            flow_action_scale: space.flow_action_scale,
            grasp_base_waits: learner.grasp_waits,
            clamp_translation_m: space.max_step_translation,
            clamp_rotation_rad: space.max_step_rotation,
        },
        contact: contact_mode.then(|| ContactEntry {
            stages: space
                .stages
                .iter()
                .map(|s| StageEntry {
                    contacts: s.contacts.iter().map(|c| c.name().to_owned()).collect(),
                    policy_steps: s.policy_steps.max(1),
                })
                .collect(),
            candidates: space.sampler.candidates.max(1),
            selection: "argmax_value",
        }),
        gripper: GripperEntry {
            open: scene.gripper.open_value(),
            closed: scene.gripper.closed_value(),
            palm_from_tcp: pose_entry(&scene.gripper.palm_from_tcp),
        },
        goal: pose_entry(&zerobot_runtime::math::pose_from_plan(&config.train.goal)),
        flow_centroid: context.flow.centroid.to_array(),
        episode_steps: learner.episode_steps,
        control_dt_s: config.sim.physics_dt * f64::from(config.sim.substeps.max(1)),
    };
    let manifest_json = serde_json::to_string_pretty(&manifest).map_err(|e| e.to_string())? + "\n";
    files.push(("manifest.json", manifest_json.into_bytes()));

    // Everything into a sibling directory first, then one rename: a reader never sees half.
    let parent = output
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent)
        .map_err(|e| format!("cannot create {}: {e}", parent.display()))?;
    let name = output
        .file_name()
        .map_or_else(|| "policy".into(), |n| n.to_string_lossy().into_owned());
    let staging = parent.join(format!(".{name}.{}.tmp", std::process::id()));
    let written = (|| {
        std::fs::create_dir_all(&staging)
            .map_err(|e| format!("cannot create {}: {e}", staging.display()))?;
        for (file, bytes) in &files {
            write_atomic(&staging.join(file), bytes).map_err(|e| e.to_string())?;
        }
        if output.is_dir() {
            std::fs::remove_dir(output).map_err(|e| format!("{}: {e}", output.display()))?;
        }
        std::fs::rename(&staging, output)
            .map_err(|e| format!("cannot move the export to {}: {e}", output.display()))
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_dir_all(&staging);
        return Err(e);
    }
    Ok(files.iter().map(|(f, _)| (*f).to_string()).collect())
}
