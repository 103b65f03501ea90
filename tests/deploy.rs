//! Taking a policy to a robot: `zerobot export` (ONNX networks that a real ONNX runtime runs to
//! the same numbers as burn) and `zerobot act` (the controller process, driven here through the
//! simulator as if it were the robot: the same episodes as `zerobot eval`).

mod common;

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

use common::{stderr, tiny_run, zerobot};
use serde_json::{Value, json};
use zerobot_runtime::env::{Action, Env, EnvContext};
use zerobot_runtime::error::EnvError;
use zerobot_runtime::learn::episodes::{Learner, episode_horizon};
use zerobot_runtime::learn::eval::eval_seeds;
use zerobot_runtime::learn::net::ActorCritic;
use zerobot_runtime::learn::train::{TrainState, load_policy};
use zerobot_runtime::math::quat_wxyz;
use zerobot_runtime::transfer::Judge;
use zerobot_runtime::{EnvConfig, Pose, Rotation, Vector};

/// One tiny slide_bowl run shared by the tests of this file (trained once).
fn run() -> &'static Path {
    static RUN: OnceLock<PathBuf> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("deploy_tests");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        tiny_run("tasks/slide_bowl.yaml", &dir)
    })
}

/// The run's trained env config, as `zerobot eval` builds it.
fn run_config(run: &Path) -> EnvConfig {
    let info: Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("run.json")).unwrap()).unwrap();
    let plan = zerobot_compiler::plan::read_plan(&run.join("plan.json")).unwrap();
    EnvConfig::from_plan(
        &plan,
        Path::new(info["plan_dir"].as_str().unwrap()),
        info["variant"].as_str().unwrap(),
    )
    .unwrap()
}

fn tract_rows(model: &[u8], rows: &[Vec<f32>]) -> Vec<f32> {
    use tract_onnx::prelude::*;
    let plan = tract_onnx::onnx()
        .model_for_read(&mut &model[..])
        .expect("tract reads the model")
        .into_optimized()
        .expect("tract optimises it")
        .into_runnable()
        .expect("tract plans it");
    let input = Tensor::from_shape(&[rows.len(), rows[0].len()], &rows.concat()).unwrap();
    let outputs = plan.run(tvec!(input.into())).expect("tract runs it");
    outputs[0]
        .try_as_plain_ram()
        .and_then(|view| view.as_slice::<f32>().map(<[f32]>::to_vec))
        .expect("f32 output")
}

