//! The object's partial point cloud from the view: back-projected masked depth, in the world.

use nalgebra::Vector3;

use crate::inputs::image::{DepthImage, Mask};
use crate::math::quaternion_from_wxyz;
use crate::plan::{Intrinsics, Pose};

use super::transform::Similarity;

/// Points in the world frame (metres) with unit normals pointing towards the camera.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointCloud {
    pub points: Vec<[f64; 3]>,
    pub normals: Vec<[f64; 3]>,
}

/// Fewer points than this after filtering cannot pin down a pose and a scale.
pub const MIN_CLOUD_POINTS: usize = 50;
/// Neighbouring depths further apart than this (or [`EDGE_RELATIVE_JUMP`] of the depth) are
/// across a depth edge; sensors smear such pixels between the two surfaces ("flying pixels").
pub const EDGE_ABSOLUTE_JUMP: f64 = 0.01;
pub const EDGE_RELATIVE_JUMP: f64 = 0.03;
/// A pixel on the mask border needs this many valid masked 8-neighbours: fewer means a spur or
/// an isolated speck, where the mask and the depth most often disagree.
pub const MIN_BORDER_NEIGHBOURS: usize = 3;

/// Why the view gave no usable object cloud.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CloudError {
    #[error(
        "the {what} is {found_width}×{found_height} ({found_len} values), but the camera intrinsics say {width}×{height}"
    )]
    SizeMismatch {
        what: &'static str,
        found_width: u32,
        found_height: u32,
        found_len: usize,
        width: u32,
        height: u32,
    },
    #[error("the object mask selects no pixels; check that the mask is white where the object is")]
    EmptyMask,
    #[error(
        "all {masked} masked pixels have depth 0 (no reading); check that the mask and the depth image are of the same view"
    )]
    NoValidDepth { masked: usize },
    #[error(
        "depth_scale is {scale}; it must be a finite positive number of metres per depth unit (0.001 for millimetres)"
    )]
    NonFiniteScale { scale: f64 },
    #[error(
        "only {kept} object points are left after dropping depth edges and mask borders; at least {needed} are needed (is the object too small or too far in the view?)"
    )]
    TooFewPoints { kept: usize, needed: usize },
}

/// Everything the depth image observed (object and background), to tell whether a fitted mesh
/// would hide a surface the camera saw: a mesh point in front of the nearest observed depth
/// around its pixel lies in space the camera saw through.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservedDepth {
    camera_from_world: Similarity,
    intrinsics: Intrinsics,
    /// Metres along the optical axis, row-major; 0 where there is no reading.
    metres: Vec<f64>,
}

impl ObservedDepth {
    /// `None` when the image does not match the intrinsics or the scale is not a positive
    /// number (the cloud's own checks report those).
    pub fn new(
        depth: &DepthImage,
        intrinsics: &Intrinsics,
        depth_scale: f64,
        world_from_camera: &Pose,
    ) -> Option<ObservedDepth> {
        let pixels = intrinsics.width as usize * intrinsics.height as usize;
        if depth.width != intrinsics.width
            || depth.height != intrinsics.height
            || depth.data.len() != pixels
            || !(depth_scale.is_finite() && depth_scale > 0.0)
        {
            return None;
        }
        Some(ObservedDepth {
            camera_from_world: camera_from_world(world_from_camera),
            intrinsics: *intrinsics,
            metres: depth
                .data
                .iter()
                .map(|&d| f64::from(d) * depth_scale)
                .collect(),
        })
    }

