//! A variant's scene as MJCF, MuJoCo's model format: the same bodies, shapes, masses, frictions,
//! joints, drives, time step and solver iterations as the rapier world of [`crate::world`], so
//! that the two engines can step the same scene side by side (`zerobot bench mujoco`,
//! docs/benchmarks.md) and anyone can take a zerobot scene into MuJoCo.
//!
//! How each part maps:
//! - the object: a free body (`<freejoint>`) of one mesh geom per convex piece (MuJoCo collides
//!   with a mesh's convex hull, which is the piece), each with its share of the mass, so MuJoCo
//!   computes the same centre of mass and inertia from uniform density per piece as rapier does;
//! - the background: static geoms of the world body (boxes, the ramp's hull, cylinders; a mesh
//!   background becomes its convex hull in MuJoCo, which the exporter says);
//! - the gripper: rapier's palm is kinematic (position-based: it goes where it is put, and
//!   contacts see the velocity of its sweep). MuJoCo's kinematic bodies (mocap) jump and have
//!   no velocity, so a push would resolve by penetration alone and knock the object ahead; the
//!   palm is instead a free body of [`PALM_MASS`] (gravity compensated) held to a mocap target
//!   `palm_target` by a stiff weld, MuJoCo's usual way to drive a hand. Each finger is a child
//!   body of the palm on a slide joint with the URDF's axis and limits, driven by a position
//!   actuator with the same stiffness, damping and force cap as rapier's force-based joint
//!   motor;
//! - contacts: rapier combines two colliders' frictions by their average, MuJoCo by their
//!   maximum, so every colliding pair is listed explicitly (`<contact><pair>`) with the
//!   average, and no geom collides by `contype`/`conaffinity` (the gripper's own parts never
//!   collide, as in rapier); no torsional or rolling friction (rapier has none);
//! - the solver: the same `timestep` and `iterations`; the contact stiffness as near rapier's
//!   (120 Hz springs) as MuJoCo allows: `solref` time constant of two time steps (MuJoCo's
//!   stability floor), critically damped; the finger limits as stiff (rapier's are hard).
//!
//! What does not map: the welded palm trails its target by a few millimetres under load
//! (rapier's goes exactly where it is put). docs/benchmarks.md measures how far apart the
//! engines leave a pushed object.
//!
//! Articulated objects are not exported yet (their links and joint would map to bodies and a
//! hinge or slide joint the same way): the exporter refuses them with [`MjcfError`].

use std::fmt::Write as _;

use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d::prelude::SharedShape;

use crate::gripper::{FINGER_DAMPING, FINGER_STIFFNESS, SQUEEZE_OVERSHOOT};

/// The MJCF palm's mass, kilograms: five times the fingers' and several times a task object's,
/// so that the weld, not the contact, decides where the palm goes.
pub const PALM_MASS: f32 = 1.0;
use crate::world::Scene;

#[derive(Debug, thiserror::Error)]
pub enum MjcfError {
    #[error(
        "the scene is articulated ({0}): MJCF export covers rigid-object scenes (the articulation's links and joint are not exported yet)"
    )]
    Articulated(String),
    #[error("{what} has a shape MJCF export does not know ({shape})")]
    Shape { what: String, shape: String },
}

