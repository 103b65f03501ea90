//! The learning side: the contact sampler's geometry, PPO on an analytic problem, resume and
//! evaluation determinism. Learning the paper's tasks at full size is a benchmark
//! (docs/benchmarks.md), not a test.

mod common;

use burn::module::Module;
use burn::optim::AdamConfig;
use zerobot_plan::{PpoConfig, StageConfig};
use zerobot_runtime::contact::{
    Cell, ContactKind, ContactSampler, MAX_PUSH_TILT, OCTREE_LEVELS, octree_candidate,
};
use zerobot_runtime::env::{Env, EnvContext};
use zerobot_runtime::learn::cem::{CemTrainer, evaluate_sequence};
use zerobot_runtime::learn::episodes::{Learner, Sampling};
use zerobot_runtime::learn::eval::{EvalHooks, evaluate, evaluate_observed};
use zerobot_runtime::learn::net::{ActorCritic, host, matrix};
use zerobot_runtime::learn::ppo::{Batch, Hyper, gae, gaussian_log_prob, update};
use zerobot_runtime::learn::train::{
    TrainOptions, Trainer, has_selection_critic, load_policy, training_device,
};
use zerobot_runtime::math::SplitMix64;
use zerobot_runtime::{EnvConfig, Vector};

/// slide_bowl with a short push stage and small networks: what the loop tests run.
fn small_config(stage: &[&str]) -> EnvConfig {
    let mut config = common::slide_bowl();
    config.train.episode_steps = 4;
    config.train.checkpoint_every = 1;
    config.train.action_space.stages = vec![StageConfig {
        name: "contact".into(),
        contacts: stage
            .iter()
            .filter_map(|s| zerobot_plan::ContactKind::from_name(s))
            .collect(),
        policy_steps: 4,
    }];
    config.train.action_space.sampler.candidates = 16;
    config.train.ppo = Some(PpoConfig {
        learning_rate: 1e-3,
        gamma: 0.99,
        gae_lambda: 0.95,
        clip: 0.2,
        rollout_steps: 4,
        epochs: 2,
        minibatches: 2,
        value_coef: 0.5,
        entropy_coef: 0.0,
        max_grad_norm: 0.5,
        hidden: vec![16, 16],
        normalize_observations: true,
        normalize_rewards: true,
        target_kl: None,
    });
    config
}

#[test]
fn surface_points_are_uniform_by_area() {
    let config = common::slide_bowl();
    let context = EnvContext::new(&config).expect("scene");
    let sampler = ContactSampler::new(&context);
    let mesh = &context.scene.object_surface;
    // The area-weighted centroid of the surface, exactly.
    let (mut weighted, mut area) = (Vector::ZERO, 0.0f32);
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
        let tri_area = (b - a).cross(c - a).length() * 0.5;
        weighted += (a + b + c) / 3.0 * tri_area;
        area += tri_area;
    }
    let expected = weighted / area;
    let mut rng = SplitMix64::new(3);
    let n = 40_000;
    let mut mean = Vector::ZERO;
    let mut above = 0usize;
    for _ in 0..n {
        let (p, _) = sampler.surface_point(&mut rng).expect("a surface");
        mean += p / n as f32;
        above += usize::from(p.z > expected.z);
    }
    assert!(
        (mean - expected).length() < 1.5e-3,
        "sampled mean {mean:?} vs area centroid {expected:?}"
    );
    // A wrong sampler (uniform over triangles, or over vertices) moves the mean by centimetres
    // on this mesh; the half above the centroid's height is neither empty nor everything.
    assert!(above > n / 10 && above < n * 9 / 10);
}

#[test]
fn candidates_are_collision_free_and_of_the_stage_types() {
    let config = common::slide_bowl();
    let context = EnvContext::new(&config).expect("scene");
    let env = Env::new(&context, 5);
    let sampler = ContactSampler::new(&context);
    let gripper = &context.scene.gripper;
    let mut rng = SplitMix64::new(9);
    for kinds in [
        vec![ContactKind::Push],
        vec![ContactKind::Grasp],
        vec![ContactKind::Push, ContactKind::Grasp],
    ] {
        let sampled = sampler.sample(&env, &context, &kinds, 400, &mut rng);
        assert_eq!(sampled.drawn, 400);
        assert!(
            sampled.candidates.len() >= 10,
            "{kinds:?}: only {} valid of 400",
            sampled.candidates.len()
        );
        let mut seen = Vec::new();
        for c in &sampled.candidates {
            assert!(kinds.contains(&c.kind), "{:?} not in {kinds:?}", c.kind);
            if !seen.contains(&c.kind) {
                seen.push(c.kind);
            }
            let q = if c.kind.open() {
                gripper.open_value()
            } else {
                gripper.closed_value()
            };
            assert_eq!(
                env.first_obstacle_near(&context, &c.world_from_palm, q),
                None,
                "a returned candidate touches something"
            );
            let mut copy = Env::new(&context, 5);
            copy.teleport_gripper(&context, c.world_from_palm, c.kind.open())
                .expect("a valid candidate teleports");
            let approach = c.world_from_palm.rotation * Vector::Z;
            let closing = c.world_from_palm.rotation * Vector::Y;
            match c.kind {
                // The approach is the inward normal tilted down by at most MAX_PUSH_TILT.
                ContactKind::Push => assert!(
                    approach.dot(-c.normal) >= MAX_PUSH_TILT.cos() - 1e-3,
                    "push approach {approach:?} vs normal {:?}",
                    c.normal
                ),
                // The fingers close along the normal, and the approach is normal to it.
                ContactKind::Grasp => {
                    assert!(closing.dot(c.normal).abs() > 0.999);
                    assert!(approach.dot(c.normal).abs() < 1e-3);
                }
            }
        }
        assert_eq!(seen.len(), kinds.len(), "every allowed type occurs");
    }
}

