//! `zerobot act RUN_DIR`: the deployed controller as a process speaking JSON lines on stdin and
//! stdout (the protocol is in docs/deploy.md). One line in, one line out; the first line out
//! (`ready`) describes the run. A line that cannot be understood gets an `error` line and
//! changes nothing; the process ends at the end of its input.

use std::collections::BTreeMap;
use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use serde::{Deserialize, Serialize};
use zerobot_compiler::plan::Algorithm;
use zerobot_runtime::deploy::{Command, Controller, DeployError};
use zerobot_runtime::env::{Fingers, Observed};
use zerobot_runtime::learn::train::load_policy;
use zerobot_runtime::math::quat_wxyz;
use zerobot_runtime::{Pose, Rotation, Vector};

use crate::commands::train::{read_run, run_env_config};

/// A quaternion this close to unit norm is used as it is (float rounding).
const UNIT_TOLERANCE: f32 = 1e-5;

/// The protocol's version, in the `ready` line.
pub const PROTOCOL: u32 = 1;

#[derive(Debug, clap::Args)]
pub struct ActArgs {
    /// A run directory written by `zerobot train`.
    pub run_dir: PathBuf,
}

/// A pose on the wire: position in metres, quaternion `[w, x, y, z]`, world frame.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WirePose {
    pub position: [f32; 3],
    pub quat_wxyz: [f32; 4],
}

impl WirePose {
    fn pose(&self, what: &str) -> Result<Pose, String> {
        let [w, x, y, z] = self.quat_wxyz;
        let rotation = Rotation::from_xyzw(x, y, z, w);
        let norm = rotation.length();
        if !norm.is_finite() || (norm - 1.0).abs() > 1e-3 {
            return Err(format!(
                "{what}: the quaternion's norm is {norm}, not 1 (give [w, x, y, z])"
            ));
        }
        if !self.position.iter().all(|v| v.is_finite()) {
            return Err(format!("{what}: the position is not finite"));
        }
        // A quaternion that is unit to float precision is taken as it is: normalising it again
        // changes its last bits, and the controller would see another state than the one sent.
        let rotation = if (norm - 1.0).abs() <= UNIT_TOLERANCE {
            rotation
        } else {
            rotation.normalize()
        };
        Ok(Pose::from_parts(
            Vector::from_array(self.position),
            rotation,
        ))
    }

    fn of(pose: &Pose) -> WirePose {
        WirePose {
            position: pose.translation.to_array(),
            quat_wxyz: quat_wxyz(pose.rotation),
        }
    }
}

/// What the robot reports.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WireObservation {
    /// The tracked pose of the trained mesh (`mesh.obj` of `zerobot export`): free objects.
    #[serde(default)]
    pub object: Option<WirePose>,
    /// Articulated objects: every link's tracked pose, by link name.
    #[serde(default)]
    pub links: BTreeMap<String, WirePose>,
    pub palm: WirePose,
    /// Each finger's origin (world frame)…
    #[serde(default)]
    pub fingers: Option<[[f32; 3]; 2]>,
    /// …or the finger joints' value in metres.
    #[serde(default)]
    pub finger_opening: Option<f32>,
}

/// One input line.
#[derive(Debug, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Request {
    /// A new episode: the scene at rest where it starts.
    Reset {
        #[serde(default)]
        seed: u64,
        observation: WireObservation,
    },
    /// The scene after the last command; after a contact, whether it was reached.
    Observe {
        observation: WireObservation,
        #[serde(default)]
        contact_reached: Option<bool>,
    },
}

/// One output line.
#[derive(Debug, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Reply {
    Ready {
        protocol: u32,
        task: String,
        variant: String,
        horizon: u32,
        control_dt_s: f64,
        links: Vec<String>,
        finger_open: f32,
        finger_closed: f32,
        palm_from_tcp: WirePose,
    },
    Contact {
        kind: &'static str,
        palm: WirePose,
        tcp: WirePose,
        fingers: &'static str,
        value: f32,
        point: [f32; 3],
        normal: [f32; 3],
    },
    Move {
        step: u32,
        tcp_translation: [f32; 3],
        tcp_rotation: [f32; 3],
        close: bool,
    },
    Done,
    Error {
        message: String,
    },
}

fn reply_of(command: Command) -> Reply {
    match command {
        Command::Contact {
            kind,
            world_from_palm,
            world_from_tcp,
            open,
            value,
            point,
            normal,
        } => Reply::Contact {
            kind: kind.name(),
            palm: WirePose::of(&world_from_palm),
            tcp: WirePose::of(&world_from_tcp),
            fingers: if open { "open" } else { "closed" },
            value,
            point,
            normal,
        },
        Command::Move {
            step,
            translation,
            rotation,
            close,
        } => Reply::Move {
            step,
            tcp_translation: translation,
            tcp_rotation: rotation,
            close,
        },
        Command::Done => Reply::Done,
    }
}

