//! Physical invariants of the runtime's worlds, in the manner of rapier's own tests.

mod common;

use zerobot_runtime::env::{Env, EnvContext};
use zerobot_runtime::{Action, EnvError, Pose, Rotation, VecEnv, Vector};

fn hold(close: bool) -> Action {
    Action {
        close,
        ..Action::default()
    }
}

fn moving(translation: [f32; 3], close: bool) -> Action {
    Action {
        translation,
        rotation: [0.0; 3],
        close,
    }
}

fn run(vec_env: &mut VecEnv, action: Action, steps: usize) {
    for _ in 0..steps {
        let result = vec_env.step(&[action]).expect("step");
        assert!(!result.dones[0], "the episode ended: {:?}", result.infos);
    }
}

/// Gripper pointing down (its approach axis, palm +z, along world −z).
fn pointing_down() -> Rotation {
    Rotation::from_rotation_x(std::f32::consts::PI)
}

#[test]
fn resting_bowl_stays_put_for_five_seconds() {
    let mut vec_env = VecEnv::new(&common::slide_bowl(), 1, Some(1)).expect("scene");
    let start = vec_env.object_pose(0).expect("pose").translation;
    // 100 control steps of 50 ms.
    run(&mut vec_env, hold(false), 100);
    let end = vec_env.object_pose(0).expect("pose").translation;
    let drift = (end - start).length();
    assert!(drift < 1e-3, "drift {drift} m");
}

/// The bowl lifted 10 cm and thrown down at the table at 200 m/s: 1 m per 5 ms physics step, so
/// one step takes it from above the table to wholly below the 4 cm slab with no contact in
/// between. Without continuous collision detection (the default, `sim.ccd: false`) it passes
/// through; with it the sweep stops it at the table top (from where it bounces).
#[test]
fn ccd_stops_an_object_thrown_at_the_table_and_is_off_by_default() {
    assert!(!common::slide_bowl().sim.ccd);
    // (resting height, height after one control step of the throw)
    let throw = |ccd: bool| {
        let mut config = common::slide_bowl();
        config.sim.ccd = ccd;
        let mut vec_env = VecEnv::new(&config, 1, Some(1)).expect("scene");
        vec_env.set_auto_reset(false);
        let resting = vec_env.object_pose(0).expect("pose").translation.z;
        {
            let env = vec_env.env_mut(0).expect("env");
            let object = env.world.object.expect("object");
            let body = &mut env.world.physics.bodies[object];
            let lifted = body.translation() + Vector::new(0.0, 0.0, 0.1);
            body.set_translation(lifted, true);
            body.set_linvel(Vector::new(0.0, 0.0, -200.0), true);
        }
        vec_env.step(&[hold(false)]).expect("step");
        (resting, vec_env.object_pose(0).expect("pose").translation.z)
    };
    let (resting, without) = throw(false);
    let (_, with) = throw(true);
    assert!(
        without < resting - 0.5,
        "without CCD the bowl ends at z = {without} m (resting at {resting}), not through the table"
    );
    // Stopped at the table top, it may bounce: what CCD guarantees is that it stays above.
    assert!(
        with > resting - 0.01,
        "with CCD the bowl ends at z = {with} m, through the table (resting at {resting})"
    );
}

#[test]
fn gripper_pushing_the_bowl_moves_it_in_the_push_direction() {
    let mut vec_env = VecEnv::new(&common::slide_bowl(), 1, Some(1)).expect("scene");
    let start = vec_env.object_pose(0).expect("pose").translation;
    // Closed fingers (2 cm in x) just behind the bowl's far rim (radius 8 cm), tips 1.5 cm above
    // the table; the palm (5 cm below its origin) clears the bowl's 6 cm top.
    let palm = Pose::from_parts(
        Vector::new(start.x + 0.08 + 0.01 + 0.005, 0.0, 0.115),
        pointing_down(),
    );
    vec_env.teleport_gripper(0, palm, false).expect("free pose");
    // 10 cm commanded (the goal, 15 cm away, would end the episode).
    run(&mut vec_env, moving([-0.02, 0.0, 0.0], true), 5);
    let moved = vec_env.object_pose(0).expect("pose").translation - start;
    assert!(moved.x < -0.07, "moved {moved:?}");
    assert!(
        moved.y.abs() < 0.2 * moved.x.abs(),
        "moved sideways {moved:?}"
    );
}