/// The teleport test (the contact sampler's filter) refuses a pose exactly when a gripper shape
/// comes within the margin of an obstacle. Palm poses drawn around the bowl, from well clear to
/// deep inside, both finger openings, each judged by parry's `distance` against every obstacle.
/// Catches a box prefilter that skips a near pair, and parry's `contact` taken at its word: its
/// GJK may report a pair 4–14 mm apart for a 2 mm prediction.
#[test]
fn the_teleport_test_answers_as_the_exact_query_alone() {
    use zerobot_runtime::env::TELEPORT_MARGIN;
    use zerobot_runtime::{Pose, Rotation};
    let config = common::slide_bowl();
    let context = EnvContext::new(&config).expect("scene");
    let env = Env::new(&context, 5);
    let gripper = &context.scene.gripper;
    let bowl = env.world.object_pose(&context.scene).translation;
    let mut rng = SplitMix64::new(17);
    let (mut near, mut clear, mut close_calls) = (0, 0, 0);
    for i in 0..3000 {
        let q = if i % 2 == 0 {
            gripper.open_value()
        } else {
            gripper.closed_value()
        };
        let offset = Vector::new(
            rng.uniform(-0.15, 0.15) as f32,
            rng.uniform(-0.15, 0.15) as f32,
            rng.uniform(-0.05, 0.2) as f32,
        );
        let axis = Vector::new(
            rng.uniform(-1.0, 1.0) as f32,
            rng.uniform(-1.0, 1.0) as f32,
            rng.uniform(-1.0, 1.0) as f32,
        )
        .normalize_or(Vector::Z);
        let angle = rng.uniform(0.0, std::f64::consts::PI) as f32;
        let palm = Pose::from_parts(bowl + offset, Rotation::from_axis_angle(axis, angle));
        let shapes = gripper.world_shapes(&palm, q);
        let mut nearest = f32::INFINITY;
        for (handle, _) in &env.world.obstacles {
            let collider = &env.world.physics.colliders[*handle];
            for (pose, shape) in &shapes {
                let d = rapier3d::parry::query::distance(
                    pose,
                    shape.as_ref(),
                    collider.position(),
                    collider.shape(),
                )
                .expect("the scene's shape pairs are supported");
                nearest = nearest.min(d.distance);
            }
        }
        // Poses within a micrometre of the margin itself are left to rounding.
        if (nearest - TELEPORT_MARGIN).abs() < 1e-6 {
            continue;
        }
        let exact = nearest <= TELEPORT_MARGIN;
        assert_eq!(
            env.first_obstacle_near(&context, &palm, q).is_some(),
            exact,
            "pose {i}: nearest obstacle {nearest} m, {palm:?}, q {q}"
        );
        if exact {
            near += 1
        } else {
            clear += 1
        }
        if nearest > TELEPORT_MARGIN && nearest < TELEPORT_MARGIN + 0.015 {
            close_calls += 1;
        }
    }
    // Both answers and poses near the margin itself occur.
    assert!(near > 300 && clear > 300, "{near} near, {clear} clear");
    assert!(
        close_calls > 50,
        "{close_calls} clear poses within 15 mm of the margin"
    );
}

#[test]
fn gae_of_a_terminal_episode_is_the_discounted_return_minus_values() {
    let rewards = [-1.0, -0.5, 2.0];
    let values = [0.2, -0.1, 0.4];
    let (adv, ret) = gae(&rewards, &values, 0.0, 0.9, 1.0);
    let g2 = 2.0;
    let g1 = -0.5 + 0.9 * g2;
    let g0 = -1.0 + 0.9 * g1;
    for (i, g) in [g0, g1, g2].iter().enumerate() {
        assert!((ret[i] - g).abs() < 1e-5 && (adv[i] - (g - values[i])).abs() < 1e-5);
    }
}

/// A one-step problem with a known optimum: observation s ∈ [−1, 1]², reward −(a − a*(s))² per
/// action dimension with a*(s) = (0.5·s₀ − 0.3, −0.4·s₁). PPO has to find the linear map.
/// The optimal action of the analytic bandit in state `s`.
fn bandit_optimum(s: &[f32]) -> [f32; 2] {
    [0.5 * s[0] - 0.3, -0.4 * s[1]]
}

/// PPO's settings for the analytic bandit: 4 epochs of 4 minibatches.
fn bandit_hyper(target_kl: Option<f32>) -> Hyper {
    Hyper {
        learning_rate: 3e-3,
        clip: 0.2,
        epochs: 4,
        minibatches: 4,
        value_coef: 0.5,
        entropy_coef: 0.0,
        max_grad_norm: 0.5,
        target_kl,
        anchor_coef: 0.0,
    }
}

