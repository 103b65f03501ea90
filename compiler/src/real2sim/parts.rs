//! Articulated real2sim: a fitted object mesh cut into its links by the given segmentation.
//!
//! As in the paper (and RialTo, Gen2Sim) the articulation's parameters and the segmentation are
//! given; the geometry is the fitted mesh's. Each triangle of the fitted mesh, in the world at the
//! view's configuration, goes to the link whose region (a box in the root link's frame) holds its
//! centroid, and to the root link when no region does. A moving link's part is clipped to its
//! region (vertices clamped into the box): the region bounds the link, so a generated door whose
//! unseen bottom reaches into the table does not grind on it. Each part is written in its link's
//! frame (from the URDF's joint origins, the root placed at `world_from_base`).
//!
//! The cut leaves the parts open where they were joined. The stage decomposes each part into
//! convex hulls, which close it: the links collide with those, so no cap is needed.

use nalgebra::{Point3, Vector3};

use crate::inputs::mesh::TriMesh;
use crate::math::quaternion_from_wxyz;
use crate::plan::{LinkRegion, Pose};

/// A part farther than this from its joint's axis has been cut from the wrong place.
pub const MAX_JOINT_DISTANCE_M: f64 = 0.05;

/// Why a segmentation cannot cut a mesh.
#[derive(Debug, Clone, PartialEq)]
pub enum PartProblem {
    /// Region `index` holds no triangle.
    Empty { index: usize },
    /// Region `index` shares triangles with region `other`.
    Overlap {
        index: usize,
        other: usize,
        triangles: usize,
    },
    /// Region `index`'s part lies `distance` metres from its joint's axis at the nearest.
    MissesJoint { index: usize, distance: f64 },
}

/// A link's part of the mesh, in the link's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkPart {
    pub link: String,
    pub mesh: TriMesh,
}

/// Cuts `mesh_in_world` into the root's part (first) and one part per region.
pub fn split_links(
    mesh_in_world: &TriMesh,
    world_from_base: &Pose,
    root: &str,
    regions: &[LinkRegion],
) -> Result<Vec<LinkPart>, Vec<PartProblem>> {
    let base_rotation = quaternion_from_wxyz(world_from_base.quat_wxyz);
    let base_translation = Vector3::from(world_from_base.position);
    let in_root: Vec<Vector3<f64>> = mesh_in_world
        .vertices
        .iter()
        .map(|v| base_rotation.inverse() * (Vector3::from(*v) - base_translation))
        .collect();
    let inside = |region: &LinkRegion, p: &Vector3<f64>| {
        (0..3).all(|i| (p[i] - region.center[i]).abs() <= region.half_extents[i])
    };
    // Which part each triangle goes to: 0 the root, i + 1 region i.
    let mut owner = vec![0usize; mesh_in_world.triangles.len()];
    let mut overlaps: Vec<Vec<usize>> = vec![vec![0; regions.len()]; regions.len()];
    for (t, triangle) in mesh_in_world.triangles.iter().enumerate() {
        let centroid = triangle
            .iter()
            .map(|&i| in_root[i as usize])
            .sum::<Vector3<f64>>()
            / 3.0;
        for (r, region) in regions.iter().enumerate() {
            if inside(region, &centroid) {
                if owner[t] == 0 {
                    owner[t] = r + 1;
                } else {
                    overlaps[r][owner[t] - 1] += 1;
                }
            }
        }
    }
    let mut problems = Vec::new();
    for (index, row) in overlaps.iter().enumerate() {
        if let Some((other, &triangles)) = row.iter().enumerate().find(|(_, n)| **n > 0) {
            problems.push(PartProblem::Overlap {
                index,
                other,
                triangles,
            });
        }
    }
    let mut parts = Vec::with_capacity(regions.len() + 1);
    for part in 0..=regions.len() {
        let picked: Vec<[u32; 3]> = mesh_in_world
            .triangles
            .iter()
            .zip(&owner)
            .filter(|(_, o)| **o == part)
            .map(|(t, _)| *t)
            .collect();
        if part > 0 && picked.is_empty() {
            problems.push(PartProblem::Empty { index: part - 1 });
            continue;
        }
        let (link, link_from_root) = match part {
            0 => (root.to_owned(), None),
            _ => {
                let region = &regions[part - 1];
                let rotation = quaternion_from_wxyz(region.root_from_link.quat_wxyz);
                let translation = Vector3::from(region.root_from_link.position);
                (region.link.clone(), Some((rotation, translation)))
            }
        };
        let clip = |p: &Vector3<f64>| match part {
            0 => *p,
            _ => {
                let region = &regions[part - 1];
                Vector3::from_fn(|i, _| {
                    p[i].clamp(
                        region.center[i] - region.half_extents[i],
                        region.center[i] + region.half_extents[i],
                    )
                })
            }
        };
        let mesh = compact(&in_root, &picked, |p| {
            let p = clip(p);
            match &link_from_root {
                None => p,
                Some((rotation, translation)) => rotation.inverse() * (p - translation),
            }
        });
        if part > 0 {
            let region = &regions[part - 1];
            let distance = distance_to_axis(&in_root, &picked, region);
            if distance > MAX_JOINT_DISTANCE_M {
                problems.push(PartProblem::MissesJoint {
                    index: part - 1,
                    distance,
                });
            }
        }
        parts.push(LinkPart { link, mesh });
    }
    if problems.is_empty() {
        Ok(parts)
    } else {
        Err(problems)
    }
}

