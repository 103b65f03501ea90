//! ICP tests: synthetic partial views with a known answer, a symmetric object, the task assets.

use std::path::{Path, PathBuf};
use std::time::Instant;

use nalgebra::{UnitQuaternion, Vector3};

use super::*;
use crate::inputs::image::{load_depth, load_mask};
use crate::inputs::mesh::load_mesh;
use crate::math::quaternion_from_wxyz;
use crate::plan::{Intrinsics, Pose};
use crate::real2sim::cloud::{ObservedDepth, back_project};
use crate::real2sim::surface::exterior_samples;

/// An axis-aligned box from `lo` to `hi`, outward winding, 12 triangles.
fn push_box(mesh: &mut TriMesh, lo: [f64; 3], hi: [f64; 3]) {
    let base = mesh.vertices.len() as u32;
    for i in 0..8u32 {
        let pick = |k: usize| if (i >> k) & 1 == 1 { hi[k] } else { lo[k] };
        mesh.vertices.push([pick(0), pick(1), pick(2)]);
    }
    let quads: [[u32; 4]; 6] = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    for [a, b, c, d] in quads {
        mesh.triangles.push([base + a, base + b, base + c]);
        mesh.triangles.push([base + a, base + c, base + d]);
    }
}

/// Three boxes of different sizes, none placed symmetrically: one pose fits.
fn lopsided_blocks() -> TriMesh {
    let mut mesh = TriMesh::default();
    push_box(&mut mesh, [-0.5, -0.3, -0.15], [0.5, 0.3, 0.15]);
    push_box(&mut mesh, [0.2, 0.0, 0.15], [0.5, 0.3, 0.75]);
    push_box(&mut mesh, [-0.5, -0.5, -0.15], [-0.2, -0.3, 0.05]);
    mesh
}

/// A closed cylinder of radius 0.3 and height 1 along z, 48 sides.
fn cylinder() -> TriMesh {
    let sides = 48u32;
    let mut mesh = TriMesh::default();
    for i in 0..sides {
        let angle = i as f64 / sides as f64 * std::f64::consts::TAU;
        let (x, y) = (0.3 * angle.cos(), 0.3 * angle.sin());
        mesh.vertices.push([x, y, -0.5]);
        mesh.vertices.push([x, y, 0.5]);
    }
    let bottom = mesh.vertices.len() as u32;
    mesh.vertices.push([0.0, 0.0, -0.5]);
    mesh.vertices.push([0.0, 0.0, 0.5]);
    for i in 0..sides {
        let j = (i + 1) % sides;
        let (a, b, c, d) = (2 * i, 2 * j, 2 * j + 1, 2 * i + 1);
        mesh.triangles.push([a, b, c]);
        mesh.triangles.push([a, c, d]);
        mesh.triangles.push([bottom, b, a]);
        mesh.triangles.push([bottom + 1, d, c]);
    }
    mesh
}

/// The camera-facing surface of `mesh` under `world_from_mesh`, with Gaussian noise of `sigma`
/// metres: what a depth camera at `camera` would see of a convex-ish object.
fn partial_view(
    mesh: &TriMesh,
    world_from_mesh: &Similarity,
    camera: [f64; 3],
    sigma: f64,
) -> PointCloud {
    let mut rng = SplitMix64::new(99);
    let mut gaussian = move || {
        let (u1, u2) = (rng.next_f64().max(1e-300), rng.next_f64());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    };
    let mut cloud = PointCloud::default();
    // A camera sees the outside only: no points on the faces where the blocks meet.
    let (samples, _) = exterior_samples(mesh, sample_surface(mesh, 6000, 1234));
    for sample in samples {
        let point = world_from_mesh.apply(sample.point);
        let normal = world_from_mesh.rotate(sample.normal);
        let towards_camera = Vector3::from(camera) - Vector3::from(point);
        if towards_camera.dot(&Vector3::from(normal)) > 0.0 {
            cloud.points.push(point.map(|x| x + sigma * gaussian()));
            cloud.normals.push(normal);
        }
    }
    cloud
}

fn known_pose() -> Similarity {
    Similarity {
        scale: 0.2,
        rotation: UnitQuaternion::from_euler_angles(0.4, -0.3, 2.2),
        translation: Vector3::new(0.5, 0.05, 0.1),
    }
}

const CAMERA: [f64; 3] = [0.1, -0.25, 0.45];