/// The MJCF of `scene`, and what the export approximates (one line each).
pub fn scene_mjcf(scene: &Scene, model_name: &str) -> Result<(String, Vec<String>), MjcfError> {
    if let Some(articulation) = &scene.config.sim.articulation {
        return Err(MjcfError::Articulated(articulation.urdf.clone()));
    }
    let sim = &scene.config.sim;
    let mut notes = Vec::new();
    let mut assets = String::new();
    let mut world = String::new();
    // (geom name, friction, role) of every colliding geom.
    let mut background_geoms = Vec::new();
    let mut object_geoms = Vec::new();
    let mut gripper_geoms = Vec::new();

    for (i, body) in scene.background.iter().enumerate() {
        let name = format!("background_{i}");
        if body.shape.as_trimesh().is_some() {
            notes.push(format!(
                "{name} is a triangle mesh: MuJoCo collides with its convex hull"
            ));
        }
        let geom = geom_xml(&name, &body.shape, &body.world_from_shape, &mut assets)
            .ok_or_else(|| shape_error(&name, &body.shape))?;
        writeln!(world, "    {geom}/>").ok();
        background_geoms.push((name, body.friction));
    }

    if let Some(object) = &scene.object {
        let pose = &scene.world_from_object;
        writeln!(
            world,
            "    <body name=\"object\" {}>\n      <freejoint name=\"object\"/>",
            pose_attrs(pose)
        )
        .ok();
        for (i, (shape, mass)) in object.pieces.iter().enumerate() {
            let name = format!("object_{i}");
            let geom = geom_xml(&name, shape, &Pose::IDENTITY, &mut assets)
                .ok_or_else(|| shape_error(&name, shape))?;
            writeln!(world, "      {geom} mass=\"{}\"/>", num(*mass)).ok();
            object_geoms.push((name, object.friction));
        }
        world.push_str("    </body>\n");
        if object.restitution > 0.0 {
            notes.push(format!(
                "the object's restitution {} is not exported (MuJoCo models bounce through solref)",
                object.restitution
            ));
        }
    }

    let gripper = &scene.gripper;
    writeln!(
        world,
        "    <body name=\"palm_target\" mocap=\"true\" {}/>",
        pose_attrs(&Pose::IDENTITY)
    )
    .ok();
    writeln!(
        world,
        "    <body name=\"palm\" gravcomp=\"1\" {}>\n      <freejoint name=\"palm\"/>",
        pose_attrs(&Pose::IDENTITY)
    )
    .ok();
    let palm_piece_mass = PALM_MASS / gripper.palm_shapes.len().max(1) as f32;
    for (i, (palm_from_shape, shape)) in gripper.palm_shapes.iter().enumerate() {
        let name = format!("palm_{i}");
        let geom = geom_xml(&name, shape, palm_from_shape, &mut assets)
            .ok_or_else(|| shape_error(&name, shape))?;
        writeln!(world, "      {geom} mass=\"{}\"/>", num(palm_piece_mass)).ok();
        gripper_geoms.push((name, gripper.friction));
    }
    let mut actuators = String::new();
    // rapier's joint limits are hard; MuJoCo's default limit is soft enough that the squeezing
    // motor (its target past closed, as rapier's) pushes a finger 6 mm through it.
    let solref = format!("{} 1", num((2.0 * sim.physics_dt) as f32));
    for (f, finger) in gripper.fingers.iter().enumerate() {
        let side = if f == 0 { "left" } else { "right" };
        writeln!(
            world,
            "      <body name=\"{side}_finger\" gravcomp=\"1\" {}>\n        <joint name=\"{side}_finger\" type=\"slide\" axis=\"{}\" range=\"{} {}\" solreflimit=\"{solref}\" solimplimit=\"0.99 0.999 0.0001\"/>",
            pose_attrs(&finger.palm_from_joint),
            vec_text(finger.axis),
            num(finger.limits[0]),
            num(finger.limits[1]),
        )
        .ok();
        let piece_mass = finger.mass / finger.shapes.len().max(1) as f32;
        for (i, (finger_from_shape, shape)) in finger.shapes.iter().enumerate() {
            let name = format!("{side}_finger_{i}");
            let geom = geom_xml(&name, shape, finger_from_shape, &mut assets)
                .ok_or_else(|| shape_error(&name, shape))?;
            writeln!(world, "        {geom} mass=\"{}\"/>", num(piece_mass)).ok();
            gripper_geoms.push((name, gripper.friction));
        }
        world.push_str("      </body>\n");
        writeln!(
            actuators,
            "    <position name=\"{side}_finger\" joint=\"{side}_finger\" kp=\"{}\" kv=\"{}\" forcerange=\"{} {}\" ctrlrange=\"{} {}\"/>",
            num(FINGER_STIFFNESS),
            num(FINGER_DAMPING),
            num(-gripper.grip_force),
            num(gripper.grip_force),
            num(finger.limits[0] - SQUEEZE_OVERSHOOT),
            num(finger.limits[1]),
        )
        .ok();
    }
    world.push_str("    </body>\n");

    // Every pair rapier would collide, with rapier's friction (the average).
    let mut pairs = String::new();
    let mut pair = |a: &(String, f32), b: &(String, f32)| {
        let mu = 0.5 * (a.1 + b.1);
        writeln!(
            pairs,
            "    <pair geom1=\"{}\" geom2=\"{}\" condim=\"3\" friction=\"{} {} 0 0 0\" solref=\"{solref}\"/>",
            a.0,
            b.0,
            num(mu),
            num(mu)
        )
        .ok();
    };
    for o in &object_geoms {
        for other in background_geoms.iter().chain(&gripper_geoms) {
            pair(o, other);
        }
    }
    for g in &gripper_geoms {
        for b in &background_geoms {
            pair(g, b);
        }
    }

    let gravity = scene.gravity;
    let mut xml = String::new();
    writeln!(
        xml,
        "<!-- {model_name}: exported by zerobot from the compiled plan (runtime/src/mjcf.rs). -->"
    )
    .ok();
    writeln!(xml, "<mujoco model=\"{}\">", escape(model_name)).ok();
    xml.push_str("  <compiler angle=\"radian\" autolimits=\"true\"/>\n");
    writeln!(
        xml,
        "  <option timestep=\"{}\" iterations=\"{}\" gravity=\"{}\" cone=\"pyramidal\" integrator=\"implicitfast\"/>",
        num(sim.physics_dt as f32),
        sim.solver_iterations.max(1),
        vec_text(gravity)
    )
    .ok();
    xml.push_str("  <default>\n    <geom contype=\"0\" conaffinity=\"0\"/>\n  </default>\n");
    writeln!(xml, "  <asset>\n{assets}  </asset>").ok();
    writeln!(xml, "  <worldbody>\n{world}  </worldbody>").ok();
    writeln!(xml, "  <contact>\n{pairs}  </contact>").ok();
    writeln!(
        xml,
        "  <equality>\n    <weld name=\"palm\" body1=\"palm_target\" body2=\"palm\" solref=\"{solref}\" solimp=\"0.99 0.999 0.0001\"/>\n  </equality>"
    )
    .ok();
    writeln!(xml, "  <actuator>\n{actuators}  </actuator>").ok();
    xml.push_str("</mujoco>\n");
    Ok((xml, notes))
}

