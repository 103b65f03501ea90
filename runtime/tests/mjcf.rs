//! The MJCF export says what the rapier world is (bodies, masses, frictions, joints, drives, the
//! solver), and the scripted push that `zerobot bench mujoco` hands to MuJoCo is recorded step
//! by step.

mod common;

use std::collections::BTreeMap;

use quick_xml::Reader;
use quick_xml::events::Event;
use zerobot_runtime::bench::{PushRecording, PushStyle, bench_push};
use zerobot_runtime::env::EnvContext;
use zerobot_runtime::gripper::{FINGER_DAMPING, FINGER_STIFFNESS};
use zerobot_runtime::mjcf::scene_mjcf;

/// An element of the MJCF: its tag, attributes, and the name of the body it lies in.
#[derive(Debug)]
struct Element {
    tag: String,
    attrs: BTreeMap<String, String>,
    body: Option<String>,
}

fn elements(xml: &str) -> Vec<Element> {
    let mut reader = Reader::from_str(xml);
    let mut bodies: Vec<String> = Vec::new();
    let mut out = Vec::new();
    loop {
        let event = reader.read_event().expect("well-formed XML");
        let (start, empty) = match &event {
            Event::Start(e) => (Some(e.clone()), false),
            Event::Empty(e) => (Some(e.clone()), true),
            Event::End(e) => {
                if e.name().as_ref() == b"body" {
                    bodies.pop();
                }
                (None, false)
            }
            Event::Eof => break,
            _ => (None, false),
        };
        let Some(e) = start else { continue };
        let tag = String::from_utf8_lossy(e.name().as_ref()).into_owned();
        let attrs: BTreeMap<String, String> = e
            .attributes()
            .map(|a| {
                let a = a.expect("attribute");
                (
                    String::from_utf8_lossy(a.key.as_ref()).into_owned(),
                    a.unescape_value().expect("value").into_owned(),
                )
            })
            .collect();
        let body = bodies.last().cloned();
        if tag == "body" && !empty {
            bodies.push(attrs.get("name").cloned().unwrap_or_default());
        }
        out.push(Element { tag, attrs, body });
    }
    out
}

/// The numbers of an attribute as the exporter wrote them: f32 values in their shortest form.
fn floats(text: &str) -> Vec<f32> {
    text.split_whitespace()
        .map(|x| x.parse().expect("a number"))
        .collect()
}

fn numbers(text: &str) -> Vec<f64> {
    text.split_whitespace()
        .map(|x| x.parse().expect("a number"))
        .collect()
}

#[test]
fn the_mjcf_scene_has_the_worlds_pieces_masses_frictions_joints_and_drives() {
    let config = common::slide_bowl();
    let context = EnvContext::new(&config).expect("scene");
    let scene = &context.scene;
    let (xml, notes) = scene_mjcf(scene, "slide_bowl (zerobot)").expect("exported");
    assert!(notes.is_empty(), "{notes:?}");
    let all = elements(&xml);
    let find = |tag: &'static str| all.iter().filter(move |e| e.tag == tag);

    let option = find("option").next().expect("<option>");
    let timestep = numbers(&option.attrs["timestep"])[0];
    assert!(
        (timestep - config.sim.physics_dt).abs() < 1e-9,
        "{timestep}"
    );
    assert_eq!(
        option.attrs["iterations"],
        config.sim.solver_iterations.to_string()
    );

    // The object: one mesh geom per convex piece, the pieces' masses adding up to the plan's.
    let object = scene.object.as_ref().expect("a rigid object");
    // The scene's geoms (the unnamed one is `<default>`'s).
    let geoms: Vec<&Element> = find("geom")
        .filter(|g| g.attrs.contains_key("name"))
        .collect();
    let object_geoms: Vec<&&Element> = geoms
        .iter()
        .filter(|g| g.body.as_deref() == Some("object"))
        .collect();
    assert_eq!(object_geoms.len(), object.pieces.len());
    let mass: f64 = object_geoms
        .iter()
        .map(|g| numbers(&g.attrs["mass"])[0])
        .sum();
    assert!((mass - config.sim.object.mass).abs() < 1e-5, "{mass}");
    let meshes: BTreeMap<&str, usize> = find("mesh")
        .map(|m| {
            (
                m.attrs["name"].as_str(),
                numbers(&m.attrs["vertex"]).len() / 3,
            )
        })
        .collect();
    for (geom, (shape, _)) in object_geoms.iter().zip(&object.pieces) {
        let hull = shape.as_convex_polyhedron().expect("a convex piece");
        assert_eq!(meshes[geom.attrs["mesh"].as_str()], hull.points().len());
    }
    assert_eq!(
        find("freejoint").next().and_then(|j| j.body.clone()),
        Some("object".into())
    );

    // The gripper: a free palm welded to a mocap target, two fingers on slide joints with the
    // URDF's limits, position drives with rapier's motor gains and force cap.
    let target = find("body")
        .find(|b| b.attrs["name"] == "palm_target")
        .expect("palm target");
    assert_eq!(target.attrs["mocap"], "true");
    assert_eq!(
        find("freejoint")
            .filter_map(|j| j.body.clone())
            .collect::<Vec<_>>(),
        vec!["object".to_owned(), "palm".to_owned()]
    );
    let weld = find("weld").next().expect("the palm's weld");
    assert_eq!(
        (weld.attrs["body1"].as_str(), weld.attrs["body2"].as_str()),
        ("palm_target", "palm")
    );
    for (side, finger) in ["left", "right"].iter().zip(&scene.gripper.fingers) {
        let joint = find("joint")
            .find(|j| j.attrs["name"] == format!("{side}_finger"))
            .expect("finger joint");
        assert_eq!(joint.attrs["type"], "slide");
        assert_eq!(floats(&joint.attrs["range"]), finger.limits.to_vec());
        assert_eq!(
            joint.body.as_deref(),
            Some(format!("{side}_finger").as_str())
        );
        let drive = find("position")
            .find(|a| a.attrs["joint"] == format!("{side}_finger"))
            .expect("finger drive");
        assert_eq!(floats(&drive.attrs["kp"]), vec![FINGER_STIFFNESS]);
        assert_eq!(floats(&drive.attrs["kv"]), vec![FINGER_DAMPING]);
        let cap = scene.gripper.grip_force;
        assert_eq!(floats(&drive.attrs["forcerange"]), vec![-cap, cap]);
    }

    // Contacts: nothing collides by contype/conaffinity; every pair rapier collides is listed,
    // with rapier's averaged friction.
    assert!(
        geoms
            .iter()
            .all(|g| !g.attrs.contains_key("contype") && !g.attrs.contains_key("conaffinity"))
    );
    let default = find("geom")
        .find(|g| !g.attrs.contains_key("name"))
        .expect("the default geom");
    assert_eq!(
        (
            default.attrs["contype"].as_str(),
            default.attrs["conaffinity"].as_str()
        ),
        ("0", "0")
    );
    let friction_of: BTreeMap<String, f64> = geoms
        .iter()
        .map(|g| {
            let name = g.attrs["name"].clone();
            let mu = if name.starts_with("object_") {
                f64::from(object.friction)
            } else if let Some(i) = name.strip_prefix("background_") {
                let i: usize = i.parse().unwrap();
                f64::from(scene.background[i].friction)
            } else {
                f64::from(scene.gripper.friction)
            };
            (name, mu)
        })
        .collect();
    let pairs: Vec<&Element> = find("pair").collect();
    let (o, b) = (object.pieces.len(), scene.background.len());
    let g = geoms.len() - o - b;
    assert_eq!(pairs.len(), o * (b + g) + g * b);
    for pair in &pairs {
        let (a, c) = (&pair.attrs["geom1"], &pair.attrs["geom2"]);
        let expected = 0.5 * (friction_of[a] + friction_of[c]);
        let mu = numbers(&pair.attrs["friction"]);
        assert!((mu[0] - expected).abs() < 1e-6, "{a} {c}: {mu:?}");
        assert_eq!(
            &mu[2..],
            &[0.0, 0.0, 0.0],
            "no torsional or rolling friction"
        );
    }
}