/// `zerobot export RUN -o POLICY_DIR`, which must succeed.
fn export(run: &Path, policy_dir: &Path) {
    let exported = zerobot(
        &[
            "export",
            run.to_str().unwrap(),
            "-o",
            policy_dir.to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(exported.status.code(), Some(0), "{}", stderr(&exported));
}

/// Raw `states` normalised by a run's statistics, as one batch on `model`'s device.
fn normalized_batch(
    states: &[Vec<f32>],
    stats: &TrainState,
    model: &ActorCritic,
) -> burn::tensor::Tensor<2> {
    let rows: Vec<f32> = states
        .iter()
        .flat_map(|s| stats.observations.normalize(s))
        .collect();
    zerobot_runtime::learn::net::matrix(
        rows,
        states.len(),
        stats.observations.mean.len(),
        &model.log_std.val().device(),
    )
}

#[test]
fn the_exported_networks_compute_what_burn_computes_on_recorded_states() {
    let run = run();
    let out = tempfile::tempdir().unwrap();
    let policy_dir = out.path().join("policy");
    export(run, &policy_dir);
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(policy_dir.join("manifest.json")).unwrap())
            .unwrap();
    assert_eq!(manifest["format"], 1);
    assert_eq!(manifest["task"], "slide_bowl");
    assert_eq!(manifest["action"]["kind"], "contact");
    assert_eq!(manifest["action"]["size"], 6);
    // The files are listed with their hashes, and the trained mesh is the plan's.
    for file in manifest["files"].as_array().unwrap() {
        let bytes = std::fs::read(policy_dir.join(file["path"].as_str().unwrap())).unwrap();
        assert_eq!(file["blake3"], blake3::hash(&bytes).to_hex().to_string());
    }
    let config = run_config(run);
    let assets = config.sim.object.assets.as_ref().unwrap();
    assert_eq!(
        std::fs::read(policy_dir.join("mesh.obj")).unwrap(),
        std::fs::read(config.plan_dir.join(&assets.mesh)).unwrap()
    );

    // States recorded along a scripted episode (reset, contact, pushes), raw.
    let learner = Learner::new(&config, 1, Some(1)).unwrap();
    let context = learner.vec_env.context();
    let parts = manifest["observation"]["parts"].as_array().unwrap();
    let size: u64 = parts.iter().map(|p| p["size"].as_u64().unwrap()).sum();
    assert_eq!(size as usize, learner.observation_size);
    let mut states = Vec::new();
    for seed in 0..3u64 {
        let mut env = Env::new(context, seed);
        states.push(env.state(context));
        for k in 0..6 {
            let action = Action {
                translation: [0.01, -0.004 * k as f32, -0.01],
                rotation: [0.0, 0.0, 0.02],
                close: true,
            };
            env.step(context, &action);
            states.push(env.state(context));
        }
    }
    let (model, state) =
        load_policy(run, &config, learner.observation_size, learner.action_size).unwrap();
    let model = burn::module::Module::valid(&model);
    let batch = || normalized_batch(&states, &state, &model);
    let burn_means = zerobot_runtime::learn::net::host(model.policy.forward(batch()));
    let burn_values = zerobot_runtime::learn::net::host(model.values(batch()));
    let onnx_means = tract_rows(
        &std::fs::read(policy_dir.join("policy.onnx")).unwrap(),
        &states,
    );
    let onnx_values = tract_rows(
        &std::fs::read(policy_dir.join("value.onnx")).unwrap(),
        &states,
    );
    assert_eq!(onnx_means.len(), burn_means.len());
    assert_eq!(onnx_values.len(), burn_values.len());
    for (what, onnx, burn) in [
        ("policy", &onnx_means, &burn_means),
        ("value", &onnx_values, &burn_values),
    ] {
        for (i, (a, b)) in onnx.iter().zip(burn.iter()).enumerate() {
            assert!((a - b).abs() <= 1e-5, "{what}[{i}]: onnx {a} vs burn {b}");
        }
    }

    // A second export into the same, now full, directory is refused and changes nothing.
    let again = zerobot(
        &[
            "export",
            run.to_str().unwrap(),
            "-o",
            policy_dir.to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(again.status.code(), Some(1));
    assert!(
        stderr(&again).contains("is not empty"),
        "{}",
        stderr(&again)
    );
}

#[test]
fn a_run_with_a_selection_critic_exports_it_as_the_value_network() {
    // A copy of slide_bowl with `selection_ema` and no baselines (acdc_nn's would need the mesh
    // library beside it), beside copies of the files it names.
    let task = std::fs::read_to_string("tasks/slide_bowl.yaml")
        .unwrap()
        .lines()
        .filter(|line| !line.starts_with("baselines:"))
        .collect::<Vec<_>>()
        .join("\n")
        .replace(
            "  success_threshold: 0.8\n",
            "  success_threshold: 0.8\n  contact_sampler:\n    selection_ema: 0.5\n",
        );
    assert!(task.contains("selection_ema: 0.5") && !task.contains("acdc_nn"));
    let dir = tempfile::tempdir().unwrap();
    for file in [
        "slide_bowl/view/rgb.png",
        "slide_bowl/view/depth.png",
        "slide_bowl/view/mask.png",
        "objects/bowl/generated.obj",
        "objects/bowl/reference.obj",
    ] {
        let to = dir.path().join("assets").join(file);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(Path::new("tasks/assets").join(file), to).unwrap();
    }
    let task_file = dir.path().join("slide_bowl_ema.yaml");
    std::fs::write(&task_file, task).unwrap();
    let run = tiny_run(task_file.to_str().unwrap(), dir.path());
    let policy_dir = dir.path().join("policy");
    export(&run, &policy_dir);

    let config = run_config(&run);
    assert_eq!(config.train.action_space.sampler.selection_ema, 0.5);
    let learner = Learner::new(&config, 1, Some(1)).unwrap();
    let context = learner.vec_env.context();
    let states: Vec<Vec<f32>> = (0..4u64)
        .map(|seed| Env::new(context, seed).state(context))
        .collect();
    let (model, stats) =
        load_policy(&run, &config, learner.observation_size, learner.action_size).unwrap();
    let model = burn::module::Module::valid(&model);
    assert!(model.selection.is_some());
    let batch = || normalized_batch(&states, &stats, &model);
    let contact = zerobot_runtime::learn::net::host(model.contact_values(batch()));
    let value = zerobot_runtime::learn::net::host(model.values(batch()));
    let onnx = tract_rows(
        &std::fs::read(policy_dir.join("value.onnx")).unwrap(),
        &states,
    );
    // value.onnx is what contacts are chosen by: the selection critic, which one update has
    // moved only half way to V.
    for (i, (a, b)) in onnx.iter().zip(&contact).enumerate() {
        assert!(
            (a - b).abs() <= 1e-5,
            "value[{i}]: onnx {a} vs the selection critic {b}"
        );
    }
    assert!(
        contact
            .iter()
            .zip(&value)
            .any(|(a, b)| (a - b).abs() > 1e-4),
        "{contact:?} {value:?}"
    );
}

/// The `zerobot act` process of `run`.
struct Act {
    child: std::process::Child,
    lines: std::io::Lines<BufReader<std::process::ChildStdout>>,
}

impl Act {
    fn start(run: &Path) -> (Act, Value) {
        let mut child = Command::new(env!("CARGO_BIN_EXE_zerobot"))
            .env(
                "ZEROBOT_BUILD_DIR",
                std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("build"),
            )
            .args(["act", run.to_str().unwrap()])
            .current_dir(common::ROOT)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
        let ready: Value = serde_json::from_str(&lines.next().unwrap().unwrap()).unwrap();
        (Act { child, lines }, ready)
    }

    fn send(&mut self, message: &Value) -> Value {
        let stdin = self.child.stdin.as_mut().unwrap();
        writeln!(stdin, "{message}").unwrap();
        stdin.flush().unwrap();
        serde_json::from_str(&self.lines.next().expect("a reply").unwrap()).unwrap()
    }

    fn send_text(&mut self, text: &str) -> Value {
        let stdin = self.child.stdin.as_mut().unwrap();
        writeln!(stdin, "{text}").unwrap();
        stdin.flush().unwrap();
        serde_json::from_str(&self.lines.next().expect("a reply").unwrap()).unwrap()
    }
}

impl Drop for Act {
    fn drop(&mut self) {
        drop(self.child.stdin.take());
        let _ = self.child.wait();
    }
}

fn wire_pose(pose: &Pose) -> Value {
    json!({"position": pose.translation.to_array(), "quat_wxyz": quat_wxyz(pose.rotation)})
}

fn pose_of(value: &Value) -> Pose {
    let p: Vec<f32> = serde_json::from_value(value["position"].clone()).unwrap();
    let q: Vec<f32> = serde_json::from_value(value["quat_wxyz"].clone()).unwrap();
    Pose::from_parts(
        Vector::new(p[0], p[1], p[2]),
        Rotation::from_xyzw(q[1], q[2], q[3], q[0]),
    )
}

/// What the simulated robot reports: the object's pose (the trained mesh: this is its world),
/// the palm's, and the fingers' positions.
fn observation(env: &Env, context: &EnvContext) -> Value {
    let bodies = &env.world.physics.bodies;
    let finger = |i: usize| {
        bodies
            .get(env.world.gripper.fingers[i])
            .unwrap()
            .translation()
    };
    json!({
        "object": wire_pose(&env.world.object_pose(&context.scene)),
        "palm": wire_pose(bodies.get(env.world.gripper.palm).unwrap().position()),
        "fingers": [finger(0).to_array(), finger(1).to_array()],
    })
}

#[test]
fn act_driven_through_the_simulator_reproduces_eval_on_the_same_seeds() {
    let run = run();
    let envs = 4;
    let eval = zerobot(
        &[
            "eval",
            run.to_str().unwrap(),
            "--envs",
            &envs.to_string(),
            "--episodes",
            "1",
            "--json",
        ],
        &[],
    );
    assert_eq!(eval.status.code(), Some(0), "{}", stderr(&eval));
    let expected: Value = serde_json::from_slice(&eval.stdout).unwrap();

    let config = run_config(run);
    let context = EnvContext::new(&config)
        .unwrap()
        .with_judge(Judge::at_end(episode_horizon(&config)));
    let (mut act, ready) = Act::start(run);
    assert_eq!(ready["type"], "ready");
    assert_eq!(ready["horizon"], episode_horizon(&config));
    let (mut successes, mut returns, mut chosen, mut refused, mut moves) = (0, 0.0f64, 0, 0, 0);
    for seed in eval_seeds(0, 0, envs) {
        let mut env = Env::new(&context, seed);
        let mut reply = act.send(&json!({
            "type": "reset", "seed": seed, "observation": observation(&env, &context)
        }));
        let mut episode_return = 0.0f64;
        loop {
            match reply["type"].as_str().unwrap() {
                "contact" => {
                    chosen += 1;
                    let open = reply["fingers"] == "open";
                    let reached =
                        match env.teleport_gripper(&context, pose_of(&reply["palm"]), open) {
                            Ok(()) => true,
                            Err(EnvError::TeleportCollides { .. }) => false,
                            Err(other) => panic!("{other}"),
                        };
                    refused += usize::from(!reached);
                    reply = act.send(&json!({
                        "type": "observe",
                        "observation": observation(&env, &context),
                        "contact_reached": reached,
                    }));
                }
                "move" => {
                    moves += 1;
                    let v = |key: &str| -> [f32; 3] {
                        serde_json::from_value(reply[key].clone()).unwrap()
                    };
                    let action = Action {
                        translation: v("tcp_translation"),
                        rotation: v("tcp_rotation"),
                        close: reply["close"].as_bool().unwrap(),
                    };
                    let outcome = env.step(&context, &action);
                    episode_return += f64::from(outcome.reward);
                    if outcome.done() {
                        successes += usize::from(outcome.success);
                        break;
                    }
                    reply = act.send(&json!({
                        "type": "observe", "observation": observation(&env, &context)
                    }));
                }
                other => panic!("unexpected reply {other}: {reply}"),
            }
        }
        returns += episode_return;
    }
    assert!(moves >= envs * 20, "{moves} moves");
    assert_eq!(expected["successes"], successes, "eval {expected}");
    assert_eq!(expected["contacts_chosen"], chosen, "eval {expected}");
    assert_eq!(expected["contacts_refused"], refused, "eval {expected}");
    let mean = returns / envs as f64;
    let eval_mean = expected["mean_return"].as_f64().unwrap();
    assert!(
        (mean - eval_mean).abs() <= 1e-9 * eval_mean.abs().max(1.0),
        "act's mean return {mean} vs eval's {eval_mean}: the episodes differ"
    );
}

#[test]
fn act_answers_a_bad_line_with_an_error_and_goes_on() {
    let run = run();
    let config = run_config(run);
    let context = EnvContext::new(&config).unwrap();
    let env = Env::new(&context, 7);
    let (mut act, _) = Act::start(run);
    let early = act.send(&json!({"type": "observe", "observation": observation(&env, &context)}));
    assert_eq!(early["type"], "error");
    assert!(
        early["message"]
            .as_str()
            .unwrap()
            .contains("send a reset first"),
        "{early}"
    );
    let garbled = act.send_text("{\"type\": \"reset\", \"seed\": 1,");
    assert_eq!(garbled["type"], "error");
    assert!(
        garbled["message"].as_str().unwrap().starts_with("line 2:"),
        "{garbled}"
    );
    let mut no_object = observation(&env, &context);
    no_object.as_object_mut().unwrap().remove("object");
    let missing = act.send(&json!({"type": "reset", "observation": no_object}));
    assert_eq!(missing["type"], "error");
    assert!(
        missing["message"]
            .as_str()
            .unwrap()
            .contains("object: the tracked pose"),
        "{missing}"
    );
    let mut bad_quat = observation(&env, &context);
    bad_quat["palm"]["quat_wxyz"] = json!([2.0, 0.0, 0.0, 0.0]);
    let refused = act.send(&json!({"type": "reset", "observation": bad_quat}));
    assert!(
        refused["message"]
            .as_str()
            .unwrap()
            .contains("palm: the quaternion's norm is 2"),
        "{refused}"
    );
    // After all that, a good episode start works: the first command is a contact (slide_bowl
    // starts with a push stage), and it must be answered with whether it was reached.
    let first =
        act.send(&json!({"type": "reset", "seed": 3, "observation": observation(&env, &context)}));
    assert_eq!(first["type"], "contact", "{first}");
    assert_eq!(first["kind"], "push");
    let unanswered =
        act.send(&json!({"type": "observe", "observation": observation(&env, &context)}));
    assert!(
        unanswered["message"]
            .as_str()
            .unwrap()
            .contains("whether it was reached"),
        "{unanswered}"
    );
}