fn shape_error(what: &str, shape: &SharedShape) -> MjcfError {
    MjcfError::Shape {
        what: what.to_owned(),
        shape: format!("{:?}", shape.shape_type()),
    }
}

/// `<geom name=… type=… …` (unclosed: the caller adds attributes and `/>`) of `shape` at `pose`
/// in its body's frame; a convex polyhedron or triangle mesh adds its `<mesh>` to `assets`.
fn geom_xml(name: &str, shape: &SharedShape, pose: &Pose, assets: &mut String) -> Option<String> {
    let open = |kind: &str, size: String, pose: &Pose| {
        format!(
            "<geom name=\"{name}\" type=\"{kind}\" size=\"{size}\" {}",
            pose_attrs(pose)
        )
    };
    if let Some(cuboid) = shape.as_cuboid() {
        return Some(open("box", vec_text(cuboid.half_extents), pose));
    }
    if let Some(ball) = shape.as_ball() {
        return Some(open("sphere", num(ball.radius), pose));
    }
    // rapier's cylinders and capsules stand along y, MuJoCo's along z.
    let y_up = *pose * Pose::from_rotation(Rotation::from_rotation_x(-std::f32::consts::FRAC_PI_2));
    if let Some(cylinder) = shape.as_cylinder() {
        let size = format!("{} {}", num(cylinder.radius), num(cylinder.half_height));
        return Some(open("cylinder", size, &y_up));
    }
    if let Some(capsule) = shape.as_capsule() {
        let (a, b) = (
            pose.transform_point(capsule.segment.a),
            pose.transform_point(capsule.segment.b),
        );
        return Some(format!(
            "<geom name=\"{name}\" type=\"capsule\" size=\"{}\" fromto=\"{} {}\"",
            num(capsule.radius),
            vec_text(a),
            vec_text(b)
        ));
    }
    let points: Vec<Vector> = if let Some(hull) = shape.as_convex_polyhedron() {
        hull.points().to_vec()
    } else if let Some(mesh) = shape.as_trimesh() {
        mesh.vertices().to_vec()
    } else {
        return None;
    };
    let vertices: Vec<String> = points.iter().map(|&p| vec_text(p)).collect();
    writeln!(
        assets,
        "    <mesh name=\"{name}\" vertex=\"{}\"/>",
        vertices.join("  ")
    )
    .ok();
    Some(format!(
        "<geom name=\"{name}\" type=\"mesh\" mesh=\"{name}\" {}",
        pose_attrs(pose)
    ))
}

/// `pos="…" quat="w x y z"`.
fn pose_attrs(pose: &Pose) -> String {
    let r = pose.rotation.normalize();
    format!(
        "pos=\"{}\" quat=\"{} {} {} {}\"",
        vec_text(pose.translation),
        num(r.w),
        num(r.x),
        num(r.y),
        num(r.z)
    )
}

fn vec_text(v: Vector) -> String {
    format!("{} {} {}", num(v.x), num(v.y), num(v.z))
}

/// A number as MJCF reads it back to f32 exactly (Rust's shortest round-trip form).
fn num(x: f32) -> String {
    let x = if x == 0.0 { 0.0 } else { x };
    format!("{x}")
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
