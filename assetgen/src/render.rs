//! Synthetic RGB-D views by ray casting the scene with parry3d.

use parry3d::math::{Pose, Vector};
use parry3d::query::{Ray, RayCast};
use parry3d::shape::{Cuboid, TriMesh as ParryTriMesh};

use crate::mesh::{TriMesh, Vec3, add, cross, dot, normalize, scale, sub};
use crate::rng::SplitMix64;

/// Pinhole intrinsics shared by every task.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

pub const INTRINSICS: Intrinsics = Intrinsics {
    width: 320,
    height: 240,
    fx: 280.0,
    fy: 280.0,
    cx: 159.5,
    cy: 119.5,
};

/// Depth PNG unit: metres per count.
pub const DEPTH_SCALE: f64 = 0.001;
/// No reading beyond this depth.
pub const MAX_DEPTH: f64 = 2.0;
/// A neighbour differing by more than this marks a depth discontinuity.
pub const DISCONTINUITY: f64 = 0.02;
pub const DROP_PROBABILITY: f64 = 0.5;
pub const AMBIENT: f64 = 0.25;

/// world_from_camera in the OpenCV optical frame (x right, y down, z forward).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Columns x_cam, y_cam, z_cam expressed in world.
    pub rotation_columns: [Vec3; 3],
    pub eye: Vec3,
}

impl Camera {
    pub fn look_at(eye: Vec3, target: Vec3, up: Vec3) -> Camera {
        let z_cam = normalize(sub(target, eye));
        let x_cam = normalize(cross(z_cam, up));
        let y_cam = cross(z_cam, x_cam);
        Camera {
            rotation_columns: [x_cam, y_cam, z_cam],
            eye,
        }
    }

    pub fn world_from_camera(&self, point_in_camera: Vec3) -> Vec3 {
        let [x, y, z] = self.rotation_columns;
        add(
            self.eye,
            add(
                add(scale(x, point_in_camera[0]), scale(y, point_in_camera[1])),
                scale(z, point_in_camera[2]),
            ),
        )
    }
}

/// Back-projects pixel (u, v) at depth `d` (along the optical axis) into the camera frame.
pub fn back_project(intrinsics: &Intrinsics, u: f64, v: f64, depth: f64) -> Vec3 {
    [
        (u - intrinsics.cx) / intrinsics.fx * depth,
        (v - intrinsics.cy) / intrinsics.fy * depth,
        depth,
    ]
}

enum Geometry {
    Cuboid(Cuboid, Pose),
    Mesh(Box<ParryTriMesh>),
}

pub struct SceneShape {
    geometry: Geometry,
    colour: [f64; 3],
    is_object: bool,
}

fn vector(p: Vec3) -> Vector {
    Vector::new(p[0] as f32, p[1] as f32, p[2] as f32)
}

impl SceneShape {
    pub fn cuboid(size: Vec3, center: Vec3, colour: [f64; 3]) -> SceneShape {
        SceneShape {
            geometry: Geometry::Cuboid(
                Cuboid::new(vector(scale(size, 0.5))),
                Pose::from_translation(vector(center)),
            ),
            colour,
            is_object: false,
        }
    }

    /// A mesh already expressed in world coordinates.
    pub fn mesh(
        mesh_in_world: &TriMesh,
        colour: [f64; 3],
        is_object: bool,
    ) -> Result<SceneShape, String> {
        let vertices = mesh_in_world.vertices.iter().map(|&v| vector(v)).collect();
        let mesh = ParryTriMesh::new(vertices, mesh_in_world.triangles.clone())
            .map_err(|e| format!("cannot build a ray-casting mesh: {e:?}"))?;
        Ok(SceneShape {
            geometry: Geometry::Mesh(Box::new(mesh)),
            colour,
            is_object,
        })
    }

    fn cast(&self, ray: &Ray) -> Option<(f64, Vec3)> {
        let hit = match &self.geometry {
            Geometry::Cuboid(cuboid, pose) => {
                cuboid.cast_ray_and_get_normal(pose, ray, 100.0, true)
            }
            Geometry::Mesh(mesh) => mesh.cast_ray_and_get_normal(&Pose::IDENTITY, ray, 100.0, true),
        }?;
        let n = hit.normal;
        Some((
            hit.time_of_impact as f64,
            [n.x as f64, n.y as f64, n.z as f64],
        ))
    }
}

