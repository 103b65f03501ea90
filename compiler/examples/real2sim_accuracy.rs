//! Real2sim accuracy and speed on the task library's synthetic views (realistic depth noise:
//! σ ≈ 1 mm·(d/0.5 m)², dropped edge pixels), against the generator's ground truth in
//! `tasks/assets/<task>/scene.json`. Run from the repository root:
//!
//! ```sh
//! cargo run --release -p zerobot-compiler --example real2sim_accuracy
//! ```

use std::path::Path;
use std::time::Instant;

use nalgebra::{UnitQuaternion, Vector3};
use zerobot_compiler::inputs::image::{load_depth, load_mask};
use zerobot_compiler::inputs::mesh::load_mesh;
use zerobot_compiler::math::quaternion_from_wxyz;
use zerobot_compiler::real2sim::cloud::back_project;
use zerobot_compiler::real2sim::icp::{AlignOptions, align};

const TASKS: [&str; 7] = [
    "multistage_book",
    "push_up_ramp",
    "slide_bowl",
    "novel_poses",
    "pull_from_shelf",
    "grasp_handle",
    "open_microwave",
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!(
        "{:<16} {:>7} {:>10} {:>9} {:>9} {:>8} {:>8}",
        "task", "points", "scale err", "up err°", "rmse mm", "gap", "ICP ms"
    );
    let mut errors = Vec::new();
    for task in TASKS {
        let compiled = zerobot_compiler::compile_file(
            Path::new(&format!("tasks/{task}.yaml")),
            &Default::default(),
        )
        .map_err(|e| format!("{task}: {e}"))?;
        let view = compiled.plan.variants[0]
            .sim
            .view
            .clone()
            .ok_or("no view")?;
        let depth = load_depth(&Path::new("tasks").join(&view.depth))?;
        let mask = load_mask(&Path::new("tasks").join(&view.mask))?;
        let cloud = back_project(
            &depth,
            &mask,
            &view.intrinsics,
            view.depth_scale,
            &view.world_from_camera,
        )?;
        let scene: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(format!(
            "tasks/assets/{task}/scene.json"
        ))?)?;
        let object = &scene["object"];
        let name = object["name"].as_str().ok_or("name")?;
        let mesh = load_mesh(Path::new(&format!(
            "tasks/assets/objects/{name}/generated.obj"
        )))?;
        let started = Instant::now();
        let fit = align(
            &mesh,
            &cloud,
            view.world_from_camera.position,
            &AlignOptions::default(),
        )?;
        let ms = started.elapsed().as_secs_f64() * 1e3;
        // generated = yaw · (reference − centre) / max_extent, so the true scale is 1 / that scale.
        let true_scale = 1.0
            / object["generated_from_object"]["scale"]
                .as_f64()
                .ok_or("scale")?;
        let scale_error = fit.world_from_mesh.scale / true_scale - 1.0;
        // Up-axis error: where the fit sends the mesh's z against where the truth sends it.
        let q = &object["world_from_object"]["quat_wxyz"];
        let truth: UnitQuaternion<f64> =
            quaternion_from_wxyz([0, 1, 2, 3].map(|i| q[i].as_f64().unwrap_or(0.0)));
        let yaw = object["generated_from_object"]["yaw_deg"]
            .as_f64()
            .unwrap_or(0.0)
            .to_radians();
        let world_from_generated =
            truth * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -yaw);
        let up_error = (fit.world_from_mesh.rotation * Vector3::z())
            .angle(&(world_from_generated * Vector3::z()))
            .to_degrees();
        println!(
            "{task:<16} {:>7} {:>9.2}% {:>9.2} {:>9.2} {:>8.3} {:>8.0}",
            cloud.points.len(),
            scale_error * 100.0,
            up_error,
            fit.rmse * 1e3,
            fit.runner_up_gap,
            ms
        );
        errors.push(scale_error.abs());
    }
    errors.sort_by(f64::total_cmp);
    println!(
        "median |scale error|: {:.2}%",
        errors[errors.len() / 2] * 100.0
    );
    Ok(())
}
