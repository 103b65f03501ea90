//! The real-object stand-in's frame algebra and the end-of-episode success rule.

mod common;

use std::path::Path;

use zerobot_plan::{self as plan, StageConfig};
use zerobot_runtime::env::EnvContext;
use zerobot_runtime::learn::episodes::episode_horizon;
use zerobot_runtime::learn::episodes::{Acting, Learner, Sampling, Streams, run_episodes};
use zerobot_runtime::learn::eval::{EvalResult, eval_seeds, evaluate};
use zerobot_runtime::learn::net::ActorCritic;
use zerobot_runtime::learn::normalize::RunningMeanStd;
use zerobot_runtime::learn::train::EpisodeEnd;
use zerobot_runtime::math::SplitMix64;
use zerobot_runtime::shapes::Mesh;
use zerobot_runtime::transfer::{Judge, Perception, TrackingNoise};
use zerobot_runtime::{EnvConfig, Pose, Rotation, VecEnv, Vector};

/// slide_bowl with one push stage of 6 steps and 64 candidates.
fn bowl() -> EnvConfig {
    let mut config = common::slide_bowl();
    config.train.episode_steps = 6;
    config.train.action_space.stages = vec![StageConfig {
        name: "push".into(),
        contacts: vec![zerobot_plan::ContactKind::Push],
        policy_steps: 6,
    }];
    config
}

fn plan_pose(pose: Pose) -> plan::Pose {
    let t = pose.translation;
    let r = pose.rotation;
    plan::Pose {
        position: [f64::from(t.x), f64::from(t.y), f64::from(t.z)],
        quat_wxyz: [
            f64::from(r.w),
            f64::from(r.x),
            f64::from(r.y),
            f64::from(r.z),
        ],
    }
}

/// `config`'s object with its mesh written in another frame, `object_from_other` (an OBJ in
/// `dir`), and placed so that it is the same physical object in the same place.
fn in_another_frame(config: &EnvConfig, object_from_other: Pose, dir: &Path) -> EnvConfig {
    let assets = config.sim.object.assets.as_ref().expect("assets");
    let mesh = Mesh::load(&config.plan_dir.join(&assets.mesh), 1.0).expect("mesh");
    let other_from_object = object_from_other.inverse();
    let mut obj = String::new();
    for v in &mesh.vertices {
        let p = other_from_object.transform_point(*v);
        obj.push_str(&format!("v {} {} {}\n", p.x, p.y, p.z));
    }
    for t in &mesh.triangles {
        obj.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
    }
    let path = dir.join("other.obj");
    std::fs::write(&path, obj).expect("write the OBJ");
    let mut other = config.clone();
    let other_assets = other.sim.object.assets.as_mut().expect("assets");
    other_assets.mesh = path.display().to_string();
    let world_from_object = zerobot_runtime::math::pose_from_plan(&assets.world_from_object);
    other_assets.world_from_object = plan_pose(world_from_object * object_from_other);
    other
}

fn model(config: &EnvConfig) -> (ActorCritic, RunningMeanStd) {
    let learner = Learner::new(config, 1, Some(1)).expect("learner");
    common::untrained_policy(&learner, 7)
}

fn evaluate_in(
    context: EnvContext,
    trained: &EnvConfig,
    net: &(ActorCritic, RunningMeanStd),
) -> EvalResult {
    let mut learner = Learner::with_context(trained, context, 16, Some(1)).expect("learner");
    evaluate(&mut learner, &net.0, &net.1, 2, 5).expect("evaluation")
}