/// One rollout of the analytic bandit (512 one-step episodes, reward minus the squared distance
/// to [`bandit_optimum`]) drawn from `model`'s policy.
fn bandit_batch(model: &ActorCritic, rng: &mut SplitMix64, device: &burn::tensor::Device) -> Batch {
    let inference = model.valid();
    let n = 512;
    let obs: Vec<f32> = (0..2 * n).map(|_| rng.uniform(-1.0, 1.0) as f32).collect();
    let mean = host(inference.policy.forward(matrix(obs.clone(), n, 2, device)));
    let values = host(inference.values(matrix(obs.clone(), n, 2, device)));
    let log_std = host(inference.log_std.val());
    let mut batch = Batch {
        observation_size: 2,
        action_size: 2,
        observations: obs.clone(),
        ..Batch::default()
    };
    for i in 0..n {
        let m = &mean[2 * i..2 * i + 2];
        let a: Vec<f32> = m
            .iter()
            .zip(&log_std)
            .map(|(m, s)| m + s.exp() * rng.normal() as f32)
            .collect();
        let target = bandit_optimum(&obs[2 * i..2 * i + 2]);
        let reward = -((a[0] - target[0]).powi(2) + (a[1] - target[1]).powi(2));
        let (adv, ret) = gae(&[reward], &[values[i]], 0.0, 0.99, 0.95);
        batch.log_probs.push(gaussian_log_prob(&a, m, &log_std));
        batch.actions.extend(a);
        batch.advantages.extend(adv);
        batch.returns.extend(ret);
    }
    batch
}

#[test]
fn ppo_learns_an_analytic_bandit_in_seconds() {
    let device = training_device();
    let mut model = ActorCritic::new(2, 2, &[32, 32], -0.7, 1, &device);
    let mut optimizer = AdamConfig::new().with_epsilon(1e-5).init();
    let hyper = bandit_hyper(None);
    let mut rng = SplitMix64::new(4);
    let error = |model: &ActorCritic, rng: &mut SplitMix64| {
        let obs: Vec<f32> = (0..512).map(|_| rng.uniform(-1.0, 1.0) as f32).collect();
        let mean = host(
            model
                .valid()
                .policy
                .forward(matrix(obs.clone(), 256, 2, &device)),
        );
        (0..256)
            .map(|i| {
                let a = bandit_optimum(&obs[2 * i..2 * i + 2]);
                ((mean[2 * i] - a[0]).powi(2) + (mean[2 * i + 1] - a[1]).powi(2)).sqrt()
            })
            .sum::<f32>()
            / 256.0
    };
    let before = error(&model, &mut rng);
    for _ in 0..60 {
        let batch = bandit_batch(&model, &mut rng, &device);
        let (next, stats) = update(model, &mut optimizer, &batch, &hyper, &mut rng, &device);
        assert!(stats.grad_norm.is_finite() && stats.value_loss.is_finite());
        model = next;
    }
    let after = error(&model, &mut rng);
    assert!(
        before > 0.3 && after < 0.08,
        "mean distance to the optimal action: {before} before, {after} after"
    );
}

#[test]
fn a_target_kl_stops_the_update_after_the_epoch_that_passes_it() {
    let device = training_device();
    let start = ActorCritic::new(2, 2, &[32, 32], -0.7, 1, &device);
    let batch = bandit_batch(&start, &mut SplitMix64::new(5), &device);
    let run = |target_kl: Option<f32>| {
        let hyper = bandit_hyper(target_kl);
        let mut optimizer = AdamConfig::new().with_epsilon(1e-5).init();
        let (model, stats) = update(
            start.clone(),
            &mut optimizer,
            &batch,
            &hyper,
            &mut SplitMix64::new(6),
            &device,
        );
        (model.flat_parameters(), stats)
    };
    let (all, full) = run(None);
    assert_eq!(full.epochs, 4);
    assert!(full.approx_kl > 0.0);
    // A target below the first epoch's divergence stops after it.
    let (_, stopped) = run(Some(full.approx_kl * 1e-3));
    assert_eq!(stopped.epochs, 1);
    // One above every epoch's changes nothing, bit for bit.
    let (same, unstopped) = run(Some(1e3));
    assert_eq!((unstopped, same), (full, all));
}

#[test]
fn a_resumed_run_repeats_the_next_update_exactly() {
    resumed_run_repeats_the_next_update(0.0, 0.0);
}

#[test]
fn a_resumed_run_with_a_selection_critic_repeats_the_next_update_exactly() {
    resumed_run_repeats_the_next_update(0.5, 0.0);
}

#[test]
fn a_resumed_run_with_a_value_anchor_repeats_the_next_update_exactly() {
    resumed_run_repeats_the_next_update(0.0, 1.0);
}

fn resumed_run_repeats_the_next_update(selection_ema: f64, value_anchor: f64) {
    let mut config = small_config(&["push"]);
    config.train.action_space.sampler.selection_ema = selection_ema;
    config.train.action_space.sampler.value_anchor = value_anchor;
    let dir = tempfile::tempdir().expect("tempdir");
    let options = TrainOptions {
        seed: 7,
        time_limit_s: 1e9,
        max_iterations: None,
        envs: Some(4),
        threads: Some(1),
        progress: Default::default(),
        stopping: Default::default(),
        episode_end: Default::default(),
    };
    let mut first = Trainer::new(&config, "zerobot", dir.path(), &options).expect("trainer");
    first.iterate().expect("iteration 1");
    first.checkpoint().expect("checkpoint");
    let expected = first.iterate().expect("iteration 2");
    let expected_parameters = first.model.flat_parameters();

    let mut resumed = Trainer::resume(&config, "zerobot", dir.path(), &options).expect("resume");
    assert_eq!(resumed.state.iteration, 1);
    let got = resumed.iterate().expect("iteration 2 again");
    assert_eq!(got.mean_return, expected.mean_return);
    assert_eq!(got.update, expected.update);
    assert_eq!(resumed.model.flat_parameters(), expected_parameters);
    // Everything but the wall clock.
    let mut state = resumed.state.clone();
    state.wall_s = first.state.wall_s;
    assert_eq!(state, first.state);
    // And the runs moved at all: the update changed the networks.
    let fresh = Trainer::new(&config, "zerobot", dir.path(), &options).expect("trainer");
    assert_ne!(fresh.model.flat_parameters(), expected_parameters);
}

