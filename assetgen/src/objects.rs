//! The task library's objects: reference meshes (true shapes) in the object frame, with colours.
//!
//! Each shape is modelled in a natural frame (base on z = 0 or centred) and then moved so the
//! object frame's origin is the centre of its axis-aligned bounding box, z up, metres.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use crate::mesh::{
    TriMesh, Vec3, extend_profile, fmt6, lerp_steps, loft, revolve, scale, subdivided_box, tube,
};

pub const SEGMENTS: usize = 48;

/// Door and body of the microwave, each in its URDF link frame.
pub struct Articulation {
    /// Body link frame = centre of the body's bounding box.
    pub body: TriMesh,
    /// Door link frame = on the hinge axis (see `microwave`).
    pub door: TriMesh,
    /// Where the door link frame sits in the body frame with the joint at 0.
    pub body_from_door: Vec3,
    /// Where the body frame sits in the object frame (reference mesh frame).
    pub object_from_body: Vec3,
}

pub struct ObjectAsset {
    pub name: &'static str,
    pub colour: [f64; 3],
    /// Yaw of the stand-in generated mesh, distinct per object.
    pub generated_yaw_deg: f64,
    pub reference: TriMesh,
    /// Lines for the OBJ header describing the shape and its numbers.
    pub description: Vec<String>,
    pub articulation: Option<Articulation>,
}

pub fn all_objects() -> Vec<ObjectAsset> {
    vec![
        book(),
        can(),
        bowl(),
        tea_bottle(),
        bottle(),
        tumbler(),
        microwave(),
    ]
}

/// Moves a mesh so its bounding-box centre is the origin; returns the mesh and the offset that
/// was added (object_from_natural translation).
fn centred(mesh: TriMesh) -> (TriMesh, Vec3) {
    let offset = scale(mesh.bbox_center(), -1.0);
    (mesh.translated(offset), offset)
}

fn book() -> ObjectAsset {
    let half = [0.11, 0.08, 0.0175];
    let mesh = subdivided_box(scale(half, -1.0), half, 0.01);
    ObjectAsset {
        name: "book",
        colour: [0.45, 0.07, 0.08],
        generated_yaw_deg: 25.0,
        reference: mesh,
        description: vec![
            "book: closed box 0.22 x 0.16 x 0.035 m (x, y, z), faces on a ~1 cm grid".into(),
        ],
        articulation: None,
    }
}

/// Radial steps from the axis out to `radius` at height z (a flat cap split into rings).
fn cap_rings(radius: f64, z: f64, rings: usize) -> Vec<[f64; 2]> {
    lerp_steps([0.0, z], [radius, z], rings)
}

fn can() -> ObjectAsset {
    let (r, h) = (0.033, 0.122);
    let mut profile = cap_rings(r, 0.0, 4);
    extend_profile(&mut profile, lerp_steps([r, 0.0], [r, h], 12));
    let mut top = cap_rings(r, h, 4);
    top.reverse();
    extend_profile(&mut profile, top);
    let (mesh, _) = centred(revolve(&profile, SEGMENTS));
    ObjectAsset {
        name: "can",
        colour: [0.80, 0.08, 0.06],
        generated_yaw_deg: 35.0,
        reference: mesh,
        description: vec![
            "can: closed cylinder r = 0.033 m, h = 0.122 m, axis z, 48 segments, caps split into 4 rings".into(),
        ],
        articulation: None,
    }
}

fn bowl() -> ObjectAsset {
    let (r_base, r_rim, height, wall, floor): (f64, f64, f64, f64, f64) =
        (0.045, 0.08, 0.06, 0.006, 0.006);
    let slope = (r_rim - r_base) / height;
    // Horizontal offset that gives a wall 6 mm thick perpendicular to the slanted surface.
    let inset = wall * (1.0 + slope * slope).sqrt();
    let r_floor = r_base + slope * floor - inset;
    let mut profile = cap_rings(r_base, 0.0, 4);
    extend_profile(&mut profile, lerp_steps([r_base, 0.0], [r_rim, height], 6));
    extend_profile(&mut profile, vec![[r_rim - inset, height]]);
    extend_profile(
        &mut profile,
        lerp_steps([r_rim - inset, height], [r_floor, floor], 6),
    );
    let mut inner_floor = cap_rings(r_floor, floor, 4);
    inner_floor.reverse();
    extend_profile(&mut profile, inner_floor);
    let (mesh, _) = centred(revolve(&profile, SEGMENTS));
    ObjectAsset {
        name: "bowl",
        colour: [0.82, 0.88, 0.98],
        generated_yaw_deg: 45.0,
        reference: mesh,
        description: vec![
            "bowl: revolved closed profile, 48 segments: outer wall r = 0.045 m at z = 0 to r = 0.08 m at the rim z = 0.06 m,".into(),
            format!("wall 0.006 m thick (perpendicular; horizontal inset {inset:.5} m), flat base 0.006 m thick (inner floor r = {r_floor:.5} m)"),
        ],
        articulation: None,
    }
}