#[test]
fn the_same_mesh_in_another_frame_transfers_exactly_as_it_trained() {
    let real = bowl();
    let dir = tempfile::tempdir().expect("tempdir");
    // The trained mesh: the real bowl, its OBJ rotated 135° about z and moved (the control the
    // sweep issue describes: identical geometry, only the mesh frame differs).
    let object_from_trained = Pose::from_parts(
        Vector::new(0.02, -0.01, 0.005),
        Rotation::from_rotation_z(135f32.to_radians()),
    );
    let trained = in_another_frame(&real, object_from_trained, dir.path());
    let net = model(&trained);
    let own = evaluate_in(EnvContext::new(&trained).expect("scene"), &trained, &net);
    let perception =
        Perception::new(&real, &trained, TrackingNoise::default()).expect("perception");
    let frame = perception.real_from_trained;
    assert!(
        (frame.translation - object_from_trained.translation).length() < 1e-5
            && frame.rotation.angle_between(object_from_trained.rotation) < 1e-4,
        "real_from_trained {frame:?}"
    );
    // What the policy observes at the start of an episode is what it observed in training.
    let max_difference = |a: &[Vec<f32>], b: &[Vec<f32>]| {
        a.iter()
            .flatten()
            .zip(b.iter().flatten())
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max)
    };
    let seeds = [0u64, 1, 2, 3];
    let start_states = |context: EnvContext| {
        let mut envs = VecEnv::with_context(context, seeds.len(), Some(1)).expect("envs");
        envs.reset(&seeds).expect("reset")
    };
    let own_start = start_states(EnvContext::new(&trained).expect("scene"));
    let transfer_start =
        start_states(EnvContext::transfer(&real, perception.clone()).expect("scene"));
    let real_start = start_states(EnvContext::new(&real).expect("scene"));
    assert!(
        // The two objects settle a rounding error apart (0.4 mm, 0.4° here).
        max_difference(&own_start, &transfer_start) < 6e-3,
        "{own_start:?}\n{transfer_start:?}"
    );
    assert!(max_difference(&own_start, &real_start) > 0.01);

    let transfer = evaluate_in(
        EnvContext::transfer(&real, perception.clone()).expect("scene"),
        &trained,
        &net,
    );
    // A candidate is kept at exactly the teleport's margin from the object; the two worlds'
    // objects settle a rounding error apart, so a rare borderline candidate is refused.
    eprintln!("own {own:?}\ntransfer {transfer:?}");
    assert!(
        transfer.contacts_refused * 16 <= transfer.contacts_chosen,
        "{transfer:?}"
    );
    assert_eq!(transfer.contacts_chosen, own.contacts_chosen);
    assert_eq!(transfer.episodes, own.episodes);
    // The physics differs from the trained world only by the rounding of the rotated mesh.
    assert!(
        (transfer.mean_return - own.mean_return).abs() <= 0.02 * own.mean_return.abs(),
        "transfer {transfer:?} own {own:?}"
    );
    assert!(
        transfer.successes.abs_diff(own.successes) <= 2,
        "transfer {transfer:?} own {own:?}"
    );

    // The control that makes this a test: perceiving the trained mesh in the real mesh's frame
    // (what `--on-mesh reference` did) changes what the policy sees and does.
    let mut wrong = perception;
    wrong.real_from_trained = Pose::IDENTITY;
    let ignored = evaluate_in(
        EnvContext::transfer(&real, wrong).expect("scene"),
        &trained,
        &net,
    );
    eprintln!("ignored {ignored:?}");
    assert!(
        ignored.contacts_refused > 4 * transfer.contacts_refused.max(1)
            || (ignored.mean_return - own.mean_return).abs() > 0.05 * own.mean_return.abs(),
        "ignoring the frames changed nothing: {ignored:?} vs {own:?}"
    );
}

#[test]
fn tracking_noise_is_seeded_and_moves_the_perceived_pose_only() {
    let real = bowl();
    let noise = TrackingNoise {
        position_m: 0.01,
        rotation_rad: 5f32.to_radians(),
    };
    let perception = Perception::new(&real, &real, noise).expect("perception");
    let context = EnvContext::transfer(&real, perception).expect("scene");
    let mut a = VecEnv::with_context(context.clone(), 2, Some(1)).expect("envs");
    let mut b = VecEnv::with_context(context, 2, Some(1)).expect("envs");
    let (sa, sb) = (
        a.reset(&[3, 4]).expect("reset"),
        b.reset(&[3, 4]).expect("reset"),
    );
    assert_eq!(sa, sb, "the same seeds give the same tracker draws");
    for (env, state) in sa.iter().enumerate() {
        let true_position = a.object_pose(env).expect("pose").translation;
        let seen = Vector::new(state[0], state[1], state[2]);
        let error = (seen - true_position).length();
        assert!(error > 1e-4 && error < 0.06, "tracker error {error}");
    }
    assert_ne!(sa[0][0..3], sa[1][0..3]);
}