#[test]
fn evaluation_is_deterministic_and_uses_argmax_contacts() {
    let config = small_config(&["push", "grasp"]);
    let run = |seed: u64| {
        let mut learner = Learner::new(&config, 4, Some(1)).expect("learner");
        let (model, stats) = common::untrained_policy(&learner, 3);
        evaluate(&mut learner, &model, &stats, 2, seed).expect("evaluation")
    };
    let a = run(0);
    assert_eq!(a, run(0));
    assert_eq!(a.episodes, 8);
    assert!(a.ci95_low <= a.success_rate && a.success_rate <= a.ci95_high);
    assert_ne!(run(0).mean_return, run(1).mean_return);
}

#[test]
fn a_sampled_evaluation_is_seeded_and_acts_otherwise_than_the_greedy_one() {
    let config = small_config(&["push"]);
    let run = |sampling: Sampling| {
        let mut learner = Learner::new(&config, 4, Some(1)).expect("learner");
        let (model, stats) = common::untrained_policy(&learner, 3);
        let mut hooks = EvalHooks::quiet(None);
        evaluate_observed(&mut learner, &model, &stats, 2, 0, sampling, &mut hooks)
            .expect("evaluation")
    };
    let greedy = run(Sampling::GREEDY);
    assert_eq!(greedy, evaluate_greedy_again(&config));
    let contacts = Sampling {
        contacts: true,
        actions: false,
    };
    let actions = Sampling {
        contacts: false,
        actions: true,
    };
    for sampling in [contacts, actions, Sampling::TRAINING] {
        let sampled = run(sampling);
        assert_eq!(sampled, run(sampling), "{sampling:?} is not seeded");
        assert_eq!(sampled.episodes, greedy.episodes);
        assert_ne!(
            sampled.mean_return, greedy.mean_return,
            "{sampling:?} acted as the greedy policy does"
        );
    }
}

/// The greedy evaluation through [`evaluate`] (the paper's protocol), for comparison.
fn evaluate_greedy_again(config: &EnvConfig) -> zerobot_runtime::learn::eval::EvalResult {
    let mut learner = Learner::new(config, 4, Some(1)).expect("learner");
    let (model, stats) = common::untrained_policy(&learner, 3);
    evaluate(&mut learner, &model, &stats, 2, 0).expect("evaluation")
}

#[test]
fn octree_cells_tile_their_parent_and_their_candidates_are_collision_free() {
    let config = common::slide_bowl();
    let context = EnvContext::new(&config).expect("scene");
    let env = Env::new(&context, 5);
    let gripper = &context.scene.gripper;
    let root = Cell::workspace(&context);
    let children = root.children();
    let volume = |c: &Cell| {
        let d = c.max - c.min;
        d.x * d.y * d.z
    };
    let sum: f32 = children.iter().map(volume).sum();
    assert!((sum - volume(&root)).abs() < 1e-4 * volume(&root));
    for c in &children {
        assert!(c.min.cmpge(root.min).all() && c.max.cmple(root.max).all());
        assert!(
            ((c.max - c.min) * 2.0 - (root.max - root.min))
                .abs()
                .max_element()
                < 1e-5
        );
    }
    // Zoom down the octree towards the bowl: every level's candidate at the centre of a free
    // cell is valid and sits at that centre; a cell inside the table gives none.
    let bowl = env.world.part_pose(&context.scene).translation;
    let target = bowl + Vector::new(0.0, 0.0, 0.25);
    let mut cell = root;
    let mut valid = 0;
    for level in 0..OCTREE_LEVELS {
        cell = *cell
            .children()
            .iter()
            .find(|c| c.min.cmple(target).all() && target.cmplt(c.max).all())
            .expect("an octant holds the target");
        for kind in [ContactKind::Push, ContactKind::Grasp] {
            let Some(c) = octree_candidate(
                &env.perceived_obstacles(&context),
                &context,
                &cell,
                kind,
                0.3,
            ) else {
                continue;
            };
            valid += 1;
            let tcp = c.world_from_palm * gripper.palm_from_tcp;
            assert!(
                (tcp.translation - cell.centre()).length() < 1e-5,
                "level {level}"
            );
            assert!((c.world_from_palm.rotation * Vector::Z).dot(-Vector::Z) > 0.999);
            let q = if kind.open() {
                gripper.open_value()
            } else {
                gripper.closed_value()
            };
            assert_eq!(
                env.first_obstacle_near(&context, &c.world_from_palm, q),
                None
            );
        }
    }
    assert_eq!(
        valid,
        2 * OCTREE_LEVELS,
        "25 cm above the bowl is free at every level"
    );
    let in_table = Cell {
        min: Vector::new(0.2, -0.05, -0.04),
        max: Vector::new(0.3, 0.05, 0.0),
    };
    assert_eq!(
        octree_candidate(
            &env.perceived_obstacles(&context),
            &context,
            &in_table,
            ContactKind::Push,
            0.0,
        ),
        None
    );
}