#[test]
fn recovers_a_known_similarity_from_a_noisy_partial_view() {
    let mesh = lopsided_blocks();
    let truth = known_pose();
    let cloud = partial_view(&mesh, &truth, CAMERA, 0.001);
    let started = Instant::now();
    let fit = align(&mesh, &cloud, CAMERA, &AlignOptions::default()).expect("aligns");
    let found = fit.world_from_mesh;
    let rotation_error = found.rotation.angle_to(&truth.rotation).to_degrees();
    let offset = (found.translation - truth.translation).norm();
    eprintln!(
        "synthetic: scale {:.5} rotation error {rotation_error:.3}° translation error {:.2} mm fitness {:.3} gap {:.3} in {:?}",
        found.scale,
        offset * 1e3,
        fit.fitness,
        fit.runner_up_gap,
        started.elapsed()
    );
    assert!(
        (found.scale / 0.2 - 1.0).abs() < 0.01,
        "scale {}",
        found.scale
    );
    assert!(rotation_error < 2.0, "rotation error {rotation_error}°");
    assert!(offset < 0.003, "translation error {offset} m");
    assert!(fit.fitness > 0.95 && fit.rmse < 0.003, "{fit:?}");
    assert!(
        fit.runner_up_gap > 0.1,
        "an asymmetric object is unambiguous: {fit:?}"
    );
}

#[test]
fn same_seed_same_result_whatever_the_thread_count() {
    let mesh = lopsided_blocks();
    let cloud = partial_view(&mesh, &known_pose(), CAMERA, 0.001);
    let options = AlignOptions {
        hypotheses: 16,
        iterations: 12,
        ..AlignOptions::default()
    };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool")
            .install(|| align(&mesh, &cloud, CAMERA, &options))
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn a_cylinder_seen_from_the_side_is_reported_ambiguous() {
    let mesh = cylinder();
    let truth = Similarity {
        scale: 0.2,
        rotation: UnitQuaternion::from_euler_angles(std::f64::consts::FRAC_PI_2, 0.0, 0.3),
        translation: Vector3::new(0.5, 0.0, 0.06),
    };
    let cloud = partial_view(&mesh, &truth, [0.1, 0.0, 0.2], 0.001);
    let fit = align(&mesh, &cloud, [0.1, 0.0, 0.2], &AlignOptions::default()).expect("aligns");
    eprintln!("cylinder: {fit:?}");
    assert!(
        (fit.world_from_mesh.scale / 0.2 - 1.0).abs() < 0.02,
        "{fit:?}"
    );
    assert!(
        fit.runner_up_gap < 0.05,
        "a symmetric object is ambiguous: {fit:?}"
    );
    assert!(fit.runner_up_fitness > 0.9, "{fit:?}");
}

#[test]
fn empty_inputs_are_errors() {
    let mesh = lopsided_blocks();
    let cloud = partial_view(&mesh, &known_pose(), CAMERA, 0.0);
    let options = AlignOptions::default();
    assert_eq!(
        align(&mesh, &PointCloud::default(), CAMERA, &options),
        Err(AlignError::EmptyCloud)
    );
    assert_eq!(
        align(&TriMesh::default(), &cloud, CAMERA, &options),
        Err(AlignError::EmptyMesh)
    );
    // A cloud a kilometre away from where the mesh can reach loses every correspondence.
    let far = PointCloud {
        points: vec![[1000.0, 0.0, 0.0], [1000.0, 1.0, 0.0], [0.0, 1000.0, 5.0]],
        normals: vec![[0.0, 0.0, 1.0]; 3],
    };
    assert_eq!(
        align(&mesh, &far, CAMERA, &options),
        Err(AlignError::NoConvergence { hypotheses: 64 })
    );
    assert_eq!(
        AlignError::NoConvergence { hypotheses: 64 }.to_string(),
        "none of the 64 ICP hypotheses converged (each lost its correspondences); check that the mask covers the object and the mesh is the right object"
    );
}

/// One task's view and its true `world_from_generated`, from the asset files.
struct TaskView {
    cloud: PointCloud,
    observed: ObservedDepth,
    camera: [f64; 3],
    generated: TriMesh,
    world_from_generated: Similarity,
}

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tasks/assets")
}

