//! Collision geometry for the simulator: an approximate convex decomposition of a closed mesh
//! (parry's VHACD), at most a given number of hulls.
//!
//! parry's VHACD splits down to a depth that may produce up to twice the requested number of
//! parts and does not merge them back, so the cheapest pairs (least volume added by hulling them
//! together) are merged here until the cap holds.
//!
//! The file the hulls are cached in is the plan crate's ([`zerobot_plan::hulls`]): the runtime
//! reads it too.

use parry3d::math::Vector;
use parry3d::transformation::try_convex_hull;
use parry3d::transformation::vhacd::{VHACD, VHACDParameters};

use crate::inputs::mesh::TriMesh;

/// Voxels along the mesh's longest side. Measured with 16 hulls (dependencies optimised, on a
/// busy 2-core machine): the bowl reference mesh 0.26 s, the tumbler 0.21 s; parry's default 64
/// costs more and the hulls are cached anyway.
pub const VOXEL_RESOLUTION: u32 = 48;

/// Concavity (relative to the mesh's hull volume) below which a part is not split further.
pub const CONCAVITY: f64 = 0.01;

pub use zerobot_plan::hulls::{ConvexHull, HullFileError, read_hulls, write_hulls};

/// Why the decomposition could not be computed or read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DecomposeError {
    #[error("the mesh has no triangles to decompose")]
    EmptyMesh,
    #[error("max_hulls is 0; ask for at least one convex hull")]
    NoHullsAllowed,
    #[error("the mesh has a NaN or infinite vertex ({index})")]
    NonFiniteVertex { index: usize },
    #[error("the convex decomposition failed: {reason}")]
    Failed { reason: String },
}

/// Decomposes a closed mesh into at most `max_hulls` convex hulls (at least one).
pub fn convex_decomposition(
    mesh: &TriMesh,
    max_hulls: u32,
) -> Result<Vec<ConvexHull>, DecomposeError> {
    if mesh.triangles.is_empty() {
        return Err(DecomposeError::EmptyMesh);
    }
    if max_hulls == 0 {
        return Err(DecomposeError::NoHullsAllowed);
    }
    if let Some(index) = mesh
        .vertices
        .iter()
        .position(|v| !v.iter().all(|x| x.is_finite()))
    {
        return Err(DecomposeError::NonFiniteVertex { index });
    }
    let vertex_count = mesh.vertices.len();
    if let Some(bad) = mesh
        .triangles
        .iter()
        .flatten()
        .find(|&&i| i as usize >= vertex_count)
    {
        return Err(DecomposeError::Failed {
            reason: format!("a triangle refers to vertex {bad} of {vertex_count}"),
        });
    }

    let points: Vec<Vector> = mesh.vertices.iter().map(|&v| to_vector(v)).collect();
    let parameters = VHACDParameters {
        resolution: VOXEL_RESOLUTION,
        concavity: CONCAVITY as f32,
        max_convex_hulls: max_hulls,
        ..VHACDParameters::default()
    };
    // parry asserts and unwraps internally; a degenerate mesh must not take the compiler down.
    let parts = std::panic::catch_unwind(|| {
        let decomposition = VHACD::decompose(&parameters, &points, &mesh.triangles, true);
        hull_points_of_parts(&decomposition, &points, &mesh.triangles)
    })
    .map_err(|_| DecomposeError::Failed {
        reason: "parry's VHACD crashed on this mesh (is it closed?)".into(),
    })?;

    let mut hulls: Vec<Hull> = parts.iter().filter_map(|p| Hull::of_points(p)).collect();
    if hulls.is_empty() {
        // Nothing survived (a mesh thinner than a voxel): its own hull is the best stand-in.
        hulls.extend(Hull::of_points(&points));
    }
    merge_down_to(&mut hulls, max_hulls as usize);
    let hulls: Vec<Hull> = hulls.into_iter().map(with_few_vertices).collect();
    if hulls.is_empty() {
        return Err(DecomposeError::Failed {
            reason: "the mesh is flat or degenerate: it has no convex hull with volume".into(),
        });
    }
    Ok(hulls.into_iter().map(|h| h.into_convex_hull()).collect())
}

/// At most this many vertices per hull. Contact between convex polyhedra costs in proportion
/// to their vertices: the hulls of a dense 20k-triangle mesh (an image-to-3D output) had
/// 2,300–2,900 vertices in all where the 2k-triangle reference's had about 500, and training
/// iterations ran 2.5–6× slower (slide_bowl 2.2 s against 0.9 s).
pub const MAX_HULL_VERTICES: usize = 64;

