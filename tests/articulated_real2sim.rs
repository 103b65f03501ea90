//! Articulated real2sim: open_microwave's links are its fitted meshes cut by the task's
//! segmentation, and the door cut from each mesh turns about the hinge the URDF gives.

mod common;

use std::path::Path;

use common::{ROOT, TaskCopy, stderr, tiny_run, zerobot};
use zerobot_compiler::{CompileOptions, build_assets, compile_file, write_plan};
use zerobot_runtime::env::{Env, EnvContext};
use zerobot_runtime::{EnvConfig, Vector};

fn compiled(out: &Path) -> zerobot_compiler::Plan {
    let task = Path::new(ROOT).join("tasks/open_microwave.yaml");
    let options = CompileOptions {
        plan_dir: Some(out.to_path_buf()),
        ..CompileOptions::default()
    };
    let mut compiled = compile_file(&task, &options).expect("compiles");
    build_assets(&mut compiled, out).expect("assets");
    write_plan(&compiled.plan, out).expect("plan written");
    compiled.plan
}

fn obj_vertices(path: &Path) -> Vec<Vector> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| {
            let v: Vec<f32> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            Vector::new(v[0], v[1], v[2])
        })
        .collect()
}

#[test]
fn each_variant_simulates_its_own_fitted_parts_and_the_door_turns_about_the_hinge() {
    let out = tempfile::TempDir::new().unwrap();
    let plan = compiled(out.path());
    let mut door_sizes = Vec::new();
    for variant in ["zerobot", "oracle_mesh", "zb_noprior"] {
        let config = EnvConfig::from_plan(&plan, out.path(), variant).expect("config");
        let assets = config.sim.object.assets.clone().expect("assets");
        let links: Vec<&str> = assets.links.iter().map(|l| l.link.as_str()).collect();
        assert_eq!(links, ["body", "door"], "{variant}");
        let door_asset = &assets.links[1];
        assert!(
            !door_asset.hulls.is_empty(),
            "{variant}: the door is decomposed"
        );
        let door_points = obj_vertices(&out.path().join(&door_asset.mesh));
        door_sizes.push(door_points.len());

        let context = EnvContext::new(&config).expect("scene");
        let model = context.scene.articulation.as_ref().expect("articulated");
        let door_link = &model.links[model.tracked_link];
        // The door collides with its fitted part's hulls, not the URDF's door.obj; the body
        // with its part's hulls too: solid, not a hollow shell a contact could be teleported into.
        assert!(door_link.shapes.len() > 1, "{variant}");
        for link in &model.links {
            assert!(
                link.shapes
                    .iter()
                    .all(|(_, s)| s.as_convex_polyhedron().is_some()),
                "{variant}: `{}` collides with convex hulls only",
                link.name
            );
        }
        let mut env = Env::new(&context, 0);
        let handles = env.world.articulation.clone().expect("handles");
        let base = handles.links[model.root];
        let door = handles.links[model.tracked_link];
        let base_before = *env.world.physics.bodies[base].position();
        let door_before = *env.world.physics.bodies[door].position();
        let rest = model.joint_value(&env.world.physics, &handles);
        assert!(
            rest.abs() < 1e-3,
            "{variant}: the door starts closed, not at {rest} rad"
        );

        // Swing the door open: a torque impulse about +z, then let it run.
        for _ in 0..20 {
            env.world.physics.bodies[door].apply_torque_impulse(Vector::new(0.0, 0.0, 0.02), true);
            env.world.physics.step();
        }
        let angle = model.joint_value(&env.world.physics, &handles);
        assert!(angle > 0.2, "{variant}: the door opened only {angle} rad");
        let base_after = *env.world.physics.bodies[base].position();
        let door_after = *env.world.physics.bodies[door].position();
        assert!(
            (base_after.translation - base_before.translation).length() < 1e-6
                && base_after.rotation.angle_between(base_before.rotation) < 1e-6,
            "{variant}: the base stays put"
        );
        // The hinge from the URDF (body frame (-0.225, -0.16, z), axis z) placed at
        // world_from_base: every point of the door's part keeps its distance to it and its
        // height, and turns by the joint's angle.
        let hinge = Vector::new(0.65 - 0.225, -0.16, 0.14);
        for p in door_points.iter().step_by(7) {
            let (a, b) = (
                door_before.transform_point(*p),
                door_after.transform_point(*p),
            );
            let (ra, rb) = (a - hinge, b - hinge);
            let radius = |r: Vector| (r.x * r.x + r.y * r.y).sqrt();
            assert!(
                (radius(ra) - radius(rb)).abs() < 2e-3,
                "{variant}: {a} → {b}"
            );
            assert!((a.z - b.z).abs() < 2e-3, "{variant}: {a} → {b}");
            if radius(ra) > 0.05 {
                let turned = (ra.x * rb.y - ra.y * rb.x).atan2(ra.x * rb.x + ra.y * rb.y);
                assert!(
                    (turned - angle).abs() < 0.02,
                    "{variant}: turned {turned} rad, the joint says {angle}"
                );
            }
        }
    }
    // Three meshes, three doors: the generated and partial-view doors are not the oracle's.
    assert!(
        door_sizes[0] != door_sizes[1] && door_sizes[2] != door_sizes[1],
        "{door_sizes:?}"
    );
}