#[test]
fn grasped_can_lifts_ten_centimetres_without_slipping() {
    let mut vec_env = VecEnv::new(&common::can_upright(), 1, Some(1)).expect("scene");
    let start = vec_env.object_pose(0).expect("pose").translation;
    // Fingers (5 cm long) from 2 mm below the can's 12.2 cm top down to 7.5 cm, open 8 cm
    // around its 6.6 cm diameter.
    let palm = Pose::from_parts(Vector::new(start.x, start.y, 0.175), pointing_down());
    vec_env.teleport_gripper(0, palm, true).expect("free pose");
    run(&mut vec_env, hold(true), 8);
    let before_lift = vec_env.object_pose(0).expect("pose").translation;
    run(&mut vec_env, moving([0.0, 0.0, 0.02], true), 5);
    run(&mut vec_env, hold(true), 10);
    let lifted = vec_env.object_pose(0).expect("pose").translation - before_lift;
    let state = &vec_env.states()[0];
    // The fingers' positions are entries 7..10 and 10..13 of the state; their mean height rose
    // with the palm.
    assert!(
        (lifted.z - 0.1).abs() < 0.01,
        "lifted {lifted:?}, state {state:?}"
    );
    assert!(
        lifted.x.abs() < 0.01 && lifted.y.abs() < 0.01,
        "slid {lifted:?}"
    );
}

/// The vertical force (N) the background (the table) puts on the object, from the last physics
/// step's contact impulses.
fn support_force(vec_env: &VecEnv) -> f32 {
    let env = vec_env.env(0).expect("env");
    let physics = &env.world.physics;
    let object = env.world.object.expect("object");
    let dt = physics.integration_parameters.dt;
    let mut impulse = 0.0;
    for &collider in physics.bodies[object].colliders() {
        for pair in physics.narrow_phase.contact_pairs_with(collider) {
            let other = if pair.collider1 == collider {
                pair.collider2
            } else {
                pair.collider1
            };
            // The background: colliders on fixed bodies (or on none).
            let background = physics.colliders[other]
                .parent()
                .is_none_or(|body| physics.bodies[body].is_fixed());
            if background {
                // `total_impulse` pushes collider 2 along the normal from 1 to 2.
                let sign = if pair.collider2 == collider {
                    1.0
                } else {
                    -1.0
                };
                impulse += sign * pair.total_impulse().z;
            }
        }
    }
    impulse / dt
}

#[test]
fn squeezing_a_resting_can_leaves_it_on_the_table_with_its_weight() {
    let mut vec_env = VecEnv::new(&common::can_upright(), 1, Some(1)).expect("scene");
    run(&mut vec_env, hold(false), 4);
    let resting = vec_env.object_pose(0).expect("pose").translation;
    let weight = {
        let env = vec_env.env(0).expect("env");
        env.world.physics.bodies[env.world.object.expect("object")].mass() * 9.81
    };
    let palm = Pose::from_parts(Vector::new(resting.x, 0.0, 0.175), pointing_down());
    vec_env.teleport_gripper(0, palm, true).expect("free pose");
    run(&mut vec_env, hold(true), 20);
    let squeezed = vec_env.object_pose(0).expect("pose").translation;
    let support = support_force(&vec_env);
    // A squeeze is horizontal: it should not push the can into the table. With rapier's
    // frictionless position correction the fingers pressed it 1.09 mm into the table, held there
    // with 62 N (gripper::GripperModel::set_solver_for_grasp). With friction in that pass the
    // can stands 0.2 mm higher, tilted 2° by the first finger's touch, one rim edge on the
    // table with 34 N: half the preload, not none.
    assert!(
        (squeezed.z - resting.z).abs() < 5e-4,
        "the can moved {:.2} mm vertically under the squeeze",
        (squeezed.z - resting.z) * 1e3
    );
    assert!(
        support > 0.5 * weight && support < 20.0 * weight,
        "the table holds the squeezed can with {support:.1} N, its weight is {weight:.1} N"
    );
}

