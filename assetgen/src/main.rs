//! zerobot-assetgen: regenerates the task library's assets (tasks/assets/) deterministically.
//!
//! Usage: `zerobot-assetgen <output-dir>`

mod backgrounds;
mod mesh;
mod noise;
mod objects;
mod pose;
mod readme;
mod render;
mod rng;
mod scenes;
mod standin;
mod urdf;
mod views;
mod write;

use std::path::Path;

use crate::mesh::{TriMesh, to_obj};
use crate::noise::{GeneratedFromObject, normalised, stand_in};
use crate::objects::{ObjectAsset, all_objects};
use crate::render::Render;
use crate::rng::seed_from_name;
use crate::scenes::Scene;
use crate::standin::compare::{Comparison, compare};
use crate::standin::view::View;
use crate::standin::{Construction, Severity};
use crate::write::write_atomic;

const USAGE: &str = "usage: zerobot-assetgen <output-dir> [--severity mild|typical|hard]   (e.g. tasks/assets; default typical)";

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let parsed = match args.as_slice() {
        [out] => Some((out.clone(), Severity::Typical)),
        [out, flag, level] | [flag, level, out] if flag == "--severity" => {
            Severity::parse(level).map(|s| (out.clone(), s))
        }
        _ => None,
    };
    let Some((out, severity)) = parsed else {
        eprintln!("{USAGE}");
        std::process::exit(2);
    };
    if let Err(message) = run(Path::new(&out), severity) {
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

fn write_object(root: &Path, object: &ObjectAsset) -> Result<(), String> {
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
    Ok(())
}

/// One severity's stand-in of an object seen in a scene: the generated mesh (normalised and
/// yawed), its similarity to the object frame, the mesh in the object frame, and how it was
/// made (`None` for `Mild`, which does not use the view).
pub struct StandIn {
    pub generated: TriMesh,
    pub generated_from_object: GeneratedFromObject,
    pub in_object: TriMesh,
    pub construction: Option<Construction>,
}

/// The view the stand-in works from: the scene's noise-free render.
pub fn scene_view<'a>(
    scene: &Scene,
    object: &ObjectAsset,
    render: &'a Render,
    camera: render::Camera,
) -> View<'a> {
    let world_from_object = scene.world_from_object();
    let support_z = object
        .reference
        .vertices
        .iter()
        .map(|&p| world_from_object.apply(p)[2])
        .fold(f64::INFINITY, f64::min);
    let cell = standin::MIN_CELL.max({
        let (lo, hi) = object.reference.bbox();
        let e = mesh::sub(hi, lo);
        e[0].max(e[1]).max(e[2]) / standin::CELLS_ACROSS
    });
    View {
        camera,
        render,
        world_from_object,
        tolerance: (1.5 * cell).max(0.002),
        support_z: support_z - 0.5 * cell,
    }
}

pub fn make_stand_in(
    scene: &Scene,
    object: &ObjectAsset,
    severity: Severity,
) -> Result<StandIn, String> {
    let seed = seed_from_name(object.name);
    let Some(params) = severity.params() else {
        let (generated, generated_from_object) =
            stand_in(&object.reference, object.generated_yaw_deg, seed);
        let in_object = generated.map_vertices(|p| generated_from_object.object_from_generated(p));
        return Ok(StandIn {
            generated,
            generated_from_object,
            in_object,
            construction: None,
        });
    };
    let (camera, render) = views::render_scene(scene, object)?;
    let view = scene_view(scene, object, &render, camera);
    let (in_object, construction) = standin::from_view(&object.reference, &view, &params, seed)
        .map_err(|e| format!("{}: stand-in ({severity}): {e}", object.name))?;
    if !mesh::is_closed_cycle(&in_object) || in_object.signed_volume() <= 0.0 {
        return Err(format!(
            "{} stand-in ({severity}): the surface is not closed and outward",
            object.name
        ));
    }
    let (generated, generated_from_object) = normalised(&in_object, object.generated_yaw_deg);
    Ok(StandIn {
        generated,
        generated_from_object,
        in_object,
        construction: Some(construction),
    })
}

/// One row of the stand-in table: task, object, severity and the comparison with the reference.
pub struct StandInRow {
    pub task: &'static str,
    pub object: &'static str,
    pub severity: Severity,
    pub triangles: usize,
    pub comparison: Comparison,
    pub planes: usize,
    pub observed_share: Option<f64>,
    /// Peak drift of the unseen side used (fraction of the largest extent).
    pub drift: Option<f64>,
}

fn run(root: &Path, severity: Severity) -> Result<(), String> {
    let objects = all_objects();
    for object in &objects {
        write_object(root, object)?;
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

    let mut rows = Vec::new();
    let mut generated_by = std::collections::HashMap::new();
    for scene in scenes::all_scenes(shelf) {
        let index = objects
            .iter()
            .position(|o| o.name == scene.object)
            .ok_or_else(|| format!("scene {} names unknown object {}", scene.task, scene.object))?;
        let object = &objects[index];
        // The stand-in is made from the view: one scene per object.
        if let Some(other) = generated_by.insert(object.name, scene.task) {
            return Err(format!(
                "object {} appears in scenes {other} and {}: its generated mesh is made from one view",
                object.name, scene.task
            ));
        }
        let mut chosen = None;
        for level in Severity::ALL {
            let made = make_stand_in(&scene, object, level)?;
            let comparison = compare(&made.in_object, &object.reference);
            rows.push(StandInRow {
                task: scene.task,
                object: object.name,
                severity: level,
                triangles: made.generated.triangles.len(),
                comparison,
                planes: made.construction.as_ref().map_or(0, |c| c.planes.len()),
                observed_share: made.construction.as_ref().map(|c| c.observed_share),
                drift: made.construction.as_ref().map(|c| c.drift),
            });
            if level == severity {
                chosen = Some(made);
            }
        }
        let Some(made) = chosen else {
            return Err(format!("no {severity} stand-in for {}", object.name));
        };
        let g = made.generated_from_object;
        let header = [
            format!("zerobot generated mesh of '{}'", object.name),
            format!(
                "STAND-IN for an image-to-3D output, severity {severity}, made from the {} view (tasks/assets/README.md); not produced by a network",
                scene.task
            ),
            format!(
                "generated_from_object: p_generated = Rz({} deg) * ({:.9} * (p_object - [{:.6}, {:.6}, {:.6}]))",
                g.yaw_deg, g.scale, g.centre[0], g.centre[1], g.centre[2]
            ),
        ];
        let header: Vec<&str> = header.iter().map(String::as_str).collect();
        write_text(
            &root.join("objects").join(object.name).join("generated.obj"),
            &to_obj(&made.generated, &header),
        )?;
        let summary = views::write_view(root, &scene, object, g)?;
        println!(
            "{:<16} {:<11} mask_pixels {:>6}  valid_depth_in_mask {:>6}",
            scene.task, scene.object, summary.mask_pixels, summary.valid_depth_in_mask
        );
    }
    let table = readme::stand_in_table(&rows, severity);
    println!("{table}");
    write_text(&root.join("README.md"), &readme::readme(&table))?;
    Ok(())
}