#[test]
fn a_segmentation_that_misses_the_door_is_a_located_error() {
    let task = common::task("open_microwave");
    let line = "      box: {center: [-0.27, -0.04, 0.0], size: [0.084, 0.25, 0.27]}";
    assert!(task.contains(line));
    for (name, replacement, code) in [
        (
            "empty",
            "      box: {center: [-0.27, -0.04, 2.0], size: [0.084, 0.25, 0.27]}",
            "compiler::segmentation_empty",
        ),
        (
            "far",
            // The body's far back corner: triangles, but nowhere near the hinge.
            "      box: {center: [0.2, 0.14, 0.0], size: [0.06, 0.06, 0.1]}",
            "compiler::segmentation_misses_joint",
        ),
    ] {
        let copy = TaskCopy::new(&format!("seg_{name}"), &task.replace(line, replacement));
        let out = tempfile::TempDir::new().unwrap();
        let result = compile_file(
            &copy.0,
            &CompileOptions {
                plan_dir: Some(out.path().to_path_buf()),
                ..CompileOptions::default()
            },
        )
        .and_then(|mut c| build_assets(&mut c, out.path()).map(|_| c));
        drop(copy);
        match result {
            Err(zerobot_compiler::CompileError::Invalid { text, diagnostics }) => {
                let d = &diagnostics[0];
                assert_eq!(d.code, code, "{name}: {diagnostics:?}");
                let (line_no, _) = d.line_column(&text);
                let expected = text.lines().position(|l| l == replacement).unwrap() + 1;
                assert_eq!(line_no, expected, "{name}: located at the region");
            }
            other => panic!("{name}: {other:?}"),
        }
    }
}

#[test]
fn a_policy_trained_on_the_generated_parts_is_evaluated_on_the_oracle_parts() {
    let out = tempfile::TempDir::new().unwrap();
    let run = tiny_run("tasks/open_microwave.yaml", out.path());
    let eval = zerobot(
        &[
            "eval",
            run.to_str().unwrap(),
            "--transfer",
            "--envs",
            "2",
            "--episodes",
            "1",
            "--json",
        ],
        &[],
    );
    assert_eq!(eval.status.code(), Some(0), "{}", stderr(&eval));
    let result: serde_json::Value = serde_json::from_slice(&eval.stdout).unwrap();
    assert_eq!(result["episodes"], 2, "{result}");
}

#[test]
fn perceived_through_its_own_parts_the_oracle_sees_exactly_its_own_world() {
    use zerobot_runtime::transfer::{Perception, TrackingNoise};
    let out = tempfile::TempDir::new().unwrap();
    let plan = compiled(out.path());
    let oracle = EnvConfig::from_plan(&plan, out.path(), "oracle_mesh").expect("config");
    let own = EnvContext::new(&oracle).expect("scene");
    let perception =
        Perception::new(&oracle, &oracle, TrackingNoise::default()).expect("perception");
    let transfer = EnvContext::transfer(&oracle, perception).expect("transfer scene");
    for seed in [0, 3, 11] {
        let a = Env::new(&own, seed);
        let b = Env::new(&transfer, seed);
        assert_eq!(
            a.state(&own),
            b.state(&transfer),
            "seed {seed}: the state vector"
        );
        // The residual's goal-flow vector points to the door's goal in both (it pointed to the
        // body's goal, the object's, in the transfer world).
        let (ta, ra) = a.goal_flow_vector(&own);
        let (tb, rb) = b.goal_flow_vector(&transfer);
        assert!(
            (ta - tb).length() < 1e-6 && (ra - rb).length() < 1e-6,
            "seed {seed}"
        );
        assert!(
            ra.length() > 0.5,
            "seed {seed}: the door still has to turn, {ra}"
        );
    }
}