#[test]
fn microwave_door_opens_when_its_handle_is_pulled_and_stops_at_its_limit() {
    let context = EnvContext::new(&common::open_microwave()).expect("scene");
    let mut env = Env::new(&context, 0);
    let joint = |env: &Env| {
        let model = context.scene.articulation.as_ref().expect("articulated");
        model.joint_value(
            &env.world.physics,
            env.world.articulation.as_ref().expect("handles"),
        )
    };
    assert!(
        joint(&env).abs() < 1e-3,
        "door starts closed: {}",
        joint(&env)
    );

    // The hinge (door frame origin) in the world; the handle bar spans x −0.07..−0.05,
    // y 0.20..0.22 of the door frame, with a 3 cm gap to the slab behind it.
    let world_from_hinge = Pose::from_translation(Vector::new(0.65 - 0.225, -0.16, 0.14));
    // Approach along +x (palm z → world x), closing along world y: fingertips 1 cm short of
    // the slab, straddling the bar.
    let approach = Rotation::from_rotation_y(std::f32::consts::FRAC_PI_2);
    let tcp_in_door = Vector::new(-0.035, 0.21, 0.0);
    let tcp_from_palm = context.scene.gripper.palm_from_tcp.inverse();
    let palm_at = |angle: f32| {
        let door = world_from_hinge * Pose::from_rotation(Rotation::from_rotation_z(angle));
        Pose::from_parts(door.transform_point(tcp_in_door), door.rotation * approach)
            * tcp_from_palm
    };
    env.teleport_gripper(&context, palm_at(0.0), true)
        .expect("free pose around the handle");
    for _ in 0..8 {
        env.step(&context, &hold(true));
    }
    // Follow the door's arc about the hinge, 0.05 rad per step, to 1.2 rad.
    let steps = 24;
    for k in 1..=steps {
        let tcp = env.world.physics.bodies[env.world.gripper.palm].position()
            * context.scene.gripper.palm_from_tcp;
        let target = palm_at(0.05 * k as f32) * context.scene.gripper.palm_from_tcp;
        let translation = (target.translation - tcp.translation).to_array();
        let action = Action {
            translation,
            rotation: [0.0, 0.0, 0.05],
            close: true,
        };
        env.step(&context, &action);
    }
    let opened = joint(&env);
    assert!(opened > 1.0, "door opened to {opened} rad");

    // Let go, swing the door hard towards its limit (the hinge's damping, 0.05 N·m·s on a
    // 0.01 kg·m² door, takes a fifth of the speed every 50 ms): it stops there.
    env.teleport_gripper(
        &context,
        Pose::from_translation(Vector::new(0.0, 0.5, 0.8)),
        true,
    )
    .expect("free pose far away");
    let door = env.world.articulation.as_ref().expect("handles").links[1];
    env.world.physics.bodies[door].set_angvel(Vector::new(0.0, 0.0, 20.0), true);
    let mut max_angle = f32::MIN;
    for _ in 0..20 {
        env.step(&context, &hold(false));
        max_angle = max_angle.max(joint(&env));
    }
    assert!(max_angle > 1.7, "door never reached its limit: {max_angle}");
    assert!(
        max_angle < 1.75 + 0.03,
        "door passed its limit: {max_angle}"
    );
    assert!(joint(&env) > 1.5, "door bounced back to {}", joint(&env));
}

#[test]
fn same_seed_gives_bit_identical_states_after_100_steps() {
    let config = common::slide_bowl();
    let mut actions = Vec::new();
    for i in 0..100 {
        let s = (i as f32 * 0.37).sin();
        actions.push(Action {
            translation: [0.02 * s, 0.015 * (i as f32 * 0.11).cos(), -0.01 * s],
            rotation: [0.05 * s, 0.0, 0.1 * s],
            close: i % 20 > 10,
        });
    }
    let mut runs = Vec::new();
    for threads in [1, 2] {
        let mut vec_env = VecEnv::new(&config, 3, Some(threads)).expect("scene");
        vec_env.reset(&[7, 7, 8]).expect("reset");
        let mut states = Vec::new();
        for a in &actions {
            states = vec_env.step(&[*a, *a, *a]).expect("step").states;
        }
        runs.push(states);
    }
    let bits = |s: &Vec<f32>| s.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(
        bits(&runs[0][0]),
        bits(&runs[0][1]),
        "same seed, same env count"
    );
    assert_eq!(
        bits(&runs[0][0]),
        bits(&runs[1][0]),
        "independent of the thread count"
    );
}