fn load_task(task: &str) -> TaskView {
    let dir = assets().join(task);
    let text = std::fs::read_to_string(dir.join("scene.json")).expect("scene.json");
    let scene: serde_json::Value = serde_json::from_str(&text).expect("scene json");
    let numbers = |value: &serde_json::Value| -> Vec<f64> {
        value
            .as_array()
            .expect("array")
            .iter()
            .map(|x| x.as_f64().expect("number"))
            .collect()
    };
    let pose = |value: &serde_json::Value| {
        let p = numbers(&value["position"]);
        let q = numbers(&value["quat_wxyz"]);
        Pose {
            position: [p[0], p[1], p[2]],
            quat_wxyz: [q[0], q[1], q[2], q[3]],
        }
    };
    let k = &scene["intrinsics"];
    let intrinsics = Intrinsics {
        fx: k["fx"].as_f64().expect("fx"),
        fy: k["fy"].as_f64().expect("fy"),
        cx: k["cx"].as_f64().expect("cx"),
        cy: k["cy"].as_f64().expect("cy"),
        width: k["width"].as_u64().expect("width") as u32,
        height: k["height"].as_u64().expect("height") as u32,
    };
    let world_from_camera = pose(&scene["camera"]["world_from_camera"]);
    let depth = load_depth(&dir.join("view/depth.png")).expect("depth");
    let mask = load_mask(&dir.join("view/mask.png")).expect("mask");
    let depth_scale = scene["depth_scale"].as_f64().expect("depth_scale");
    let cloud =
        back_project(&depth, &mask, &intrinsics, depth_scale, &world_from_camera).expect("cloud");
    let observed =
        ObservedDepth::new(&depth, &intrinsics, depth_scale, &world_from_camera).expect("depth");
    let object = &scene["object"];
    let generated_path = dir.join(object["generated_mesh"].as_str().expect("path"));
    let generated = load_mesh(&generated_path).expect("generated mesh");
    let world_from_object = pose(&object["world_from_object"]);
    // p_generated = Rz(yaw) · (scale · (p_object − centre)).
    let scale = object["generated_from_object"]["scale"]
        .as_f64()
        .expect("scale");
    let rotation = UnitQuaternion::from_axis_angle(
        &Vector3::z_axis(),
        object["generated_from_object"]["yaw_deg"]
            .as_f64()
            .expect("yaw")
            .to_radians(),
    );
    let centre = numbers(&object["generated_from_object"]["centre"]);
    let generated_from_object = Similarity {
        scale,
        rotation,
        translation: -(rotation * Vector3::new(centre[0], centre[1], centre[2])) * scale,
    };
    let world_from_object = Similarity {
        scale: 1.0,
        rotation: quaternion_from_wxyz(world_from_object.quat_wxyz),
        translation: Vector3::from(world_from_object.position),
    };
    TaskView {
        cloud,
        observed,
        camera: world_from_camera.position,
        generated,
        world_from_generated: world_from_object.compose(&generated_from_object.inverse()),
    }
}

const TASKS: [&str; 7] = [
    "slide_bowl",
    "push_up_ramp",
    "multistage_book",
    "novel_poses",
    "pull_from_shelf",
    "grasp_handle",
    "open_microwave",
];

/// Aligns every task's generated mesh (the `typical` stand-in, whose invented side and
/// proportions are deliberately wrong) to its view, without and with the free-space ranking,
/// and prints the errors against the stand-in's own normalisation. With the ranking the scale
/// must hold within 15 % everywhere and 5 % on the bowl, which the view shows well.
#[test]
fn generated_meshes_align_to_the_task_views() {
    for task in TASKS {
        let view = load_task(task);
        let truth = view.world_from_generated;
        let up = |s: &Similarity| s.rotation * Vector3::z();
        let mut scale_errors = Vec::new();
        for observed in [None, Some(&view.observed)] {
            let started = Instant::now();
            let fit = align_in_view(
                &view.generated,
                &view.cloud,
                view.camera,
                observed,
                &AlignOptions::default(),
            )
            .expect("aligns");
            let elapsed = started.elapsed();
            let found = fit.world_from_mesh;
            let scale_error = found.scale / truth.scale - 1.0;
            let rotation_error = found.rotation.angle_to(&truth.rotation).to_degrees();
            // Symmetric objects (bowl, can, bottles) have no yaw to recover: the up axis is
            // what to look at.
            let up_error = up(&found).angle(&up(&truth)).to_degrees();
            eprintln!(
                "{task:>16} {}: {} cloud points, scale error {:+.2}%, rotation error {rotation_error:.1}° (up axis {up_error:.1}°), fitness {:.3}, rmse {:.1} mm, free space {:.3}, runner-up {:.3} (gap {:.3}), {} hypotheses, {:.0} ms",
                if observed.is_some() {
                    "in view"
                } else {
                    "cloud only"
                },
                view.cloud.points.len(),
                scale_error * 100.0,
                fit.fitness,
                fit.rmse * 1e3,
                fit.free_space_violation,
                fit.runner_up_fitness,
                fit.runner_up_gap,
                fit.hypotheses,
                elapsed.as_secs_f64() * 1e3,
            );
            scale_errors.push(scale_error);
        }
        let limit = if task == "slide_bowl" { 0.05 } else { 0.15 };
        assert!(
            scale_errors[1].abs() <= limit,
            "{task}: scale error {} in the view (cloud only: {})",
            scale_errors[1],
            scale_errors[0]
        );
    }
}