/// Distance from the centre to the boundary of a rounded square (half size `half`, corner
/// radius `corner`) along the direction at `angle`.
fn rounded_square_radius(angle: f64, half: f64, corner: f64) -> f64 {
    let (c, s) = (angle.cos().abs(), angle.sin().abs());
    let inner = half - corner;
    if c > 1e-12 && half * s / c <= inner {
        return half / c;
    }
    if s > 1e-12 && half * c / s <= inner {
        return half / s;
    }
    let along = inner * (c + s);
    along + (along * along - 2.0 * inner * inner + corner * corner).sqrt()
}

fn tea_bottle() -> ObjectAsset {
    let (half, corner, body_h, neck_r, neck_h, total_h) = (0.0325, 0.012, 0.16, 0.015, 0.03, 0.20);
    let shoulder_top = total_h - neck_h;
    let ring = |z: f64, radius_at: &dyn Fn(f64) -> f64| -> Vec<Vec3> {
        (0..SEGMENTS)
            .map(|j| {
                let a = TAU * j as f64 / SEGMENTS as f64;
                let r = radius_at(a);
                [r * a.cos(), r * a.sin(), z]
            })
            .collect()
    };
    let square = |a: f64| rounded_square_radius(a, half, corner);
    let mut rings = Vec::new();
    for k in 0..=4 {
        let t = k as f64 / 4.0;
        rings.push(ring(0.0, &|a| t * square(a)));
    }
    for k in 1..=16 {
        rings.push(ring(body_h * k as f64 / 16.0, &square));
    }
    for k in 1..=4 {
        let t = k as f64 / 4.0;
        let blend = (t * FRAC_PI_2).sin();
        let z = body_h + (shoulder_top - body_h) * t;
        rings.push(ring(z, &|a| square(a) + (neck_r - square(a)) * blend));
    }
    for k in 1..=3 {
        rings.push(ring(shoulder_top + neck_h * k as f64 / 3.0, &|_| neck_r));
    }
    for k in (0..3).rev() {
        let t = k as f64 / 3.0;
        rings.push(ring(total_h, &|_| t * neck_r));
    }
    let (mesh, _) = centred(loft(&rings));
    ObjectAsset {
        name: "tea_bottle",
        colour: [0.16, 0.55, 0.22],
        generated_yaw_deg: 55.0,
        reference: mesh,
        description: vec![
            "tea_bottle: rounded-square body 0.065 x 0.065 m (corner radius 0.012 m), 0.16 m tall; shoulder 0.16..0.17 m".into(),
            "tapering to a cylindrical neck r = 0.015 m, 0.03 m tall; total height 0.20 m; closed; 48 points per ring".into(),
        ],
        articulation: None,
    }
}

fn bottle() -> ObjectAsset {
    let (r_body, body_h, r_neck, shoulder_h, total_h) = (0.035, 0.16, 0.013, 0.20, 0.24);
    let mut profile = cap_rings(r_body, 0.0, 4);
    extend_profile(
        &mut profile,
        lerp_steps([r_body, 0.0], [r_body, body_h], 16),
    );
    let shoulder: Vec<[f64; 2]> = (1..=8)
        .map(|k| {
            let t = k as f64 / 8.0;
            let r = r_neck + (r_body - r_neck) * 0.5 * (1.0 + (PI * t).cos());
            [r, body_h + (shoulder_h - body_h) * t]
        })
        .collect();
    extend_profile(&mut profile, shoulder);
    extend_profile(
        &mut profile,
        lerp_steps([r_neck, shoulder_h], [r_neck, total_h], 4),
    );
    let mut top = cap_rings(r_neck, total_h, 2);
    top.reverse();
    extend_profile(&mut profile, top);
    let (mesh, _) = centred(revolve(&profile, SEGMENTS));
    ObjectAsset {
        name: "bottle",
        colour: [0.42, 0.25, 0.10],
        generated_yaw_deg: 65.0,
        reference: mesh,
        description: vec![
            "bottle: revolved, closed: body r = 0.035 m up to z = 0.16 m, cosine shoulder to z = 0.20 m,".into(),
            "neck r = 0.013 m up to the total height 0.24 m; 48 segments".into(),
        ],
        articulation: None,
    }
}

