//! The real2sim report picture: the view's cloud drawn over the fitted mesh, from the task's
//! camera and from the side, so a person can see at a glance whether the fit is right.

use image::{Rgb, RgbImage};
use nalgebra::{UnitQuaternion, Vector3};

use super::cloud::PointCloud;
use crate::inputs::mesh::TriMesh;
use crate::math::{look_at, quaternion_from_wxyz};
use crate::plan::{Intrinsics, Pose};

const BACKGROUND: Rgb<u8> = Rgb([24, 26, 32]);
const CLOUD: Rgb<u8> = Rgb([255, 140, 30]);

/// A pinhole camera for drawing: `point_in_camera = camera_from_world · point_in_world`.
struct View {
    intrinsics: Intrinsics,
    rotation: UnitQuaternion<f64>,
    position: Vector3<f64>,
}

impl View {
    fn project(&self, point_in_world: [f64; 3]) -> Option<(f64, f64, f64)> {
        let p = self.rotation.inverse() * (Vector3::from(point_in_world) - self.position);
        if p.z <= 1e-4 {
            return None;
        }
        let i = &self.intrinsics;
        Some((i.fx * p.x / p.z + i.cx, i.fy * p.y / p.z + i.cy, p.z))
    }
}

/// Two panels side by side: the task's camera, then a camera turned 90° about the vertical
/// through the cloud's centre, at the same distance.
pub fn render_report(
    mesh_in_world: &TriMesh,
    cloud: &PointCloud,
    intrinsics: &Intrinsics,
    world_from_camera: &Pose,
) -> RgbImage {
    let camera = View {
        intrinsics: *intrinsics,
        rotation: quaternion_from_wxyz(world_from_camera.quat_wxyz),
        position: Vector3::from(world_from_camera.position),
    };
    let side = side_view(cloud, &camera);
    let (w, h) = (intrinsics.width, intrinsics.height);
    let mut out = RgbImage::from_pixel(w * 2, h, BACKGROUND);
    for (panel, view) in [&camera, &side].into_iter().enumerate() {
        let picture = draw(mesh_in_world, cloud, view);
        image::imageops::overlay(&mut out, &picture, (panel as u32 * w) as i64, 0);
    }
    out
}

fn side_view(cloud: &PointCloud, camera: &View) -> View {
    let count = cloud.points.len().max(1) as f64;
    let centre = cloud
        .points
        .iter()
        .fold(Vector3::zeros(), |acc, p| acc + Vector3::from(*p))
        / count;
    let offset = camera.position - centre;
    let turned =
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2) * offset;
    let eye = centre + turned;
    let rotation = look_at(eye.into(), centre.into(), [0.0, 0.0, 1.0]).unwrap_or(camera.rotation);
    View {
        intrinsics: camera.intrinsics,
        rotation,
        position: eye,
    }
}

fn draw(mesh: &TriMesh, cloud: &PointCloud, view: &View) -> RgbImage {
    let (w, h) = (view.intrinsics.width, view.intrinsics.height);
    let mut colour = RgbImage::from_pixel(w, h, BACKGROUND);
    let mut depth = vec![f64::INFINITY; (w * h) as usize];
    for triangle in &mesh.triangles {
        let corners = triangle.map(|i| mesh.vertices.get(i as usize).copied().unwrap_or([0.0; 3]));
        let Some(projected) = corners
            .iter()
            .map(|c| view.project(*c))
            .collect::<Option<Vec<_>>>()
        else {
            continue;
        };
        let (a, b, c) = (
            Vector3::from(corners[0]),
            Vector3::from(corners[1]),
            Vector3::from(corners[2]),
        );
        let normal = (b - a).cross(&(c - a));
        let towards_camera = (view.position - a).normalize();
        let shade = if normal.norm() > 0.0 {
            normal.normalize().dot(&towards_camera).abs()
        } else {
            0.0
        };
        let grey = (60.0 + 170.0 * shade) as u8;
        fill_triangle(
            &mut colour,
            &mut depth,
            &projected,
            Rgb([grey, grey, (grey as f64 * 1.08).min(255.0) as u8]),
        );
    }
    for point in &cloud.points {
        let Some((u, v, z)) = view.project(*point) else {
            continue;
        };
        let (x, y) = (u.round() as i64, v.round() as i64);
        if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 {
            continue;
        }
        // Points hidden behind the mesh by more than 5 mm stay hidden: misfits show as gaps.
        if z <= depth[(y as u32 * w + x as u32) as usize] + 0.005 {
            colour.put_pixel(x as u32, y as u32, CLOUD);
        }
    }
    colour
}

fn fill_triangle(
    colour: &mut RgbImage,
    depth: &mut [f64],
    corners: &[(f64, f64, f64)],
    shade: Rgb<u8>,
) {
    let (w, h) = colour.dimensions();
    let [p0, p1, p2] = [corners[0], corners[1], corners[2]];
    let area = (p1.0 - p0.0) * (p2.1 - p0.1) - (p2.0 - p0.0) * (p1.1 - p0.1);
    if area.abs() < 1e-12 {
        return;
    }
    let min_x = p0.0.min(p1.0).min(p2.0).floor().max(0.0) as u32;
    let max_x = p0.0.max(p1.0).max(p2.0).ceil().min(w as f64 - 1.0).max(0.0) as u32;
    let min_y = p0.1.min(p1.1).min(p2.1).floor().max(0.0) as u32;
    let max_y = p0.1.max(p1.1).max(p2.1).ceil().min(h as f64 - 1.0).max(0.0) as u32;
    for y in min_y..=max_y {
        for x in min_x..=max_x {
            let (px, py) = (x as f64, y as f64);
            let w0 = ((p1.0 - px) * (p2.1 - py) - (p2.0 - px) * (p1.1 - py)) / area;
            let w1 = ((p2.0 - px) * (p0.1 - py) - (p0.0 - px) * (p2.1 - py)) / area;
            let w2 = 1.0 - w0 - w1;
            if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                continue;
            }
            let z = w0 * p0.2 + w1 * p1.2 + w2 * p2.2;
            let index = (y * w + x) as usize;
            if z < depth[index] {
                depth[index] = z;
                colour.put_pixel(x, y, shade);
            }
        }
    }
}