fn observed(observation: &WireObservation, links: &[String]) -> Result<Observed, String> {
    let world_from_object = observation
        .object
        .as_ref()
        .map(|p| p.pose("object"))
        .transpose()?;
    let mut world_from_links = Vec::with_capacity(links.len());
    if !links.is_empty() {
        if let Some(unknown) = observation.links.keys().find(|k| !links.contains(k)) {
            return Err(format!(
                "links: no link `{unknown}` in the articulation (its links: {})",
                links.join(", ")
            ));
        }
        for name in links {
            let pose = observation.links.get(name).ok_or_else(|| {
                format!(
                    "links: `{name}` is missing; every link's tracked pose is needed ({})",
                    links.join(", ")
                )
            })?;
            world_from_links.push(pose.pose(&format!("links.{name}"))?);
        }
    } else if world_from_object.is_none() {
        return Err("object: the tracked pose of the trained mesh is missing".into());
    }
    let fingers = match (observation.fingers, observation.finger_opening) {
        (Some(p), None) => Fingers::Positions([Vector::from_array(p[0]), Vector::from_array(p[1])]),
        (None, Some(q)) if q.is_finite() => Fingers::Opening(q),
        (None, Some(q)) => return Err(format!("finger_opening: {q} is not finite")),
        _ => {
            return Err(
                "give the fingers as `fingers` (two positions) or `finger_opening` (metres), one of them"
                    .into(),
            );
        }
    };
    Ok(Observed {
        world_from_object,
        world_from_links,
        world_from_palm: observation.palm.pose("palm")?,
        fingers,
    })
}

pub fn act(args: &ActArgs) -> ExitCode {
    match serve(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}

fn serve(args: &ActArgs) -> Result<(), String> {
    let (info, plan) = read_run(&args.run_dir)?;
    let config = run_env_config(&plan, &info)?;
    if config.train.algorithm == Algorithm::Cem {
        return Err(format!(
            "{} learned an open-loop action sequence ({}), not a closed-loop policy: there is \
             nothing to act with",
            args.run_dir.display(),
            info.variant
        ));
    }
    let (observation_size, action_size) =
        zerobot_runtime::learn::episodes::network_sizes(&config).map_err(|e| e.to_string())?;
    let (model, state) = load_policy(&args.run_dir, &config, observation_size, action_size)
        .map_err(|e| e.to_string())?;
    let model = burn::module::Module::valid(&model);
    let mut controller =
        Controller::new(&config, model, state.observations).map_err(|e| e.to_string())?;
    let scene = controller.learner().vec_env.context().scene.clone();
    let links: Vec<String> = scene
        .articulation
        .as_ref()
        .map(|m| m.links.iter().map(|l| l.name.clone()).collect())
        .unwrap_or_default();
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let mut say = |reply: &Reply| -> Result<(), String> {
        let line = serde_json::to_string(reply).map_err(|e| e.to_string())?;
        writeln!(out, "{line}")
            .and_then(|()| out.flush())
            .map_err(|e| format!("cannot write to stdout: {e}"))
    };
    say(&Reply::Ready {
        protocol: PROTOCOL,
        task: plan.task.name.clone(),
        variant: info.variant.clone(),
        horizon: controller.horizon(),
        control_dt_s: config.sim.physics_dt * f64::from(config.sim.substeps.max(1)),
        links: links.clone(),
        finger_open: scene.gripper.open_value(),
        finger_closed: scene.gripper.closed_value(),
        palm_from_tcp: WirePose::of(&scene.gripper.palm_from_tcp),
    })?;
    for (number, line) in std::io::stdin().lock().lines().enumerate() {
        let line = line.map_err(|e| format!("cannot read stdin: {e}"))?;
        if line.trim().is_empty() {
            continue;
        }
        let reply = match serde_json::from_str::<Request>(&line) {
            Err(e) => Reply::Error {
                message: format!("line {}: {e}", number + 1),
            },
            Ok(request) => {
                let answered = match request {
                    Request::Reset { seed, observation } => observed(&observation, &links)
                        .and_then(|o| controller.reset(seed, &o).map_err(describe)),
                    Request::Observe {
                        observation,
                        contact_reached,
                    } => observed(&observation, &links)
                        .and_then(|o| controller.observe(&o, contact_reached).map_err(describe)),
                };
                match answered {
                    Ok(command) => reply_of(command),
                    Err(message) => Reply::Error {
                        message: format!("line {}: {message}", number + 1),
                    },
                }
            }
        };
        say(&reply)?;
    }
    Ok(())
}

fn describe(error: DeployError) -> String {
    error.to_string()
}