fn tumbler() -> ObjectAsset {
    let (r_base, r_rim, height, wall, floor) = (0.036, 0.042, 0.13, 0.005, 0.008);
    let outer = |z: f64| r_base + (r_rim - r_base) * z / height;
    let mut profile = cap_rings(r_base, 0.0, 4);
    extend_profile(&mut profile, lerp_steps([r_base, 0.0], [r_rim, height], 13));
    extend_profile(
        &mut profile,
        lerp_steps([r_rim - wall, height], [outer(floor) - wall, floor], 12),
    );
    let mut inner_floor = cap_rings(outer(floor) - wall, floor, 4);
    inner_floor.reverse();
    extend_profile(&mut profile, inner_floor);
    let cup = revolve(&profile, SEGMENTS);

    // Handle: half ring of radius 0.035 m in the y–z plane centred at (0, 0.042, 0.065), with
    // short straight ends running into the wall to y = 0.036 (inside the 5 mm wall).
    let (ring_r, center_y, center_z, tube_r) = (0.035, 0.042, 0.065, 0.007);
    let mut path = vec![[0.0, 0.036, center_z + ring_r]];
    for k in 0..=16 {
        let a = PI * k as f64 / 16.0;
        path.push([
            0.0,
            center_y + ring_r * a.sin(),
            center_z + ring_r * a.cos(),
        ]);
    }
    path.push([0.0, 0.036, center_z - ring_r]);
    let handle = tube(&path, tube_r, [1.0, 0.0, 0.0], 12);
    let (mesh, offset) = centred(TriMesh::merge(&[cup, handle]));
    ObjectAsset {
        name: "tumbler",
        colour: [0.58, 0.58, 0.60],
        generated_yaw_deg: 30.0,
        reference: mesh,
        description: vec![
            "tumbler: two closed shells. Cup: revolved, r = 0.036 m at the base to 0.042 m at the rim, height 0.13 m,".into(),
            "wall 0.005 m, base 0.008 m thick. Handle on +y: tube r = 0.007 m swept along a half ring of radius 0.035 m".into(),
            "centred at (0, 0.042, 0.065) in cup coordinates (cup axis = z, base at z = 0), ends embedded in the wall to y = 0.036.".into(),
            format!(
                "Object frame = bbox centre: cup coordinates + ({}, {}, {})",
                fmt6(offset[0]),
                fmt6(offset[1]),
                fmt6(offset[2])
            ),
        ],
        articulation: None,
    }
}