    /// Whether `point_in_world` lies more than `tolerance` in front of the nearest surface the
    /// camera observed in its pixel's 3 × 3 neighbourhood; `None` when the view cannot tell
    /// (outside the picture, behind the camera, or no reading around it).
    pub fn in_free_space(&self, point_in_world: [f64; 3], tolerance: f64) -> Option<bool> {
        let c = self.camera_from_world.apply(point_in_world);
        if c[2] <= 1e-6 {
            return None;
        }
        let k = &self.intrinsics;
        let u = (k.fx * c[0] / c[2] + k.cx).round() as i64;
        let v = (k.fy * c[1] / c[2] + k.cy).round() as i64;
        let (w, h) = (i64::from(k.width), i64::from(k.height));
        if u < 0 || v < 0 || u >= w || v >= h {
            return None;
        }
        let mut nearest = f64::INFINITY;
        for dv in -1..=1 {
            for du in -1..=1 {
                let (x, y) = (u + du, v + dv);
                if x < 0 || y < 0 || x >= w || y >= h {
                    continue;
                }
                let d = self.metres[(y * w + x) as usize];
                if d > 0.0 {
                    nearest = nearest.min(d);
                }
            }
        }
        nearest.is_finite().then_some(c[2] < nearest - tolerance)
    }
}

/// A pose as a rigid similarity (scale 1), e.g. `world_from_camera`.
pub fn similarity_from_pose(pose: &Pose) -> Similarity {
    Similarity {
        scale: 1.0,
        rotation: quaternion_from_wxyz(pose.quat_wxyz),
        translation: Vector3::from(pose.position),
    }
}

/// `camera_from_world` for a camera placed at `world_from_camera`.
pub fn camera_from_world(world_from_camera: &Pose) -> Similarity {
    similarity_from_pose(world_from_camera).inverse()
}

/// The masked depth pixels as world points with normals facing the camera. Pixels with no
/// reading, across depth edges, or on ragged mask borders are dropped (see the constants).
pub fn back_project(
    depth: &DepthImage,
    mask: &Mask,
    intrinsics: &Intrinsics,
    depth_scale: f64,
    world_from_camera: &Pose,
) -> Result<PointCloud, CloudError> {
    let (width, height) = (intrinsics.width, intrinsics.height);
    let pixels = width as usize * height as usize;
    check_size(
        "depth image",
        depth.width,
        depth.height,
        depth.data.len(),
        intrinsics,
    )?;
    check_size("mask", mask.width, mask.height, mask.data.len(), intrinsics)?;
    if !(depth_scale.is_finite() && depth_scale > 0.0) {
        return Err(CloudError::NonFiniteScale { scale: depth_scale });
    }
    let masked = mask.selected_count();
    if masked == 0 {
        return Err(CloudError::EmptyMask);
    }

    let valid: Vec<bool> = (0..pixels)
        .map(|i| mask.data[i] && depth.data[i] > 0)
        .collect();
    if !valid.iter().any(|&v| v) {
        return Err(CloudError::NoValidDepth { masked });
    }

    let cloud = kept_points(
        depth,
        mask,
        intrinsics,
        depth_scale,
        world_from_camera,
        &valid,
    );
    if cloud.points.len() < MIN_CLOUD_POINTS {
        return Err(CloudError::TooFewPoints {
            kept: cloud.points.len(),
            needed: MIN_CLOUD_POINTS,
        });
    }
    Ok(cloud)
}