/// The hull of [`MAX_HULL_VERTICES`] of its vertices picked by farthest-point sampling (from
/// the one farthest from the centroid; deterministic), so the shape keeps its extremes; the hull
/// as it was when it has few enough vertices or the smaller one is degenerate.
fn with_few_vertices(hull: Hull) -> Hull {
    if hull.vertices.len() <= MAX_HULL_VERTICES {
        return hull;
    }
    let n = hull.vertices.len() as f32;
    let centroid = hull.vertices.iter().fold(Vector::ZERO, |c, v| c + *v / n);
    let distance_to = |a: Vector, b: Vector| (a - b).length_squared();
    let first = (0..hull.vertices.len())
        .max_by(|&a, &b| {
            distance_to(hull.vertices[a], centroid)
                .total_cmp(&distance_to(hull.vertices[b], centroid))
        })
        .unwrap_or(0);
    let mut nearest: Vec<f32> = hull
        .vertices
        .iter()
        .map(|v| distance_to(*v, hull.vertices[first]))
        .collect();
    let mut picked = vec![hull.vertices[first]];
    while picked.len() < MAX_HULL_VERTICES {
        let next = (0..nearest.len())
            .max_by(|&a, &b| nearest[a].total_cmp(&nearest[b]))
            .unwrap_or(0);
        let point = hull.vertices[next];
        picked.push(point);
        for (d, v) in nearest.iter_mut().zip(&hull.vertices) {
            *d = d.min(distance_to(*v, point));
        }
    }
    Hull::of_points(&picked).unwrap_or(hull)
}

fn to_vector(v: [f64; 3]) -> Vector {
    Vector::new(v[0] as f32, v[1] as f32, v[2] as f32)
}

/// The points whose hull is each part: the mesh's own surface clipped to the part's voxels
/// (tight, no voxel fattening), or the voxel corners when a part touches no surface.
fn hull_points_of_parts(
    decomposition: &VHACD,
    points: &[Vector],
    triangles: &[[u32; 3]],
) -> Vec<Vec<Vector>> {
    decomposition
        .voxel_parts()
        .iter()
        .map(|part| {
            let exact =
                std::panic::catch_unwind(|| part.compute_exact_convex_hull(points, triangles));
            match exact {
                Ok((vertices, _)) if vertices.len() >= 4 => vertices,
                _ => std::panic::catch_unwind(|| part.compute_convex_hull(1).0).unwrap_or_default(),
            }
        })
        .collect()
}

/// A hull under construction, kept in f32 as parry computes it.
struct Hull {
    vertices: Vec<Vector>,
    triangles: Vec<[u32; 3]>,
    volume: f64,
}

impl Hull {
    /// `None` for fewer than four points or a flat set.
    fn of_points(points: &[Vector]) -> Option<Hull> {
        if points.len() < 4 {
            return None;
        }
        let (vertices, triangles) = std::panic::catch_unwind(|| try_convex_hull(points))
            .ok()?
            .ok()?;
        let volume = signed_volume(&vertices, &triangles);
        (volume > 0.0 && !triangles.is_empty()).then_some(Hull {
            vertices,
            triangles,
            volume,
        })
    }

    fn into_convex_hull(self) -> ConvexHull {
        ConvexHull {
            vertices: self
                .vertices
                .iter()
                .map(|v| [v.x as f64, v.y as f64, v.z as f64])
                .collect(),
            triangles: self.triangles,
        }
    }
}

fn signed_volume(vertices: &[Vector], triangles: &[[u32; 3]]) -> f64 {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| {
                let v = vertices[i as usize];
                nalgebra::Vector3::new(v.x as f64, v.y as f64, v.z as f64)
            });
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum()
}