#[test]
fn success_at_the_end_is_judged_after_the_last_step_and_a_settle() {
    // The bowl starts in its goal (relative goal zero): with the any-step rule the first step
    // succeeds and ends the episode; judged at the end, steps before the last are not done and
    // not successes, the last one is.
    let mut config = bowl();
    config.train.goal = plan::Pose {
        position: [0.0, 0.0, 0.0],
        quat_wxyz: [1.0, 0.0, 0.0, 0.0],
    };
    let hold = zerobot_runtime::Action::default();
    let mut any = VecEnv::new(&config, 1, Some(1)).expect("envs");
    let first = any.step(&[hold]).expect("step");
    assert!(first.infos.successes[0] && first.dones[0]);

    let context = EnvContext::new(&config)
        .expect("scene")
        .with_judge(Judge::at_end(3));
    let mut end = VecEnv::with_context(context, 1, Some(1)).expect("envs");
    for step in 1..=3 {
        let result = end.step(&[hold]).expect("step");
        let last = step == 3;
        assert_eq!(result.dones[0], last, "step {step}");
        assert_eq!(result.infos.successes[0], last, "step {step}");
        assert_eq!(result.infos.truncations[0], last, "step {step}");
    }
}

#[test]
fn settled_training_episodes_are_judged_as_the_evaluations_judge() {
    let config = bowl();
    let horizon = episode_horizon(&config);
    // `settled` is the evaluations' own rule (`Judge::at_end`: the last step, then the settle);
    // the default `horizon` skips the settle.
    assert_eq!(
        EpisodeEnd::AtHorizonSettled.judge(&config),
        Judge::at_end(horizon)
    );
    assert_eq!(
        EpisodeEnd::AtHorizon.judge(&config),
        Judge::AtEnd {
            horizon,
            settle: false
        }
    );
    assert_eq!(EpisodeEnd::AtSuccess.judge(&config), Judge::AnyStep);
    // A run's two flags (`run.json`) give its rule back; one written before `settle` existed
    // (no flag: false) trains to the horizon without the settle, as it did.
    for end in [
        EpisodeEnd::AtSuccess,
        EpisodeEnd::AtHorizon,
        EpisodeEnd::AtHorizonSettled,
    ] {
        assert_eq!(EpisodeEnd::of(end.to_horizon(), end.settles()), end);
    }
    assert_eq!(EpisodeEnd::of(true, false), EpisodeEnd::AtHorizon);
    assert_eq!(EpisodeEnd::of(false, true), EpisodeEnd::AtSuccess);
}

#[test]
fn an_episode_run_to_its_end_counts_only_final_successes() {
    // A policy run to the end: every success it reports was judged at the last step.
    let config = bowl();
    let net = model(&config);
    let context = EnvContext::new(&config)
        .expect("scene")
        .with_judge(Judge::at_end(6));
    let mut learner = Learner::with_context(&config, context, 8, Some(1)).expect("learner");
    let acting = Acting {
        model: &net.0,
        observations: &net.1,
        sampling: Sampling::GREEDY,
        uniform_k: 0.0,
        temperature: 1.0,
        streams: Streams::PerEpisode,
    };
    let rollout = run_episodes(
        &mut learner,
        &eval_seeds(0, 0, 8),
        &acting,
        &mut SplitMix64::new(0),
    )
    .expect("episodes");
    for t in &rollout.trajectories {
        let ended_early = t.rewards.len() < 6;
        assert!(
            !(t.success && ended_early),
            "a success before the horizon: {} steps",
            t.rewards.len()
        );
    }
}