#[test]
fn the_octree_variant_trains_with_zoomed_contacts() {
    let mut config = small_config(&["push"]);
    config.train.action_space.contact_selection = zerobot_plan::ContactSelection::OctreeZoom;
    let dir = tempfile::tempdir().expect("tempdir");
    let mut options = tiny_options(Some(1));
    options.envs = Some(4);
    let mut trainer = Trainer::new(&config, "crl_octree", dir.path(), &options).expect("trainer");
    let m = trainer.iterate().expect("an iteration");
    // One decision per env (4 steps, one 4-step segment), eight octants per level.
    assert_eq!(m.candidates_sampled % 8, 0);
    assert!(m.candidates_sampled <= 4 * 8 * OCTREE_LEVELS);
    assert!(m.candidates_sampled >= 4 * 8, "{m:?}");
    assert!(m.candidates_valid > 0 && m.candidates_valid <= m.candidates_sampled);
}

/// `selection_top_p` (metrics.csv) is the mean probability of the most likely candidate in
/// training's contact draws: 1 when the softmax is an argmax and nothing is uniform, 1/N for
/// uniform draws among N valid candidates, K/N + (1 − K) with a sharp softmax and K uniform.
#[test]
fn the_selection_figure_says_how_close_to_the_argmax_the_draws_come() {
    let top_p = |uniform_k: f64, temperature: f64| {
        let mut config = small_config(&["push"]);
        let sampler = &mut config.train.action_space.sampler;
        sampler.candidates = 64;
        sampler.warmup_episodes = 0;
        sampler.uniform_k = uniform_k;
        sampler.temperature = temperature;
        let dir = tempfile::tempdir().expect("tempdir");
        let mut options = tiny_options(Some(1));
        options.envs = Some(4);
        let mut trainer = Trainer::new(&config, "zerobot", dir.path(), &options).expect("trainer");
        let m = trainer.iterate().expect("an iteration");
        assert!(m.candidates_valid > 4, "{m:?}");
        m.selection_top_p.expect("training draws its contacts")
    };
    let argmax = top_p(0.0, 1e-6);
    assert!((argmax - 1.0).abs() < 1e-9, "{argmax}");
    let uniform = top_p(1.0, 0.1);
    assert!((1.0 / 64.0..0.5).contains(&uniform), "{uniform}");
    let half = top_p(0.5, 1e-6);
    assert!(half > 0.5 + 0.5 / 64.0 - 1e-9 && half < argmax, "{half}");
    assert!(half > uniform, "{half} {uniform}");
}

#[test]
fn the_selection_critic_follows_v_as_a_moving_average_and_is_what_contacts_are_scored_by() {
    let mut config = small_config(&["push"]);
    config.train.action_space.sampler.selection_ema = 0.75;
    let dir = tempfile::tempdir().expect("tempdir");
    let mut options = tiny_options(None);
    options.envs = Some(4);
    let mut trainer = Trainer::new(&config, "zerobot", dir.path(), &options).expect("trainer");
    let critic = |model: &ActorCritic| {
        model
            .selection
            .as_ref()
            .expect("a selection critic")
            .flat_parameters()
    };
    let probe = matrix(
        (0..8 * trainer.learner.observation_size)
            .map(|i| ((i * 37 % 17) as f32 - 8.0) / 4.0)
            .collect(),
        8,
        trainer.learner.observation_size,
        &trainer.model.log_std.val().device(),
    );
    // It starts as V.
    let start = critic(&trainer.model);
    assert_eq!(start, trainer.model.value.flat_parameters());
    assert_eq!(
        host(trainer.model.contact_values(probe.clone())),
        host(trainer.model.values(probe.clone()))
    );
    // After an update: θ̄ = 0.75·θ̄₀ + 0.25·θ₁, parameter by parameter, where V moved to θ₁.
    trainer.iterate().expect("an iteration");
    let moved = trainer.model.value.flat_parameters();
    assert_ne!(moved, start);
    let averaged = critic(&trainer.model);
    for ((got, old), new) in averaged.iter().zip(&start).zip(&moved) {
        let expected = 0.75 * old + 0.25 * new;
        assert!(
            (got - expected).abs() <= 1e-6 * (1.0 + expected.abs()),
            "{got} vs {expected}"
        );
    }
    // Contacts are scored by it, not by V.
    let scored = host(trainer.model.contact_values(probe.clone()));
    assert_ne!(scored, host(trainer.model.values(probe.clone())));
    // The checkpoint keeps it: what an evaluation loads scores contacts as the trainer did.
    trainer.checkpoint().expect("checkpoint");
    let (loaded, _) = load_policy(
        dir.path(),
        &config,
        trainer.learner.observation_size,
        trainer.learner.action_size,
    )
    .expect("load");
    assert_eq!(critic(&loaded), averaged);
    assert_eq!(host(loaded.contact_values(probe.clone())), scored);
    // Without the key there is none, and V scores the contacts.
    let plain =
        Trainer::new(&small_config(&["push"]), "zerobot", dir.path(), &options).expect("trainer");
    assert!(plain.model.selection.is_none());
    assert_eq!(
        host(plain.model.contact_values(probe.clone())),
        host(plain.model.values(probe))
    );
    // Nor in an action space without contacts, where it would have nothing to score.
    let mut cartesian = config.clone();
    cartesian.train.action_space.kind = zerobot_plan::ActionKind::Cartesian;
    assert!(has_selection_critic(&config) && !has_selection_critic(&cartesian));
}

