//! Points sampled uniformly by area on a mesh surface, with their face normals.

use crate::inputs::mesh::TriMesh;

use super::rng::SplitMix64;

/// A point on the surface, the unit normal of its triangle and the triangle's index.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    pub point: [f64; 3],
    pub normal: [f64; 3],
    pub triangle: u32,
}

/// `count` points uniform by area, the same for the same seed. Triangles with zero area (or an
/// out-of-range index) are never chosen; a mesh with no area gives no points.
pub fn sample_surface(mesh: &TriMesh, count: usize, seed: u64) -> Vec<SurfacePoint> {
    let faces: Vec<Face> = mesh
        .triangles
        .iter()
        .enumerate()
        .filter_map(|(index, triangle)| Face::new(mesh, index as u32, *triangle))
        .collect();
    // Cumulative areas: a uniform draw in [0, total) lands in a triangle with probability
    // proportional to its area.
    let mut cumulative = Vec::with_capacity(faces.len());
    let mut total = 0.0;
    for face in &faces {
        total += face.area;
        cumulative.push(total);
    }
    if faces.is_empty() || !(total > 0.0 && total.is_finite()) {
        return Vec::new();
    }

    let mut rng = SplitMix64::new(seed);
    (0..count)
        .map(|_| {
            let target = rng.next_f64() * total;
            let chosen = cumulative
                .partition_point(|&c| c <= target)
                .min(faces.len() - 1);
            faces[chosen].sample(rng.next_f64(), rng.next_f64())
        })
        .collect()
}

/// Directions tried per sample by [`exterior_samples`]: the normal, then rings at these angles
/// from it (radians) with this many directions each.
const EXTERIOR_RINGS: [(f64, usize); 2] = [(0.6, 6), (1.2, 8)];

/// What [`exterior_samples`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ExteriorReport {
    /// Samples whose side of the surface no ray leaves: faces inside the mesh (between merged
    /// parts, or of a sealed cavity), which no camera can see.
    pub enclosed: usize,
    /// Samples whose own side is enclosed but whose other side is open: the triangle is wound
    /// inwards; the sample's normal was turned.
    pub flipped: usize,
}

/// Keeps the samples a camera could see from somewhere outside the mesh: a sample stays when
/// one of a fixed fan of rays from it, over the hemisphere of its normal, leaves the mesh
/// without hitting it. Otherwise the other hemisphere is tried (a face wound inwards; its normal
/// is turned), and a sample closed in on both sides is dropped. A closed box's inner wall, hidden
/// behind its closed door, faces the camera by its normal and would otherwise attract the cloud
/// (the microwave's fit went to 85 % scale into the cavity). Returns the samples unchanged when
/// every one would be dropped, or when the mesh cannot be ray cast.
pub fn exterior_samples(
    mesh: &TriMesh,
    samples: Vec<SurfacePoint>,
) -> (Vec<SurfacePoint>, ExteriorReport) {
    use parry3d::math::Vector;
    use parry3d::query::{Ray, RayCast};
    let mut report = ExteriorReport::default();
    let vertices: Vec<Vector> = mesh
        .vertices
        .iter()
        .map(|v| Vector::new(v[0] as f32, v[1] as f32, v[2] as f32))
        .collect();
    let Ok(shape) = parry3d::shape::TriMesh::new(vertices, mesh.triangles.clone()) else {
        return (samples, report);
    };
    let aabb = shape.local_aabb();
    let diagonal = (aabb.maxs - aabb.mins).length();
    let offset = 1e-4 * diagonal;
    let escapes = |point: [f64; 3], normal: [f64; 3]| {
        let n = Vector::new(normal[0] as f32, normal[1] as f32, normal[2] as f32);
        let p = Vector::new(point[0] as f32, point[1] as f32, point[2] as f32) + n * offset;
        let helper = if n.x.abs() < 0.9 {
            Vector::X
        } else {
            Vector::Y
        };
        let u = n.cross(helper).normalize();
        let v = n.cross(u);
        let mut directions = vec![n];
        for (angle, count) in EXTERIOR_RINGS {
            for k in 0..count {
                let phi = std::f64::consts::TAU * k as f64 / count as f64;
                let (s, c) = (angle.sin() as f32, angle.cos() as f32);
                directions.push(n * c + (u * phi.cos() as f32 + v * phi.sin() as f32) * s);
            }
        }
        directions.iter().any(|&d| {
            shape
                .cast_local_ray(&Ray::new(p, d), f32::MAX, false)
                .is_none()
        })
    };
    let mut kept = Vec::with_capacity(samples.len());
    for sample in &samples {
        if escapes(sample.point, sample.normal) {
            kept.push(*sample);
            continue;
        }
        let turned = sample.normal.map(|x| -x);
        if escapes(sample.point, turned) {
            report.flipped += 1;
            kept.push(SurfacePoint {
                normal: turned,
                ..*sample
            });
        } else {
            report.enclosed += 1;
        }
    }
    if kept.is_empty() {
        return (samples, ExteriorReport::default());
    }
    (kept, report)
}

struct Face {
    corners: [[f64; 3]; 3],
    normal: [f64; 3],
    area: f64,
    index: u32,
}