#[test]
fn an_articulated_scene_is_refused_with_a_reason() {
    let config = common::open_microwave();
    let context = EnvContext::new(&config).expect("scene");
    let error = scene_mjcf(&context.scene, "open_microwave").unwrap_err();
    assert!(error.to_string().contains("articulated"), "{error}");
}

/// How far the palm moves at each physics step of the recorded motion, metres.
fn palm_step_lengths(recording: &PushRecording) -> Vec<f32> {
    let mut last = recording.palm_start.position;
    recording
        .motion
        .iter()
        .map(|step| {
            let p = step.palm_position;
            let moved = (0..3).map(|i| (p[i] - last[i]).powi(2)).sum::<f32>().sqrt();
            last = p;
            moved
        })
        .collect()
}

#[test]
fn the_recorded_push_has_a_palm_pose_per_physics_step_and_moves_the_object() {
    let config = common::slide_bowl();
    let steps = 12;
    let recording = bench_push(&config, 3, 1, steps, Default::default()).expect("push");
    assert!(recording.pushed);
    let substeps = config.sim.substeps.max(1) as usize;
    assert_eq!(recording.motion.len(), steps * substeps);
    // The same start in every env gives the same physics.
    assert_eq!(recording.end_spread_m, 0.0);
    // The palm moves at most one action's step per control step, spread evenly over substeps.
    let max_step = config.train.action_space.max_step_translation as f32 / substeps as f32;
    for moved in palm_step_lengths(&recording) {
        assert!(moved <= max_step * 1.01 + 1e-6, "{moved} > {max_step}");
    }
    // The push runs with the fingers commanded closed: their target stays at or past closed.
    let context = EnvContext::new(&config).expect("scene");
    let closed = context.scene.gripper.closed_value();
    assert!(
        recording
            .motion
            .iter()
            .all(|m| m.finger_target <= closed + 1e-6)
    );
    // The bowl moves towards its goal (−x).
    let (start, end) = (
        recording.object_start.position,
        recording.object_end.position,
    );
    assert!(end[0] < start[0] - 0.005, "{start:?} → {end:?}");
}

#[test]
fn the_open_finger_push_keeps_the_fingers_open_and_records_the_object_path() {
    let config = common::slide_bowl();
    let steps = 12;
    let style = PushStyle {
        step: Some(0.01),
        open_fingers: true,
    };
    let recording = bench_push(&config, 2, 1, steps, style).expect("push");
    assert!(recording.pushed);
    let context = EnvContext::new(&config).expect("scene");
    let open = context.scene.gripper.open_value();
    assert!(
        recording
            .motion
            .iter()
            .all(|m| m.finger_target >= open - 1e-6),
        "the fingers are driven open"
    );
    // One object position per control step, the last where the object ended.
    assert_eq!(recording.object_path.len(), steps);
    assert_eq!(
        recording.object_path.last().copied(),
        Some(recording.object_end.position)
    );
    // The palm stays within the plan's step per control step, spread evenly over substeps.
    let substeps = config.sim.substeps.max(1) as f32;
    for moved in palm_step_lengths(&recording) {
        assert!(moved <= 0.02 / substeps * 1.01, "{moved}");
    }
    let (start, end) = (
        recording.object_start.position,
        recording.object_end.position,
    );
    assert!(end[0] < start[0] - 0.005, "{start:?} → {end:?}");
}