/// V's values on `obs` (`n` rows of 2).
fn values_of(
    model: &ActorCritic,
    obs: &[f32],
    n: usize,
    device: &burn::tensor::Device,
) -> Vec<f32> {
    host(model.valid().values(matrix(obs.to_vec(), n, 2, device)))
}

#[test]
fn the_value_anchor_holds_v_on_its_rows_while_v_fits_the_returns_elsewhere() {
    // V is fitted to a return of 3 on states with s₀ in [0.5, 1] while the anchor's rows, with
    // s₀ in [−1, −0.5], hold their values from before the update.
    let device = training_device();
    let start = ActorCritic::new(2, 2, &[32, 32], -0.7, 1, &device);
    let mut rng = SplitMix64::new(11);
    let n = 256;
    let mut region = |low: f64, high: f64| -> Vec<f32> {
        (0..n)
            .flat_map(|_| [rng.uniform(low, high) as f32, rng.uniform(-1.0, 1.0) as f32])
            .collect()
    };
    let fitted = region(0.5, 1.0);
    let anchored = region(-1.0, -0.5);
    let before = values_of(&start, &anchored, n, &device);
    let batch = Batch {
        observation_size: 2,
        action_size: 2,
        observations: fitted.clone(),
        actions: vec![0.0; 2 * n],
        log_probs: vec![0.0; n],
        advantages: vec![0.0; n],
        returns: vec![3.0; n],
        anchor_observations: anchored.clone(),
        anchor_values: before.clone(),
    };
    let run = |anchor_coef: f32| {
        let hyper = Hyper {
            epochs: 30,
            anchor_coef,
            ..bandit_hyper(None)
        };
        let mut optimizer = AdamConfig::new().with_epsilon(1e-5).init();
        update(
            start.clone(),
            &mut optimizer,
            &batch,
            &hyper,
            &mut SplitMix64::new(12),
            &device,
        )
    };
    let drift = |model: &ActorCritic| {
        let after = values_of(model, &anchored, n, &device);
        after
            .iter()
            .zip(&before)
            .map(|(a, b)| (a - b).abs())
            .sum::<f32>()
            / n as f32
    };
    let fit_error = |model: &ActorCritic| {
        values_of(model, &fitted, n, &device)
            .iter()
            .map(|v| (v - 3.0).abs())
            .sum::<f32>()
            / n as f32
    };
    let start_error = fit_error(&start);
    let (free, free_stats) = run(0.0);
    let (held, held_stats) = run(10.0);
    assert_eq!(free_stats.anchor_loss, None);
    let anchor_loss = held_stats.anchor_loss.expect("an anchor loss");
    assert!(
        anchor_loss.is_finite() && anchor_loss >= 0.0,
        "{anchor_loss}"
    );
    // Without the anchor, fitting one region drags V's values of the other along.
    let (free_drift, held_drift) = (drift(&free), drift(&held));
    assert!(
        free_drift > 0.5,
        "V moved {free_drift} on the unfitted rows"
    );
    assert!(
        held_drift < 0.25 * free_drift,
        "the anchor let V move {held_drift} on its rows (without it {free_drift})"
    );
    // And V still learns the returns where it was fitted.
    let (free_error, held_error) = (fit_error(&free), fit_error(&held));
    assert!(
        free_error < 0.3 * start_error && held_error < 0.5 * start_error,
        "distance to the returns: {start_error} before, {free_error} free, {held_error} anchored"
    );
}

#[test]
fn a_run_with_a_value_anchor_keeps_untaken_candidates_of_its_sampled_decisions() {
    let mut config = small_config(&["push"]);
    config.train.action_space.sampler.value_anchor = 1.0;
    let learner_rows = |config: &EnvConfig, sampling: Sampling| {
        let mut learner = Learner::new(config, 4, Some(1)).expect("learner");
        let (model, stats) = common::untrained_policy(&learner, 3);
        let acting = zerobot_runtime::learn::episodes::Acting {
            model: &model,
            observations: &stats,
            sampling,
            uniform_k: 0.5,
            temperature: 0.1,
            streams: zerobot_runtime::learn::episodes::Streams::Shared,
        };
        let seeds = [1, 2, 3, 4];
        let rollout = zerobot_runtime::learn::episodes::run_episodes(
            &mut learner,
            &seeds,
            &acting,
            &mut SplitMix64::new(9),
        )
        .expect("episodes");
        (rollout, learner.observation_size)
    };
    let (rollout, width) = learner_rows(&config, Sampling::TRAINING);
    let decisions = rollout.contacts_chosen;
    let rows = rollout.anchor_observations.len() / width;
    assert_eq!(rows * width, rollout.anchor_observations.len());
    // 16 candidates per decision: at most 15 untaken ones each, and some were valid.
    assert!(
        decisions > 0 && rows > 0,
        "{decisions} decisions, {rows} rows"
    );
    assert!(
        rows <= 15 * decisions,
        "{rows} rows of {decisions} decisions"
    );
    assert!(rollout.anchor_observations.iter().all(|v| v.is_finite()));
    // A greedy decision keeps none, nor does a run without the anchor.
    assert!(
        learner_rows(&config, Sampling::GREEDY)
            .0
            .anchor_observations
            .is_empty()
    );
    let plain = small_config(&["push"]);
    assert!(
        learner_rows(&plain, Sampling::TRAINING)
            .0
            .anchor_observations
            .is_empty()
    );
    // The trainer reports the anchor's loss; without the anchor the column stays empty.
    let dir = tempfile::tempdir().expect("tempdir");
    let mut options = tiny_options(None);
    options.envs = Some(4);
    let mut trainer = Trainer::new(&config, "zerobot", dir.path(), &options).expect("trainer");
    let m = trainer.iterate().expect("an iteration");
    let loss = m
        .update
        .and_then(|u| u.anchor_loss)
        .expect("an anchor loss");
    assert!(loss.is_finite() && loss >= 0.0, "{loss}");
    assert!(m.csv().ends_with(&format!(",{loss:.6}")), "{}", m.csv());
    let mut plain_trainer = Trainer::new(&plain, "zerobot", dir.path(), &options).expect("trainer");
    let m = plain_trainer.iterate().expect("an iteration");
    assert!(m.update.is_some_and(|u| u.anchor_loss.is_none()) && m.csv().ends_with(','));
}