/// Greedily merges the pair whose joint hull adds the least volume until `max` remain.
fn merge_down_to(hulls: &mut Vec<Hull>, max: usize) {
    while hulls.len() > max {
        let mut best: Option<(f64, usize, usize, Hull)> = None;
        for i in 0..hulls.len() {
            for j in i + 1..hulls.len() {
                let mut points = hulls[i].vertices.clone();
                points.extend_from_slice(&hulls[j].vertices);
                let Some(joint) = Hull::of_points(&points) else {
                    continue;
                };
                let added = joint.volume - hulls[i].volume - hulls[j].volume;
                if best.as_ref().is_none_or(|b| added < b.0) {
                    best = Some((added, i, j, joint));
                }
            }
        }
        let Some((_, i, j, joint)) = best else {
            // No pair can be hulled together: drop the smallest rather than exceed the cap.
            if let Some(smallest) =
                (0..hulls.len()).min_by(|&a, &b| hulls[a].volume.total_cmp(&hulls[b].volume))
            {
                hulls.remove(smallest);
            }
            continue;
        };
        hulls.remove(j);
        hulls[i] = joint;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;
    use std::path::Path;

    #[test]
    fn a_dense_hull_keeps_few_vertices_and_nearly_all_its_volume() {
        // 600 points on a sphere of radius 5 cm (a Fibonacci lattice): a 600-vertex hull.
        let count = 600;
        let points: Vec<Vector> = (0..count)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f32 + 0.5) / count as f32;
                let r = (1.0 - z * z).sqrt();
                let angle = i as f32 * 2.399_963;
                Vector::new(r * angle.cos(), r * angle.sin(), z) * 0.05
            })
            .collect();
        let dense = Hull::of_points(&points).expect("a hull");
        assert!(dense.vertices.len() > 500, "{}", dense.vertices.len());
        let volume = dense.volume;
        let small = with_few_vertices(dense);
        assert!(
            small.vertices.len() <= MAX_HULL_VERTICES,
            "{}",
            small.vertices.len()
        );
        assert!(small.volume > 0.85 * volume, "{} of {volume}", small.volume);
        assert!(small.volume <= volume * 1.000_1);
    }

    /// A closed axis-aligned box, outward-wound.
    fn box_mesh(lo: [f64; 3], hi: [f64; 3]) -> TriMesh {
        let vertices = (0..8)
            .map(|c| std::array::from_fn(|k| if c >> k & 1 == 1 { hi[k] } else { lo[k] }))
            .collect();
        let triangles = vec![
            [0, 2, 1],
            [1, 2, 3],
            [4, 5, 6],
            [5, 7, 6],
            [0, 1, 4],
            [1, 5, 4],
            [2, 6, 3],
            [3, 6, 7],
            [0, 4, 2],
            [2, 4, 6],
            [1, 3, 5],
            [3, 7, 5],
        ];
        TriMesh {
            vertices,
            triangles,
        }
    }

    /// An L in the x–z plane, extruded along y: a 10 × 10 cm foot (4 cm high) with a 4 × 10 cm
    /// upright (10 cm high) at its −x end. The notch is the empty corner above the foot at +x.
    fn l_mesh() -> TriMesh {
        let outline = [
            [0.0, 0.0],
            [0.10, 0.0],
            [0.10, 0.04],
            [0.04, 0.04],
            [0.04, 0.14],
            [0.0, 0.14],
        ];
        let (y0, y1) = (0.0, 0.10);
        let mut vertices = Vec::new();
        for &[x, z] in &outline {
            vertices.push([x, y0, z]);
            vertices.push([x, y1, z]);
        }
        let n = outline.len() as u32;
        let mut triangles = Vec::new();
        for i in 0..n {
            let j = (i + 1) % n;
            let (a0, a1, b0, b1) = (2 * i, 2 * i + 1, 2 * j, 2 * j + 1);
            // The outline runs counter-clockwise seen from −y, so (a0, b1, b0) faces outward.
            triangles.push([a0, b1, b0]);
            triangles.push([a0, a1, b1]);
        }
        // Caps as fans from the L's inner corner (vertex 3, which sees the whole outline).
        for i in [4u32, 5, 0, 1] {
            let j = (i + 1) % n;
            triangles.push([2 * 3, 2 * i, 2 * j]);
            triangles.push([2 * 3 + 1, 2 * j + 1, 2 * i + 1]);
        }
        TriMesh {
            vertices,
            triangles,
        }
    }

    fn union_bbox(hulls: &[ConvexHull]) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for v in hulls.iter().flat_map(|h| &h.vertices) {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        (lo, hi)
    }

    fn hull_contains(hull: &ConvexHull, p: [f64; 3]) -> bool {
        hull.triangles.iter().all(|t| {
            let [a, b, c] = t.map(|i| hull.vertices[i as usize]);
            let u: [f64; 3] = std::array::from_fn(|k| b[k] - a[k]);
            let v: [f64; 3] = std::array::from_fn(|k| c[k] - a[k]);
            let n = [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ];
            (0..3).map(|k| n[k] * (p[k] - a[k])).sum::<f64>() <= 0.0
        })
    }

    fn mesh_volume(mesh: &TriMesh) -> f64 {
        let vertices: Vec<Vector> = mesh.vertices.iter().map(|&v| to_vector(v)).collect();
        signed_volume(&vertices, &mesh.triangles)
    }

    #[test]
    fn test_meshes_are_outward() {
        assert!((mesh_volume(&box_mesh([0.0; 3], [0.1, 0.06, 0.04])) - 2.4e-4).abs() < 1e-8);
        assert!((mesh_volume(&l_mesh()) - (0.1 * 0.04 + 0.04 * 0.10) * 0.10).abs() < 1e-8);
    }

    #[test]
    fn a_box_decomposes_into_hulls_spanning_the_box() {
        let (lo, hi) = ([-0.05, -0.03, 0.0], [0.05, 0.03, 0.04]);
        let hulls = convex_decomposition(&box_mesh(lo, hi), 8).unwrap();
        assert!(!hulls.is_empty() && hulls.len() <= 8);
        let (hull_lo, hull_hi) = union_bbox(&hulls);
        for k in 0..3 {
            assert!((hull_lo[k] - lo[k]).abs() < 0.002, "{hull_lo:?}");
            assert!((hull_hi[k] - hi[k]).abs() < 0.002, "{hull_hi:?}");
        }
    }

    #[test]
    fn an_l_shape_needs_two_hulls_and_leaves_the_notch_empty() {
        let hulls = convex_decomposition(&l_mesh(), 8).unwrap();
        assert!(hulls.len() >= 2, "{} hulls", hulls.len());
        let notch_centre = [0.07, 0.05, 0.09];
        for (i, hull) in hulls.iter().enumerate() {
            assert!(
                !hull_contains(hull, notch_centre),
                "hull {i} fills the notch"
            );
        }
    }

    #[test]
    fn the_hull_count_never_exceeds_the_cap() {
        for cap in [1, 2, 3, 5] {
            let hulls = convex_decomposition(&l_mesh(), cap).unwrap();
            assert!(
                !hulls.is_empty() && hulls.len() <= cap as usize,
                "cap {cap}: {}",
                hulls.len()
            );
        }
    }

    #[test]
    fn no_triangles_or_no_hulls_allowed_are_errors() {
        assert_eq!(
            convex_decomposition(&TriMesh::default(), 4),
            Err(DecomposeError::EmptyMesh)
        );
        assert_eq!(
            convex_decomposition(&l_mesh(), 0),
            Err(DecomposeError::NoHullsAllowed)
        );
    }

    #[test]
    fn hulls_round_trip_through_the_file_exactly() {
        let hulls = convex_decomposition(&l_mesh(), 4).unwrap();
        let folder = tempfile::tempdir().unwrap();
        let path = folder.path().join("hulls.txt");
        write_hulls(&path, &hulls).unwrap();
        assert_eq!(read_hulls(&path).unwrap(), hulls);
        let first = fs::read(&path).unwrap();
        write_hulls(&path, &hulls).unwrap();
        assert_eq!(fs::read(&path).unwrap(), first);
        // Awkward decimals survive too.
        let awkward = vec![ConvexHull {
            vertices: vec![[0.1, 1.0 / 3.0, -2e-310], [f64::MAX, -0.0, 1e-9]],
            triangles: vec![[0, 1, 1]],
        }];
        write_hulls(&path, &awkward).unwrap();
        assert_eq!(read_hulls(&path).unwrap(), awkward);
    }

    #[test]
    #[ignore = "timing; run with --release -- --ignored --nocapture"]
    fn time_reference_meshes() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tasks/assets/objects");
        for name in ["bowl", "tumbler"] {
            let mesh =
                crate::inputs::mesh::load_mesh(&root.join(name).join("reference.obj")).unwrap();
            let start = std::time::Instant::now();
            let hulls = convex_decomposition(&mesh, 16).unwrap();
            println!(
                "{name}: {} triangles -> {} hulls in {:?}",
                mesh.triangles.len(),
                hulls.len(),
                start.elapsed()
            );
        }
    }
}