/// Microwave numbers (metres), body frame = centre of the body's bounding box, door on −x:
/// body 0.45 (x) × 0.32 (y) × 0.28 (z), walls 0.02; cavity x ∈ [−0.225, 0.205],
/// y ∈ [−0.14, 0.08], z ∈ [−0.12, 0.12] (0.43 deep, open on −x); control panel a solid block
/// y ∈ [0.08, 0.16]. Door slab 0.02 × 0.24 × 0.26 in front of the opening and the −y wall
/// (y ∈ [−0.16, 0.08], z ∈ [−0.13, 0.13], x ∈ [−0.245, −0.225]); hinge axis along z through
/// the door's back −y edge (−0.225, −0.16, 0). Handle: bar 0.02 × 0.02 × 0.16 held 0.03 off the
/// door face by two 0.03 × 0.02 × 0.02 standoffs, centred 0.03 from the door's +y edge.
fn microwave() -> ObjectAsset {
    let cell = 0.04;
    let b = |lo: Vec3, hi: Vec3| subdivided_box(lo, hi, cell);
    let body = TriMesh::merge(&[
        b([-0.225, -0.16, -0.14], [0.225, 0.16, -0.12]), // bottom
        b([-0.225, -0.16, 0.12], [0.225, 0.16, 0.14]),   // top
        b([0.205, -0.16, -0.12], [0.225, 0.16, 0.12]),   // back
        b([-0.225, -0.16, -0.12], [0.205, -0.14, 0.12]), // side wall −y
        b([-0.225, 0.08, -0.12], [0.205, 0.16, 0.12]),   // control panel block +y
    ]);
    // Door link frame: origin on the hinge axis, x toward +x body, y along the door's width.
    let door = TriMesh::merge(&[
        b([-0.02, 0.0, -0.13], [0.0, 0.24, 0.13]),     // slab
        b([-0.05, 0.20, 0.06], [-0.02, 0.22, 0.08]),   // upper standoff
        b([-0.05, 0.20, -0.08], [-0.02, 0.22, -0.06]), // lower standoff
        b([-0.07, 0.20, -0.08], [-0.05, 0.22, 0.08]),  // handle bar
    ]);
    let body_from_door = [-0.225, -0.16, 0.0];
    let closed = TriMesh::merge(&[body.clone(), door.translated(body_from_door)]);
    let object_from_body = scale(closed.bbox_center(), -1.0);
    let reference = closed.translated(object_from_body);
    ObjectAsset {
        name: "microwave",
        colour: [0.92, 0.92, 0.90],
        generated_yaw_deg: 40.0,
        reference,
        description: vec![
            "microwave, door closed: body 0.45 x 0.32 x 0.28 m box shell, walls 0.02 m, cavity x [-0.225, 0.205] y [-0.14, 0.08]".into(),
            "z [-0.12, 0.12] in the body frame (bbox centre of the body), open on -x; control panel block y [0.08, 0.16];".into(),
            "door slab 0.02 x 0.24 x 0.26 m at x [-0.245, -0.225], y [-0.16, 0.08], z [-0.13, 0.13]; handle bar 0.02 x 0.02 x 0.16 m".into(),
            "0.03 m off the door face on two standoffs, centred 0.03 m from the door's +y edge. Union of closed boxes.".into(),
            format!(
                "Object frame = bbox centre of body + door: body frame + ({}, {}, {})",
                fmt6(object_from_body[0]),
                fmt6(object_from_body[1]),
                fmt6(object_from_body[2])
            ),
        ],
        articulation: Some(Articulation {
            body,
            door,
            body_from_door,
            object_from_body,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{edge_defects, sub};

    fn assert_close(a: Vec3, b: Vec3, tolerance: f64, what: &str) {
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() < tolerance, "{what}: {a:?} vs {b:?}");
        }
    }

    #[test]
    fn every_reference_mesh_is_watertight_outward_and_sized() {
        let expected_size = [
            ("book", [0.22, 0.16, 0.035]),
            ("can", [0.066, 0.066, 0.122]),
            ("bowl", [0.16, 0.16, 0.06]),
            ("tea_bottle", [0.065, 0.065, 0.20]),
            ("bottle", [0.07, 0.07, 0.24]),
            ("tumbler", [0.084, 0.126, 0.13]),
            ("microwave", [0.52, 0.32, 0.28]),
        ];
        for object in all_objects() {
            let mesh = &object.reference;
            assert_eq!(
                edge_defects(mesh),
                (0, 0),
                "{} is not watertight",
                object.name
            );
            assert!(mesh.signed_volume() > 0.0, "{} is inside out", object.name);
            let (lo, hi) = mesh.bbox();
            assert_close(
                crate::mesh::scale(crate::mesh::add(lo, hi), 0.5),
                [0.0; 3],
                1e-9,
                object.name,
            );
            let size = expected_size
                .iter()
                .find(|(name, _)| *name == object.name)
                .map(|(_, size)| *size)
                .unwrap_or([0.0; 3]);
            // Polygonised circles are a hair inside the true radius off the sampled angles.
            assert_close(sub(hi, lo), size, 2e-3, object.name);
            assert!(
                mesh.triangles.len() < 5000,
                "{} has too many triangles",
                object.name
            );
        }
    }

    #[test]
    fn microwave_parts_are_watertight() {
        let microwave = microwave();
        let parts = microwave.articulation.as_ref().map(|a| (&a.body, &a.door));
        let Some((body, door)) = parts else {
            panic!("microwave has no articulation");
        };
        for part in [body, door] {
            assert_eq!(edge_defects(part), (0, 0));
            assert!(part.signed_volume() > 0.0);
        }
    }
}