fn tiny_options(max_iterations: Option<u64>) -> TrainOptions {
    TrainOptions {
        seed: 5,
        time_limit_s: 1e9,
        max_iterations,
        envs: None,
        threads: Some(1),
        progress: Default::default(),
        stopping: Default::default(),
        episode_end: Default::default(),
    }
}

/// slide_bowl as the trajopt_rew variant lowers it: Cartesian actions, the contact reward, CEM
/// (a small population and short episodes).
fn cem_config() -> EnvConfig {
    let mut config = small_config(&[]);
    config.train.algorithm = zerobot_plan::Algorithm::Cem;
    config.train.ppo = None;
    config.train.cem = Some(zerobot_plan::CemConfig {
        population: 12,
        elites: 3,
        iterations: 1000,
        min_std: 0.05,
    });
    config.train.episode_steps = 6;
    let space = &mut config.train.action_space;
    space.kind = zerobot_plan::ActionKind::Cartesian;
    space.contact_selection = zerobot_plan::ContactSelection::None;
    space.residual_on_goal_flow = false;
    config.train.reward.contact_reward_scale = 1.0;
    config
}

#[test]
fn cem_improves_its_open_loop_sequence_and_a_resumed_run_repeats_it_exactly() {
    let config = cem_config();
    let dir = tempfile::tempdir().expect("tempdir");
    let mut trainer = CemTrainer::new(&config, "trajopt_rew", dir.path(), &tiny_options(None))
        .expect("a CEM trainer");
    assert_eq!(
        trainer.learner.num_envs(),
        12,
        "one env per population member"
    );
    let zero = trainer.state.mean.clone();
    assert_eq!(
        zero.len(),
        6 * 7,
        "episode_steps rows of the 7-D Cartesian action"
    );
    let before = evaluate_sequence(&mut trainer.learner, &zero, 1, 0).expect("eval");
    trainer.run(&tiny_options(Some(8))).expect("8 iterations");
    assert_eq!(trainer.state.iteration, 8);
    let after = evaluate_sequence(&mut trainer.learner, &trainer.state.mean, 1, 0).expect("eval");
    // The contact reward pulls the gripper towards the bowl: the fitted mean beats doing nothing.
    assert!(
        after.mean_return > before.mean_return + 0.05,
        "return {} → {}",
        before.mean_return,
        after.mean_return
    );
    assert!(trainer.state.std.iter().all(|&s| s >= 0.05), "clamped");
    assert!(trainer.state.mean.iter().all(|m| (-1.0..=1.0).contains(m)));
    // The same evaluation twice gives the same numbers.
    let again = evaluate_sequence(&mut trainer.learner, &trainer.state.mean, 1, 0).expect("eval");
    assert_eq!(after, again);

    // A run stopped after 5 iterations and resumed repeats iterations 6–8 of the straight one.
    let other = tempfile::tempdir().expect("tempdir");
    let mut first = CemTrainer::new(&config, "trajopt_rew", other.path(), &tiny_options(None))
        .expect("trainer");
    first.run(&tiny_options(Some(5))).expect("5 iterations");
    drop(first);
    let mut resumed = CemTrainer::resume(&config, "trajopt_rew", other.path(), &tiny_options(None))
        .expect("resumed");
    assert_eq!(resumed.state.iteration, 5);
    resumed.run(&tiny_options(Some(8))).expect("to 8");
    assert_eq!(resumed.state.mean, trainer.state.mean);
    assert_eq!(resumed.state.std, trainer.state.std);
    assert_eq!(resumed.state.env_steps, trainer.state.env_steps);
    let columns = |dir: &std::path::Path| -> Vec<String> {
        let text = std::fs::read_to_string(dir.join("metrics.csv")).expect("metrics.csv");
        // Everything but the wall-clock columns (wall_s, rollout_s, update_s).
        let header: Vec<&str> = text.lines().next().unwrap_or("").split(',').collect();
        let clock = |i: usize| matches!(header[i], "wall_s" | "rollout_s" | "update_s");
        text.lines()
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                assert_eq!(f.len(), header.len(), "{l}");
                (0..f.len())
                    .filter(|&i| !clock(i))
                    .map(|i| f[i])
                    .collect::<Vec<_>>()
                    .join(",")
            })
            .collect()
    };
    assert_eq!(columns(dir.path()), columns(other.path()));
    assert_eq!(columns(dir.path()).len(), 9, "header and 8 rows");
}