/// The valid pixels that pass the edge and border tests, with their normals, in the world.
fn kept_points(
    depth: &DepthImage,
    mask: &Mask,
    intrinsics: &Intrinsics,
    depth_scale: f64,
    world_from_camera: &Pose,
    valid: &[bool],
) -> PointCloud {
    let (width, height) = (intrinsics.width, intrinsics.height);
    let pixels = width as usize * height as usize;
    let metres: Vec<f64> = depth
        .data
        .iter()
        .map(|&d| f64::from(d) * depth_scale)
        .collect();
    let (w, h) = (width as i64, height as i64);
    let index = |u: i64, v: i64| (u >= 0 && v >= 0 && u < w && v < h).then(|| (v * w + u) as usize);
    let kept: Vec<bool> = (0..pixels)
        .map(|i| {
            valid[i] && {
                let (u, v) = ((i as i64) % w, (i as i64) / w);
                keeps_pixel(u, v, &index, valid, &mask.data, &metres)
            }
        })
        .collect();

    let point_in_camera = |i: usize| {
        let (u, v) = ((i % width as usize) as f64, (i / width as usize) as f64);
        let d = metres[i];
        Vector3::new(
            (u - intrinsics.cx) / intrinsics.fx * d,
            (v - intrinsics.cy) / intrinsics.fy * d,
            d,
        )
    };
    let world_from_camera = similarity_from_pose(world_from_camera);
    let mut cloud = PointCloud::default();
    for i in (0..pixels).filter(|&i| kept[i]) {
        let (u, v) = ((i as i64) % w, (i as i64) / w);
        let neighbour = |du: i64, dv: i64| index(u + du, v + dv).filter(|&j| kept[j]);
        // Central differences where both sides exist, else one-sided.
        let difference = |forward: Option<usize>, backward: Option<usize>| match (forward, backward)
        {
            (Some(f), Some(b)) => Some(point_in_camera(f) - point_in_camera(b)),
            (Some(f), None) => Some(point_in_camera(f) - point_in_camera(i)),
            (None, Some(b)) => Some(point_in_camera(i) - point_in_camera(b)),
            (None, None) => None,
        };
        let (Some(along_u), Some(along_v)) = (
            difference(neighbour(1, 0), neighbour(-1, 0)),
            difference(neighbour(0, 1), neighbour(0, -1)),
        ) else {
            continue; // no tangent plane: a point without a normal is no use to ICP
        };
        let point = point_in_camera(i);
        let mut normal_in_camera = along_u.cross(&along_v);
        let length = normal_in_camera.norm();
        if !(length > 0.0 && length.is_finite()) {
            continue;
        }
        normal_in_camera /= length;
        // The camera sits at the origin of its own frame.
        if normal_in_camera.dot(&-point) < 0.0 {
            normal_in_camera = -normal_in_camera;
        }
        cloud.points.push(world_from_camera.apply(point.into()));
        cloud
            .normals
            .push(world_from_camera.rotate(normal_in_camera.into()));
    }
    cloud
}

fn check_size(
    what: &'static str,
    found_width: u32,
    found_height: u32,
    found_len: usize,
    intrinsics: &Intrinsics,
) -> Result<(), CloudError> {
    let expected = intrinsics.width as usize * intrinsics.height as usize;
    if found_width != intrinsics.width || found_height != intrinsics.height || found_len != expected
    {
        return Err(CloudError::SizeMismatch {
            what,
            found_width,
            found_height,
            found_len,
            width: intrinsics.width,
            height: intrinsics.height,
        });
    }
    Ok(())
}

/// The depth-edge and mask-border tests for one valid pixel. Depth jumps are checked against
/// valid masked neighbours only: the background behind the silhouette is far away by nature,
/// and comparing with it would erode every object by a pixel.
fn keeps_pixel(
    u: i64,
    v: i64,
    index: &impl Fn(i64, i64) -> Option<usize>,
    valid: &[bool],
    masked: &[bool],
    metres: &[f64],
) -> bool {
    let Some(i) = index(u, v) else {
        return false;
    };
    let depth = metres[i];
    let jump = EDGE_ABSOLUTE_JUMP.max(EDGE_RELATIVE_JUMP * depth);
    let four = [(1, 0), (-1, 0), (0, 1), (0, -1)];
    let mut on_border = false;
    for (du, dv) in four {
        match index(u + du, v + dv) {
            Some(j) if valid[j] => {
                if (metres[j] - depth).abs() > jump {
                    return false;
                }
            }
            Some(j) if masked[j] => {} // inside the mask, just no reading
            _ => on_border = true,
        }
    }
    if !on_border {
        return true;
    }
    let valid_neighbours = (-1..=1)
        .flat_map(|dv| (-1..=1).map(move |du| (du, dv)))
        .filter(|&(du, dv)| (du, dv) != (0, 0))
        .filter(|&(du, dv)| index(u + du, v + dv).is_some_and(|j| valid[j]))
        .count();
    valid_neighbours >= MIN_BORDER_NEIGHBOURS
}