/// A noise-free render. Depth is along the optical axis in metres, 0 where nothing is hit.
pub struct Render {
    pub width: u32,
    pub height: u32,
    pub depth: Vec<f64>,
    pub mask: Vec<bool>,
    pub rgb: Vec<[u8; 3]>,
}

pub fn render(shapes: &[SceneShape], camera: &Camera, intrinsics: &Intrinsics) -> Render {
    let count = (intrinsics.width * intrinsics.height) as usize;
    let mut out = Render {
        width: intrinsics.width,
        height: intrinsics.height,
        depth: vec![0.0; count],
        mask: vec![false; count],
        rgb: vec![[0, 0, 0]; count],
    };
    let origin = vector(camera.eye);
    for v in 0..intrinsics.height {
        for u in 0..intrinsics.width {
            // A direction with unit z in the camera frame: the time of impact is then the
            // depth along the optical axis, not the distance along the ray.
            let direction_in_camera = back_project(intrinsics, u as f64, v as f64, 1.0);
            let direction = sub(camera.world_from_camera(direction_in_camera), camera.eye);
            let ray = Ray::new(origin, vector(direction));
            let nearest = shapes
                .iter()
                .filter_map(|shape| shape.cast(&ray).map(|(t, n)| (t, n, shape)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let Some((depth, normal, shape)) = nearest else {
                continue;
            };
            let i = (v * intrinsics.width + u) as usize;
            out.depth[i] = depth;
            out.mask[i] = shape.is_object;
            // Lambert with the light at the camera; |cos| so a back-face normal still shades.
            let cosine = dot(normalize(normal), normalize(direction)).abs();
            let shade = AMBIENT + (1.0 - AMBIENT) * cosine;
            out.rgb[i] = shape
                .colour
                .map(|c| (c * shade * 255.0).round().clamp(0.0, 255.0) as u8);
        }
    }
    out
}

#[cfg(test)]
/// Depth in millimetres, noise-free (rounded), 0 where nothing is hit or beyond `MAX_DEPTH`.
pub fn depth_mm(render: &Render) -> Vec<u16> {
    render.depth.iter().map(|&d| to_mm(d)).collect()
}

fn to_mm(depth: f64) -> u16 {
    if depth <= 0.0 || depth > MAX_DEPTH {
        0
    } else {
        (depth / DEPTH_SCALE).round().clamp(1.0, u16::MAX as f64) as u16
    }
}

/// Sensor-like depth: Gaussian noise σ = 1 mm·(d/0.5 m)², pixels at discontinuities dropped
/// with probability 0.5, nothing beyond 2 m. Each pixel draws the same number of random
/// numbers, so the stream (and the output) depends only on the seed.
pub fn noisy_depth_mm(render: &Render, seed: u64) -> Vec<u16> {
    let mut rng = SplitMix64::new(seed);
    let (w, h) = (render.width as i64, render.height as i64);
    let depth_at = |u: i64, v: i64| -> f64 {
        if u < 0 || v < 0 || u >= w || v >= h {
            return 0.0;
        }
        render.depth[(v * w + u) as usize]
    };
    let mut out = Vec::with_capacity(render.depth.len());
    for v in 0..h {
        for u in 0..w {
            let gaussian = rng.gaussian();
            let drop_draw = rng.uniform();
            let d = depth_at(u, v);
            if d <= 0.0 {
                out.push(0);
                continue;
            }
            let at_edge = [(1, 0), (-1, 0), (0, 1), (0, -1)].iter().any(|(du, dv)| {
                let n = depth_at(u + du, v + dv);
                n <= 0.0 || (n - d).abs() > DISCONTINUITY
            });
            if at_edge && drop_draw < DROP_PROBABILITY {
                out.push(0);
                continue;
            }
            let sigma = 0.001 * (d / 0.5).powi(2);
            out.push(to_mm(d + sigma * gaussian));
        }
    }
    out
}