#[test]
fn snapshot_and_restore_are_bit_exact() {
    let mut vec_env = VecEnv::new(&common::slide_bowl(), 1, Some(1)).expect("scene");
    let palm = Pose::from_parts(Vector::new(0.645, 0.0, 0.115), pointing_down());
    vec_env.teleport_gripper(0, palm, false).expect("free pose");
    run(&mut vec_env, moving([-0.02, 0.0, 0.0], true), 2);
    let snapshot = vec_env.snapshot(0).expect("snapshot");
    run(&mut vec_env, moving([-0.015, 0.005, 0.0], true), 3);
    let first = vec_env.states()[0].clone();
    vec_env.restore(0, &snapshot).expect("restore");
    run(&mut vec_env, moving([-0.015, 0.005, 0.0], true), 3);
    let second = vec_env.states()[0].clone();
    let bits = |s: &[f32]| s.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&first), bits(&second));
}

/// A reset without randomisation clones the settled world the first episode built: an episode
/// started so must step exactly as one built and settled afresh, contacts included.
#[test]
fn an_episode_started_from_the_settled_start_steps_as_a_freshly_built_one() {
    let config = common::slide_bowl();
    let fresh_context = EnvContext::new(&config).expect("scene");
    let shared_context = EnvContext::new(&config).expect("scene");
    // The first env of a context builds and settles its world; later ones clone it.
    let _first = Env::new(&shared_context, 7);
    let mut cloned = Env::new(&shared_context, 3);
    let mut fresh = Env::new(&fresh_context, 3);
    let palm = Pose::from_parts(Vector::new(0.645, 0.0, 0.115), pointing_down());
    let trace = |env: &mut Env, context: &EnvContext| {
        env.teleport_gripper(context, palm, false)
            .expect("free pose");
        let mut poses = Vec::new();
        for _ in 0..6 {
            env.step(context, &moving([-0.02, 0.0, 0.0], true));
            let p = env.world.object_pose(&context.scene);
            poses.extend(p.translation.to_array().map(f32::to_bits));
            poses.extend(p.rotation.to_array().map(f32::to_bits));
        }
        poses
    };
    let from_clone = trace(&mut cloned, &shared_context);
    let from_build = trace(&mut fresh, &fresh_context);
    assert_eq!(from_clone, from_build);
    // And the push moved the bowl: the traces compare a real contact, not a resting object.
    let moved = cloned.world.object_pose(&shared_context.scene).translation
        - fresh_context.scene.world_from_object.translation;
    assert!(moved.x < -0.03, "moved {moved:?}");
}

#[test]
fn nan_action_is_an_error_and_nothing_steps() {
    let mut vec_env = VecEnv::new(&common::slide_bowl(), 2, Some(1)).expect("scene");
    let before = vec_env.states();
    let mut bad = hold(false);
    bad.translation[1] = f32::NAN;
    assert_eq!(
        vec_env.step(&[hold(false), bad]),
        Err(EnvError::NonFiniteAction { env: 1 })
    );
    bad.translation[1] = 0.0;
    bad.rotation[2] = f32::INFINITY;
    assert!(vec_env.step(&[bad, hold(false)]).is_err());
    assert_eq!(vec_env.states(), before);
}

#[test]
fn teleport_into_the_object_is_refused() {
    let mut vec_env = VecEnv::new(&common::can_upright(), 1, Some(1)).expect("scene");
    let can = vec_env.object_pose(0).expect("pose").translation;
    // Fingertips 3 cm deep inside the can.
    let palm = Pose::from_parts(
        Vector::new(can.x, can.y, 0.122 + 0.1 - 0.03),
        pointing_down(),
    );
    let before = vec_env.states();
    assert_eq!(
        vec_env.teleport_gripper(0, palm, false),
        Err(EnvError::TeleportCollides { what: "object" })
    );
    // Into the table.
    let palm = Pose::from_parts(Vector::new(0.3, 0.3, 0.05), pointing_down());
    assert_eq!(
        vec_env.teleport_gripper(0, palm, true),
        Err(EnvError::TeleportCollides { what: "background" })
    );
    assert_eq!(vec_env.states(), before);
}