impl Face {
    fn new(mesh: &TriMesh, index: u32, triangle: [u32; 3]) -> Option<Face> {
        let corner = |k: usize| mesh.vertices.get(triangle[k] as usize).copied();
        let corners = [corner(0)?, corner(1)?, corner(2)?];
        let [a, b, c] = corners;
        let cross = doubled_area_normal(a, b, c);
        let doubled_area = (cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]).sqrt();
        if !(doubled_area > 0.0 && doubled_area.is_finite()) {
            return None;
        }
        Some(Face {
            corners,
            normal: cross.map(|x| x / doubled_area),
            area: 0.5 * doubled_area,
            index,
        })
    }

    /// Uniform over the triangle: with s = √r1 the point (1 − s)·a + s(1 − r2)·b + s·r2·c has
    /// constant density (Osada et al. 2002).
    fn sample(&self, r1: f64, r2: f64) -> SurfacePoint {
        let s = r1.sqrt();
        let weights = [1.0 - s, s * (1.0 - r2), s * r2];
        let [a, b, c] = self.corners;
        let point =
            std::array::from_fn(|k| weights[0] * a[k] + weights[1] * b[k] + weights[2] * c[k]);
        SurfacePoint {
            point,
            normal: self.normal,
            triangle: self.index,
        }
    }
}

/// The point of triangle `[a, b, c]` nearest to `p` (Ericson, Real-Time Collision Detection
/// §5.1.5): ICP matches a cloud point to the face a sample came from, not to the sample itself,
/// so that the spacing of the samples does not bias the fit.
pub(crate) fn closest_point_on_triangle(p: [f64; 3], [a, b, c]: [[f64; 3]; 3]) -> [f64; 3] {
    let sub = |x: [f64; 3], y: [f64; 3]| [x[0] - y[0], x[1] - y[1], x[2] - y[2]];
    let dot = |x: [f64; 3], y: [f64; 3]| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
    let along = |from: [f64; 3], d: [f64; 3], t: f64| {
        [from[0] + t * d[0], from[1] + t * d[1], from[2] + t * d[2]]
    };
    let (ab, ac, ap) = (sub(b, a), sub(c, a), sub(p, a));
    let (d1, d2) = (dot(ab, ap), dot(ac, ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = sub(p, b);
    let (d3, d4) = (dot(ab, bp), dot(ac, bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return along(a, ab, d1 / (d1 - d3));
    }
    let cp = sub(p, c);
    let (d5, d6) = (dot(ab, cp), dot(ac, cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return along(a, ac, d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return along(b, sub(c, b), (d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denominator = va + vb + vc;
    if denominator == 0.0 || !denominator.is_finite() {
        return a; // a degenerate triangle: any corner is as good
    }
    let (v, w) = (vb / denominator, vc / denominator);
    let q = along(a, ab, v);
    along(q, ac, w)
}

/// (b − a) × (c − a): the face normal scaled by twice the triangle's area.
pub(crate) fn doubled_area_normal(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    [
        e1[1] * e2[2] - e1[2] * e2[1],
        e1[2] * e2[0] - e1[0] * e2[2],
        e1[0] * e2[1] - e1[1] * e2[0],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2×1 rectangle in z = 0 cut into three triangles of areas 1.0, 0.85 and 0.15.
    fn rectangle() -> TriMesh {
        TriMesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [2.0, 0.0, 0.0],
                [2.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.3, 1.0, 0.0],
            ],
            triangles: vec![[0, 1, 4], [1, 2, 4], [0, 4, 3]],
        }
    }

    #[test]
    fn samples_are_uniform_by_area_with_face_normals() {
        let samples = sample_surface(&rectangle(), 20_000, 5);
        assert_eq!(samples.len(), 20_000);
        let left = samples.iter().filter(|s| s.point[0] < 1.0).count() as f64 / 20_000.0;
        assert!((left - 0.5).abs() < 0.02, "left fraction {left}");
        for s in &samples {
            assert!((0.0..=2.0).contains(&s.point[0]) && (0.0..=1.0).contains(&s.point[1]));
            assert_eq!(s.normal, [0.0, 0.0, 1.0]);
        }
    }

    #[test]
    fn closest_point_on_triangle_covers_face_edge_and_corner() {
        let triangle = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let cases = [
            ([0.2, 0.3, 0.5], [0.2, 0.3, 0.0]),
            ([-1.0, -1.0, 0.0], [0.0, 0.0, 0.0]),
            ([0.5, -2.0, 1.0], [0.5, 0.0, 0.0]),
            ([1.0, 1.0, 0.0], [0.5, 0.5, 0.0]),
            ([3.0, -0.5, 0.0], [1.0, 0.0, 0.0]),
            ([-0.5, 0.4, 0.0], [0.0, 0.4, 0.0]),
        ];
        for (p, expected) in cases {
            let found = closest_point_on_triangle(p, triangle);
            assert!(
                (0..3).all(|k| (found[k] - expected[k]).abs() < 1e-12),
                "{p:?} → {found:?}"
            );
        }
    }

    #[test]
    fn same_seed_same_points_and_zero_area_is_skipped() {
        let mut mesh = rectangle();
        mesh.triangles.push([0, 0, 1]);
        let a = sample_surface(&mesh, 500, 9);
        assert_eq!(a, sample_surface(&mesh, 500, 9));
        assert_ne!(a, sample_surface(&mesh, 500, 10));
        assert!(a.iter().all(|s| s.triangle < 3));
        let flat = TriMesh {
            vertices: vec![[0.0; 3]; 3],
            triangles: vec![[0, 1, 2]],
        };
        assert!(sample_surface(&flat, 10, 1).is_empty());
    }
}
