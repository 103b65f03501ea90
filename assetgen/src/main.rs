//! zerobot-assetgen: regenerates the task library's assets (tasks/assets/) deterministically.
//!
//! Usage: `zerobot-assetgen <output-dir>`

mod backgrounds;
mod library;
mod mesh;
mod noise;
mod objects;
mod pose;
mod readme;
mod render;
mod rng;
mod scenes;
mod urdf;
mod views;
mod write;

use std::path::Path;

use crate::mesh::to_obj;
use crate::noise::{GeneratedFromObject, stand_in};
use crate::objects::{ObjectAsset, all_objects};
use crate::rng::seed_from_name;
use crate::write::write_atomic;

const STAND_IN_HEADER: &str = "stand-in for an image-to-3D output: reference mesh normalised to a unit box, yawed, with smooth shape noise; not produced by a network";

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [out] = args.as_slice() else {
        eprintln!("usage: zerobot-assetgen <output-dir>   (e.g. tasks/assets)");
        std::process::exit(2);
    };
    if let Err(message) = run(Path::new(out)) {
        eprintln!("error: {message}");
        std::process::exit(1);
    }
}

fn write_text(path: &Path, text: &str) -> Result<(), String> {
    write_atomic(path, text.as_bytes())
}

/// Refuses to write a mesh that is not closed and outward-wound: downstream code relies on it.
fn check_closed(name: &str, mesh: &mesh::TriMesh) -> Result<(), String> {
    let (open_edges, misoriented_edges) = mesh::edge_defects(mesh);
    if open_edges > 0 || misoriented_edges > 0 || mesh.signed_volume() <= 0.0 {
        return Err(format!(
            "{name}: mesh is not watertight and outward ({open_edges} open edges, {misoriented_edges} misoriented)"
        ));
    }
    Ok(())
}

fn write_object(root: &Path, object: &ObjectAsset) -> Result<GeneratedFromObject, String> {
    check_closed(object.name, &object.reference)?;
    let folder = root.join("objects").join(object.name);
    let mut header = vec![format!(
        "zerobot reference mesh (true shape) of '{}', object frame: bbox centre, z up, metres",
        object.name
    )];
    header.extend(object.description.iter().cloned());
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    write_text(
        &folder.join("reference.obj"),
        &to_obj(&object.reference, &header),
    )?;

    let (generated, generated_from_object) = stand_in(
        &object.reference,
        object.generated_yaw_deg,
        seed_from_name(object.name),
    );
    let similarity = format!(
        "generated_from_object: p_generated = Rz({} deg) * ({:.9} * p_object), then the shape noise",
        object.generated_yaw_deg, generated_from_object.scale
    );
    let name = format!("zerobot generated mesh of '{}'", object.name);
    write_text(
        &folder.join("generated.obj"),
        &to_obj(&generated, &[&name, STAND_IN_HEADER, &similarity]),
    )?;

    if let Some(articulation) = &object.articulation {
        write_text(
            &folder.join("body.obj"),
            &to_obj(
                &articulation.body,
                &["zerobot microwave body link mesh, body link frame (body bbox centre), metres"],
            ),
        )?;
        write_text(
            &folder.join("door.obj"),
            &to_obj(
                &articulation.door,
                &[
                    "zerobot microwave door link mesh (slab + handle), door link frame on the hinge axis, metres",
                ],
            ),
        )?;
        write_text(
            &folder.join(format!("{}.urdf", object.name)),
            &urdf::microwave_urdf(articulation, object.colour),
        )?;
    }
    Ok(generated_from_object)
}

fn run(root: &Path) -> Result<(), String> {
    let objects = all_objects();
    let mut generated = Vec::new();
    for object in &objects {
        generated.push(write_object(root, object)?);
    }

    let shelf = backgrounds::shelf();
    check_closed("shelf", &shelf)?;
    write_text(
        &root.join("backgrounds").join("shelf.obj"),
        &to_obj(&shelf, backgrounds::SHELF_DESCRIPTION),
    )?;
    write_text(
        &root.join("robots").join("franka_hand.urdf"),
        &urdf::franka_hand_urdf(),
    )?;

    for scene in scenes::all_scenes(shelf) {
        let index = objects
            .iter()
            .position(|o| o.name == scene.object)
            .ok_or_else(|| format!("scene {} names unknown object {}", scene.task, scene.object))?;
        let summary = views::write_view(root, &scene, &objects[index], generated[index])?;
        println!(
            "{:<16} {:<11} mask_pixels {:>6}  valid_depth_in_mask {:>6}",
            scene.task, scene.object, summary.mask_pixels, summary.valid_depth_in_mask
        );
    }
    library::write_library(root)?;
    write_text(&root.join("README.md"), readme::README)?;
    Ok(())
}