/// The triangles `picked` over the vertices they use, renumbered, each vertex mapped by `to`.
fn compact(
    vertices: &[Vector3<f64>],
    picked: &[[u32; 3]],
    to: impl Fn(&Vector3<f64>) -> Vector3<f64>,
) -> TriMesh {
    let mut index = vec![u32::MAX; vertices.len()];
    let mut mesh = TriMesh {
        vertices: Vec::new(),
        triangles: Vec::with_capacity(picked.len()),
    };
    for triangle in picked {
        let renumbered = triangle.map(|i| {
            let slot = &mut index[i as usize];
            if *slot == u32::MAX {
                *slot = mesh.vertices.len() as u32;
                let p = to(&vertices[i as usize]);
                mesh.vertices.push([p.x, p.y, p.z]);
            }
            *slot
        });
        mesh.triangles.push(renumbered);
    }
    mesh
}

/// The nearest any vertex of the part comes to its joint's axis (root frame).
fn distance_to_axis(vertices: &[Vector3<f64>], picked: &[[u32; 3]], region: &LinkRegion) -> f64 {
    let origin = Point3::from(region.joint_origin);
    let axis = Vector3::from(region.joint_axis);
    let axis = if axis.norm() > 1e-12 {
        axis.normalize()
    } else {
        Vector3::x()
    };
    picked
        .iter()
        .flatten()
        .map(|&i| {
            let offset = vertices[i as usize] - origin.coords;
            (offset - axis * offset.dot(&axis)).norm()
        })
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two boxes side by side along x as one mesh: a "body" at x < 0 and a "door" at x > 0.1.
    fn two_boxes() -> TriMesh {
        let mut mesh = TriMesh {
            vertices: Vec::new(),
            triangles: Vec::new(),
        };
        for (x0, x1) in [(-0.4, 0.0), (0.1, 0.12)] {
            let base = mesh.vertices.len() as u32;
            for corner in 0..8 {
                mesh.vertices.push([
                    if corner & 1 == 0 { x0 } else { x1 },
                    if corner & 2 == 0 { -0.1 } else { 0.1 },
                    if corner & 4 == 0 { -0.1 } else { 0.1 },
                ]);
            }
            for [a, b, c] in [
                [0, 1, 3],
                [0, 3, 2],
                [4, 6, 7],
                [4, 7, 5],
                [0, 4, 5],
                [0, 5, 1],
                [2, 3, 7],
                [2, 7, 6],
                [0, 2, 6],
                [0, 6, 4],
                [1, 5, 7],
                [1, 7, 3],
            ] {
                mesh.triangles.push([base + a, base + b, base + c]);
            }
        }
        mesh
    }

    fn door(center: [f64; 3], half: [f64; 3], hinge: [f64; 3]) -> LinkRegion {
        LinkRegion {
            link: "door".into(),
            center,
            half_extents: half,
            root_from_link: Pose {
                position: hinge,
                quat_wxyz: [1.0, 0.0, 0.0, 0.0],
            },
            joint_origin: hinge,
            joint_axis: [0.0, 0.0, 1.0],
        }
    }

    fn at(position: [f64; 3]) -> Pose {
        Pose {
            position,
            quat_wxyz: [1.0, 0.0, 0.0, 0.0],
        }
    }

    #[test]
    fn each_triangle_goes_to_the_region_holding_it_in_the_link_frame() {
        // The object stands at (1, 2, 0.1): the regions are in its root frame, not the world's.
        let mut world = two_boxes();
        for v in &mut world.vertices {
            *v = [v[0] + 1.0, v[1] + 2.0, v[2] + 0.1];
        }
        let regions = [door([0.11, 0.0, 0.0], [0.03, 0.12, 0.12], [0.1, -0.1, 0.0])];
        let parts = split_links(&world, &at([1.0, 2.0, 0.1]), "body", &regions).unwrap();
        assert_eq!(parts.len(), 2);
        assert_eq!(
            (parts[0].link.as_str(), parts[0].mesh.triangles.len()),
            ("body", 12)
        );
        assert_eq!(
            (parts[1].link.as_str(), parts[1].mesh.triangles.len()),
            ("door", 12)
        );
        // The door's part in its frame, whose origin is on the hinge at its -y edge: x from 0
        // to 0.02.
        let xs: Vec<f64> = parts[1].mesh.vertices.iter().map(|v| v[0]).collect();
        let (lo, hi) = xs
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), x| (l.min(*x), h.max(*x)));
        assert!(lo.abs() < 1e-12 && (hi - 0.02).abs() < 1e-12, "{lo} {hi}");
        assert_eq!(parts[1].mesh.vertices.len(), 8, "only the vertices it uses");
    }

    #[test]
    fn empty_overlapping_and_joint_missing_regions_are_refused() {
        let mesh = two_boxes();
        let origin = at([0.0, 0.0, 0.0]);
        let empty = [door([0.5, 0.0, 0.0], [0.01, 0.01, 0.01], [0.1, 0.0, 0.0])];
        assert_eq!(
            split_links(&mesh, &origin, "body", &empty),
            Err(vec![PartProblem::Empty { index: 0 }])
        );
        let both = [
            door([0.11, 0.0, 0.0], [0.03, 0.12, 0.12], [0.1, 0.0, 0.0]),
            LinkRegion {
                link: "flap".into(),
                ..door([0.11, 0.0, 0.0], [0.05, 0.12, 0.12], [0.1, 0.0, 0.0])
            },
        ];
        let problems = split_links(&mesh, &origin, "body", &both).unwrap_err();
        assert!(
            problems.contains(&PartProblem::Overlap {
                index: 1,
                other: 0,
                triangles: 12
            }),
            "{problems:?}"
        );
        let far_hinge = [door([0.11, 0.0, 0.0], [0.03, 0.12, 0.12], [0.5, 0.5, 0.0])];
        match split_links(&mesh, &origin, "body", &far_hinge).unwrap_err()[..] {
            [PartProblem::MissesJoint { index: 0, distance }] => {
                assert!((distance - (0.38f64.powi(2) + 0.4f64.powi(2)).sqrt()).abs() < 1e-9)
            }
            ref other => panic!("{other:?}"),
        }
    }
}
