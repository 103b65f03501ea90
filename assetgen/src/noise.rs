//! The "generated" mesh: a stand-in for an image-to-3D model's output, derived from the
//! reference so the true object_from_generated similarity is known exactly.

use crate::mesh::{TriMesh, add, dot, normalize, rotate_z, scale, sub};
use crate::rng::SplitMix64;

/// Peak displacement along the normal, in units of the normalised (unit) size.
pub const SHAPE_NOISE_AMPLITUDE: f64 = 0.015;

/// The similarity from the object frame to the generated mesh's frame:
/// p_generated = Rz(yaw) · (scale · p_object), before the shape noise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeneratedFromObject {
    pub scale: f64,
    pub yaw_deg: f64,
}

pub fn stand_in(reference: &TriMesh, yaw_deg: f64, seed: u64) -> (TriMesh, GeneratedFromObject) {
    let (lo, hi) = reference.bbox();
    let center = scale(add(lo, hi), 0.5);
    let extent = sub(hi, lo);
    let largest = extent[0].max(extent[1]).max(extent[2]);
    let s = 1.0 / largest;
    let yaw = yaw_deg.to_radians();
    let normalised = reference.map_vertices(|v| rotate_z(scale(sub(v, center), s), yaw));

    let mut rng = SplitMix64::new(seed);
    let waves: Vec<([f64; 3], f64, f64)> = (0..3)
        .map(|_| {
            let direction = normalize([rng.gaussian(), rng.gaussian(), rng.gaussian()]);
            // 0.6 to 1.2 cycles across the unit box: low frequency, so the noise is smooth.
            let frequency = std::f64::consts::TAU * (0.6 + 0.6 * rng.uniform());
            let phase = std::f64::consts::TAU * rng.uniform();
            (direction, frequency, phase)
        })
        .collect();
    let field = |p: [f64; 3]| {
        waves
            .iter()
            .map(|(d, f, phase)| (f * dot(*d, p) + phase).sin())
            .sum::<f64>()
            * SHAPE_NOISE_AMPLITUDE
            / waves.len() as f64
    };
    let normals = normalised.vertex_normals();
    let vertices = normalised
        .vertices
        .iter()
        .zip(&normals)
        .map(|(&v, &n)| add(v, scale(n, field(v))))
        .collect();
    let generated = TriMesh {
        vertices,
        triangles: normalised.triangles.clone(),
    };
    (generated, GeneratedFromObject { scale: s, yaw_deg })
}