/// The centroid and a rotation-invariant size: twice the RMS distance from the centroid
/// (robust to a few stray points, unlike the largest distance).
pub fn centroid_and_extent(cloud: &PointCloud) -> ([f64; 3], f64) {
    centroid_and_extent_of(&cloud.points)
}

pub(crate) fn centroid_and_extent_of(points: &[[f64; 3]]) -> ([f64; 3], f64) {
    if points.is_empty() {
        return ([0.0; 3], 0.0);
    }
    let n = points.len() as f64;
    let mut centroid = [0.0; 3];
    for p in points {
        for k in 0..3 {
            centroid[k] += p[k] / n;
        }
    }
    let mean_square = points
        .iter()
        .map(|p| (0..3).map(|k| (p[k] - centroid[k]).powi(2)).sum::<f64>())
        .sum::<f64>()
        / n;
    (centroid, 2.0 * mean_square.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn intrinsics(width: u32, height: u32) -> Intrinsics {
        Intrinsics {
            fx: 100.0,
            fy: 120.0,
            cx: (width as f64 - 1.0) / 2.0,
            cy: (height as f64 - 1.0) / 2.0,
            width,
            height,
        }
    }

    /// A camera 1 m above the origin looking straight down (x right, y down, z forward).
    fn looking_down() -> Pose {
        // 180° about world x: camera z (forward) = world −z.
        Pose {
            position: [0.2, -0.1, 1.0],
            quat_wxyz: [0.0, 1.0, 0.0, 0.0],
        }
    }

    #[test]
    fn free_space_is_what_the_camera_saw_through() {
        // The table top at z = 0, 1 m below the camera, seen everywhere except one column of
        // pixels with no reading.
        let (width, height) = (40u32, 30u32);
        let mut data = vec![1000u16; (width * height) as usize];
        for v in 0..height {
            data[(v * width + 5) as usize] = 0;
        }
        let depth = DepthImage {
            width,
            height,
            data,
        };
        let observed =
            ObservedDepth::new(&depth, &intrinsics(width, height), 0.001, &looking_down())
                .expect("matching image");
        let above = |z: f64| [0.2, -0.1, z];
        assert_eq!(observed.in_free_space(above(0.5), 0.02), Some(true));
        assert_eq!(observed.in_free_space(above(0.01), 0.02), Some(false));
        assert_eq!(observed.in_free_space(above(-0.3), 0.02), Some(false));
        // Behind the camera, and outside the picture: the view cannot tell.
        assert_eq!(observed.in_free_space(above(1.5), 0.02), None);
        assert_eq!(observed.in_free_space([5.0, -0.1, 0.5], 0.02), None);
        // Pixels with no reading count as unknown, but a reading in the 3 × 3 neighbourhood
        // decides: column 5's neighbours saw the table.
        let u5 = [0.2 + (5.0 - 19.5) / 100.0 * 0.5, -0.1, 0.5];
        assert_eq!(observed.in_free_space(u5, 0.02), Some(true));
        // A depth image that does not match the intrinsics gives no free-space test.
        assert!(ObservedDepth::new(&depth, &intrinsics(20, 30), 0.001, &looking_down()).is_none());
        assert!(
            ObservedDepth::new(
                &depth,
                &intrinsics(width, height),
                f64::NAN,
                &looking_down()
            )
            .is_none()
        );
    }

    fn full_mask(width: u32, height: u32) -> Mask {
        Mask {
            width,
            height,
            data: vec![true; (width * height) as usize],
        }
    }

    #[test]
    fn a_pixel_back_projects_to_the_hand_computed_world_point() {
        let k = intrinsics(4, 4);
        let depth = DepthImage {
            width: 4,
            height: 4,
            data: vec![800; 16],
        };
        let valid = vec![true; 16];
        // Too few points for `back_project`'s minimum; the geometry is the same.
        let cloud = kept_points(&depth, &full_mask(4, 4), &k, 0.001, &looking_down(), &valid);
        // Pixel (u, v) = (0, 3): camera point ((0 − 1.5)/100·0.8, (3 − 1.5)/120·0.8, 0.8)
        // = (−0.012, 0.01, 0.8); turned 180° about x: (−0.012, −0.01, −0.8); plus the position.
        let expected = [0.2 - 0.012, -0.1 - 0.01, 1.0 - 0.8];
        assert!(
            cloud
                .points
                .iter()
                .any(|p| (0..3).all(|i| (p[i] - expected[i]).abs() < 1e-9)),
            "{:?}",
            cloud.points
        );
        for n in &cloud.normals {
            assert!(
                (n[2] - 1.0).abs() < 1e-9,
                "a floor seen from above faces up: {n:?}"
            );
        }
    }

    #[test]
    fn a_tilted_plane_has_the_plane_normal_facing_the_camera() {
        // Exact depths: a plane square to a tilted camera is tilted in the world.
        let k = intrinsics(40, 30);
        let depth = DepthImage {
            width: 40,
            height: 30,
            data: vec![600; 1200],
        };
        let world_from_camera = Pose {
            position: [0.1, 0.2, 0.5],
            quat_wxyz: [0.3, 0.8, -0.4, 0.2].map(|q| q / 0.93f64.sqrt()),
        };
        let cloud =
            back_project(&depth, &full_mask(40, 30), &k, 0.001, &world_from_camera).expect("cloud");
        let camera = similarity_from_pose(&world_from_camera);
        let expected = Vector3::from(camera.rotate([0.0, 0.0, -1.0]));
        for (p, n) in cloud.points.iter().zip(&cloud.normals) {
            let n = Vector3::from(*n);
            assert!((n - expected).norm() < 1e-6, "{n:?} vs {expected:?}");
            let towards_camera = Vector3::from(world_from_camera.position) - Vector3::from(*p);
            assert!(n.dot(&towards_camera) > 0.0);
        }

        // Tilted in the camera too: depth is quantised (10 µm here), which limits the normal to
        // about 1e-3 over a two-pixel baseline.
        let (a, b, c) = (0.3, -0.2, 0.6);
        let data = (0..1200)
            .map(|i| {
                let (u, v) = ((i % 40) as f64, (i / 40) as f64);
                let (x, y) = ((u - k.cx) / k.fx, (v - k.cy) / k.fy);
                // On the plane z = a·x + b·y + c: d = a·x·d + b·y·d + c.
                (c / (1.0 - a * x - b * y) * 1e5).round() as u16
            })
            .collect();
        let depth = DepthImage {
            width: 40,
            height: 30,
            data,
        };
        let cloud =
            back_project(&depth, &full_mask(40, 30), &k, 1e-5, &Pose::IDENTITY).expect("cloud");
        // a·x + b·y − z + c = 0 has normal (a, b, −1): −z is towards the camera.
        let expected = Vector3::new(a, b, -1.0).normalize();
        for (p, n) in cloud.points.iter().zip(&cloud.normals) {
            let n = Vector3::from(*n);
            assert!((n.norm() - 1.0).abs() < 1e-12);
            assert!(n.dot(&-Vector3::from(*p)) > 0.0, "faces the camera");
            assert!((n - expected).norm() < 3e-3, "{n:?} vs {expected:?}");
        }
    }

    #[test]
    fn flying_pixels_at_a_step_edge_are_dropped() {
        let k = intrinsics(20, 10);
        // Left half at 0.5 m, right half at 0.8 m, and a smeared pixel column between them.
        let data = (0..200)
            .map(|i| match i % 20 {
                0..10 => 500,
                10 => 650,
                _ => 800,
            })
            .collect();
        let depth = DepthImage {
            width: 20,
            height: 10,
            data,
        };
        let cloud =
            back_project(&depth, &full_mask(20, 10), &k, 0.001, &Pose::IDENTITY).expect("cloud");
        for p in &cloud.points {
            assert!(
                (p[2] - 0.5).abs() < 1e-9 || (p[2] - 0.8).abs() < 1e-9,
                "a point between the surfaces survived: {p:?}"
            );
        }
        // Columns 9, 10, 11 straddle the step; the rest minus the image border stay.
        let columns: std::collections::BTreeSet<i64> = cloud
            .points
            .iter()
            .map(|p| (p[0] / p[2] * k.fx + k.cx).round() as i64)
            .collect();
        assert!(!columns.contains(&9) && !columns.contains(&10) && !columns.contains(&11));
        assert!(columns.contains(&8) && columns.contains(&12));
    }

    #[test]
    fn each_error_has_a_clear_message() {
        let k = intrinsics(20, 10);
        let depth = DepthImage {
            width: 20,
            height: 10,
            data: vec![500; 200],
        };
        let mask = full_mask(20, 10);
        let pose = Pose::IDENTITY;
        let wrong = DepthImage {
            width: 10,
            height: 10,
            data: vec![500; 100],
        };
        let error = |result: Result<PointCloud, CloudError>| match result {
            Ok(_) => panic!("expected an error"),
            Err(e) => (e.clone(), e.to_string()),
        };
        let (e, text) = error(back_project(&wrong, &mask, &k, 0.001, &pose));
        assert!(matches!(e, CloudError::SizeMismatch { .. }));
        assert_eq!(
            text,
            "the depth image is 10×10 (100 values), but the camera intrinsics say 20×10"
        );
        let (e, text) = error(back_project(&depth, &mask, &k, f64::NAN, &pose));
        assert!(matches!(e, CloudError::NonFiniteScale { .. }));
        assert_eq!(
            text,
            "depth_scale is NaN; it must be a finite positive number of metres per depth unit (0.001 for millimetres)"
        );
        let empty = Mask {
            width: 20,
            height: 10,
            data: vec![false; 200],
        };
        let (e, _) = error(back_project(&depth, &empty, &k, 0.001, &pose));
        assert_eq!(e, CloudError::EmptyMask);
        let zeros = DepthImage {
            width: 20,
            height: 10,
            data: vec![0; 200],
        };
        let (e, text) = error(back_project(&zeros, &mask, &k, 0.001, &pose));
        assert_eq!(e, CloudError::NoValidDepth { masked: 200 });
        assert_eq!(
            text,
            "all 200 masked pixels have depth 0 (no reading); check that the mask and the depth image are of the same view"
        );
        let mut speck = empty.clone();
        for i in [21, 22, 41, 42] {
            speck.data[i] = true;
        }
        let (e, text) = error(back_project(&depth, &speck, &k, 0.001, &pose));
        assert_eq!(
            e,
            CloudError::TooFewPoints {
                kept: 4,
                needed: 50
            }
        );
        assert!(text.starts_with("only 4 object points are left"), "{text}");
    }

    #[test]
    fn centroid_and_extent_of_a_symmetric_cloud() {
        let cloud = PointCloud {
            points: vec![
                [1.0, 0.0, 0.0],
                [-1.0, 0.0, 0.0],
                [0.0, 1.0, 2.0],
                [0.0, -1.0, 2.0],
            ],
            normals: vec![[0.0, 0.0, 1.0]; 4],
        };
        let (centroid, extent) = centroid_and_extent(&cloud);
        assert_eq!(centroid, [0.0, 0.0, 1.0]);
        assert!((extent - 2.0 * 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(
            camera_from_world(&Pose::IDENTITY).apply([1.0, 2.0, 3.0]),
            [1.0, 2.0, 3.0]
        );
    }
}