#[test]
fn state_has_the_plan_layout_and_the_episode_ends_on_success() {
    let config = common::slide_bowl();
    let mut vec_env = VecEnv::new(&config, 1, Some(1)).expect("scene");
    let states = vec_env.reset(&[0]).expect("reset");
    assert_eq!(states[0].len(), 25);
    let object = vec_env.object_pose(0).expect("pose").translation;
    assert_eq!(&states[0][0..3], &object.to_array());
    // Goal 15 cm towards −x.
    assert!((states[0][18] - (object.x - 0.15)).abs() < 1e-5);
    // Push the bowl 15 cm towards the goal: success ends the episode.
    let palm = Pose::from_parts(Vector::new(object.x + 0.095, 0.0, 0.115), pointing_down());
    vec_env.teleport_gripper(0, palm, false).expect("free pose");
    let mut succeeded = false;
    for _ in 0..12 {
        let result = vec_env
            .step(&[moving([-0.02, 0.0, 0.0], true)])
            .expect("step");
        assert!(result.rewards[0] <= 0.0);
        if result.infos.successes[0] {
            assert!(result.dones[0]);
            succeeded = true;
            break;
        }
    }
    assert!(succeeded, "the bowl never reached the goal");
}

#[test]
fn object_collides_with_the_plans_convex_decomposition() {
    use zerobot_plan::hulls::{ConvexHull, write_hulls};
    // The can as two stacked half-height boxes (an 8-vertex hull each), written in the
    // compiler's hull format next to a plan directory.
    let dir = tempfile::tempdir().expect("tempdir");
    let half = |z0: f64, z1: f64| ConvexHull {
        vertices: (0..8)
            .map(|i| {
                let x = if i & 1 == 0 { -0.03 } else { 0.03 };
                let y = if i & 2 == 0 { -0.03 } else { 0.03 };
                [x, y, if i & 4 == 0 { z0 } else { z1 }]
            })
            .collect(),
        triangles: vec![[0, 1, 2]],
    };
    let hulls_path = dir.path().join("hulls.txt");
    write_hulls(&hulls_path, &[half(-0.061, 0.0), half(0.0, 0.061)]).expect("write hulls");
    let mut config = common::can_upright();
    if let Some(assets) = config.sim.object.assets.as_mut() {
        assets.hulls = hulls_path.display().to_string();
    }
    let mut vec_env = VecEnv::new(&config, 1, Some(1)).expect("scene with hulls");
    let pieces = &vec_env
        .context()
        .scene
        .object
        .as_ref()
        .expect("object")
        .pieces;
    assert_eq!(pieces.len(), 2);
    let start = vec_env.object_pose(0).expect("pose").translation;
    run(&mut vec_env, hold(false), 40);
    let drift = (vec_env.object_pose(0).expect("pose").translation - start).length();
    assert!(drift < 1e-3, "drift {drift} m");
}

#[test]
fn a_randomised_start_stays_in_its_square_follows_the_seed_and_leaves_the_home_pose_fixed() {
    let mut config = common::slide_bowl();
    config.sim.reset.position_xy = [0.2, 0.1];
    config.sim.reset.yaw = [-std::f64::consts::PI, std::f64::consts::PI];
    let context = EnvContext::new(&config).expect("scene");
    let nominal = context.scene.world_from_object.translation;
    let palm = |env: &Env| {
        *env.world
            .physics
            .bodies
            .get(env.world.gripper.palm)
            .expect("palm")
            .position()
    };
    let home = palm(&Env::new(&context, 0));
    let mut xs = Vec::new();
    for seed in 0..16 {
        let env = Env::new(&context, seed);
        let p = env.world.object_pose(&context.scene).translation - nominal;
        // Within the square (half-extents 0.1 × 0.05 m), with a few mm for the settling drop.
        assert!(
            p.x.abs() <= 0.1 + 0.005 && p.y.abs() <= 0.05 + 0.005,
            "seed {seed}: {p:?}"
        );
        xs.push(p.x);
        assert_eq!(
            env.world.object_pose(&context.scene),
            Env::new(&context, seed).world.object_pose(&context.scene)
        );
        assert_eq!(
            palm(&env).translation,
            home.translation,
            "seed {seed}: the home moved"
        );
    }
    let spread =
        xs.iter().cloned().fold(f32::MIN, f32::max) - xs.iter().cloned().fold(f32::MAX, f32::min);
    assert!(
        spread > 0.1,
        "16 starts spread over only {spread} m of the 0.2 m square"
    );
}