#[test]
fn an_articulated_task_flows_and_samples_contacts_on_the_tracked_link() {
    use zerobot_runtime::world::Part;
    let context = EnvContext::new(&common::open_microwave()).expect("scene");
    let scene = &context.scene;
    let model = scene.articulation.as_ref().expect("articulated");
    let Part::Link { link, joint_goal } = scene.part else {
        panic!("the door is the part: {:?}", scene.part);
    };
    assert_eq!(model.links[link].name, "door");
    assert!((joint_goal - 60f32.to_radians()).abs() < 1e-6);

    // The reward's flow shrinks as the door swings open and vanishes at the goal angle.
    let mut env = Env::new(&context, 0);
    let handles = env.world.articulation.clone().expect("handles");
    let door = handles.links[link];
    let at_rest = *env.world.physics.bodies[door].position();
    let mut last = f32::INFINITY;
    for k in 0..=6 {
        let angle = joint_goal * k as f32 / 6.0;
        let pose = model.link_pose_at_joint(&env.world.physics, &handles, link, angle);
        env.world.physics.bodies[door].set_position(pose, true);
        let progress = env.progress(&context, env.world.object_pose(scene));
        let flow = progress.mean_flow;
        assert!(flow < last, "flow {flow} at {angle} rad after {last}");
        last = flow;
        let joint = progress.joint.expect("joint");
        assert!((joint - angle).abs() < 1e-3, "joint {joint} vs {angle}");
    }
    assert!(last < 1e-4, "flow at the goal angle: {last}");
    env.world.physics.bodies[door].set_position(at_rest, true);

    // Every candidate's point lies on the door (within 1 mm of one of its colliders), none on
    // the body.
    let sampler = ContactSampler::new(&context);
    let mut rng = SplitMix64::new(3);
    let sampled = sampler.sample(
        &env,
        &context,
        &[ContactKind::Push, ContactKind::Grasp],
        2000,
        &mut rng,
    );
    assert!(
        sampled
            .candidates
            .iter()
            .any(|c| c.kind == ContactKind::Grasp),
        "some grasps (of the handle) survive"
    );
    let door_body = &env.world.physics.bodies[door];
    for c in &sampled.candidates {
        let distance = door_body
            .colliders()
            .iter()
            .map(|&h| {
                let collider = &env.world.physics.colliders[h];
                collider
                    .shape()
                    .distance_to_point(collider.position(), c.point, true)
            })
            .fold(f32::INFINITY, f32::min);
        assert!(
            distance < 1e-3,
            "candidate point {:?} is {distance} m off the door",
            c.point
        );
    }
}

/// A grasp's goal-flow base waits for the fingers (`action_space.grasp_base_waits`). With zero
/// residuals at a neck grasp of the bottle (goal 10 cm along −x), the gripper stays put while
/// the fingers close and then squeezes the neck; with the base from the first step (the key
/// off, the default), it moves 2 cm while they close, and they close on nothing, leaving the
/// bottle where it stood.
#[test]
fn a_grasps_base_waits_while_the_fingers_close() {
    let run = |waits: bool| {
        let mut config = common::bottle_pull();
        config.train.action_space.grasp_base_waits = waits;
        let mut learner = Learner::new(&config, 1, Some(1)).expect("scene");
        assert_eq!(learner.grasp_waits, waits, "the plan's key");
        let open = zerobot_runtime::Action {
            close: false,
            ..Default::default()
        };
        for _ in 0..4 {
            learner.vec_env.step(&[open]).expect("step");
        }
        let start = learner.vec_env.object_pose(0).expect("pose").translation;
        // Pointing down, the fingers (closing along y) around the neck's top 4 cm.
        let palm = zerobot_runtime::Pose::from_parts(
            Vector::new(start.x, 0.0, 0.295),
            zerobot_runtime::Rotation::from_rotation_x(std::f32::consts::PI),
        );
        learner
            .vec_env
            .teleport_gripper(0, palm, true)
            .expect("free pose");
        let first = learner.action(0, &[0.0; 6], Some(ContactKind::Grasp));
        for _ in 0..3 {
            let action = learner.action(0, &[0.0; 6], Some(ContactKind::Grasp));
            learner.vec_env.step(&[action]).expect("step");
        }
        let context = learner.vec_env.context();
        let env = learner.vec_env.env(0).expect("env");
        let moved = learner.vec_env.object_pose(0).expect("pose").translation - start;
        (first, env.gripper_squeezes(context), moved)
    };
    let (first, squeezes, moved) = run(true);
    assert_eq!(
        first.translation, [0.0; 3],
        "no base while the fingers close"
    );
    assert!(
        squeezes,
        "the fingers squeeze the neck (bottle moved {moved:?})"
    );
    assert!(moved.x < -0.01, "then the base moves it: {moved:?}");
    let (first, squeezes, moved) = run(false);
    assert!(
        first.translation[0] < -0.015,
        "the flow's base: {:?}",
        first.translation
    );
    assert!(
        !squeezes && moved.length() < 0.01,
        "moved while closing, the fingers close on nothing: squeezes {squeezes}, moved {moved:?}"
    );
}
