//! How well a mesh in the world explains the cloud, and how far two meshes are apart.

use super::cloud::PointCloud;
use super::kdtree::KdTree;
use super::surface::sample_surface;
use crate::inputs::mesh::TriMesh;

/// Points a distance is measured from, and the denser set it is measured to: nearest-sample
/// distances overestimate point-to-surface ones by about half the sample spacing, which is
/// under a millimetre at 30,000 samples on a 5–30 cm object.
const FROM_SAMPLES: usize = 4000;
const TO_SAMPLES: usize = 30_000;

/// `(fitness, rmse)`: the fraction of cloud points with a mesh surface point within `inlier`
/// metres, and the RMS distance of those inliers.
pub fn fit_quality(mesh_in_world: &TriMesh, cloud: &PointCloud, inlier: f64) -> (f64, f64) {
    let samples: Vec<[f64; 3]> = sample_surface(mesh_in_world, TO_SAMPLES, 7)
        .into_iter()
        .map(|s| s.point)
        .collect();
    if samples.is_empty() || cloud.points.is_empty() {
        return (0.0, f64::INFINITY);
    }
    let tree = KdTree::build(&samples);
    let mut inliers = 0usize;
    let mut squared = 0.0;
    for point in &cloud.points {
        let [(index, squared_distance)] = tree.nearest_k_within::<1>(*point, inlier);
        if index != u32::MAX {
            inliers += 1;
            squared += squared_distance;
        }
    }
    let fitness = inliers as f64 / cloud.points.len() as f64;
    let rmse = if inliers > 0 {
        (squared / inliers as f64).sqrt()
    } else {
        f64::INFINITY
    };
    (fitness, rmse)
}

/// Symmetric Chamfer distance in metres: the mean of the two mean nearest-surface distances.
pub fn chamfer(a: &TriMesh, b: &TriMesh) -> f64 {
    let points = |mesh: &TriMesh, count, seed| -> Vec<[f64; 3]> {
        sample_surface(mesh, count, seed)
            .into_iter()
            .map(|s| s.point)
            .collect()
    };
    let (from_a, to_a) = (points(a, FROM_SAMPLES, 11), points(a, TO_SAMPLES, 12));
    let (from_b, to_b) = (points(b, FROM_SAMPLES, 13), points(b, TO_SAMPLES, 14));
    if from_a.is_empty() || from_b.is_empty() {
        return f64::INFINITY;
    }
    let mean_to = |from: &[[f64; 3]], to: &[[f64; 3]]| {
        let tree = KdTree::build(to);
        let total: f64 = from
            .iter()
            .map(|p| tree.nearest_k_within::<1>(*p, f64::INFINITY)[0].1.sqrt())
            .sum();
        total / from.len() as f64
    };
    0.5 * (mean_to(&from_a, &to_b) + mean_to(&from_b, &to_a))
}

/// F-score at `threshold` metres (Tatarchenko et al. 2019): the harmonic mean of precision (the
/// share of `predicted`'s surface within `threshold` of `truth`'s) and recall (the converse),
/// from area-uniform samples. Returns `(precision, recall, f_score)`.
pub fn f_score(predicted: &TriMesh, truth: &TriMesh, threshold: f64) -> (f64, f64, f64) {
    let points = |mesh: &TriMesh, count, seed| -> Vec<[f64; 3]> {
        sample_surface(mesh, count, seed)
            .into_iter()
            .map(|s| s.point)
            .collect()
    };
    let (from_p, to_p) = (
        points(predicted, FROM_SAMPLES, 21),
        points(predicted, TO_SAMPLES, 22),
    );
    let (from_t, to_t) = (
        points(truth, FROM_SAMPLES, 23),
        points(truth, TO_SAMPLES, 24),
    );
    if from_p.is_empty() || from_t.is_empty() {
        return (0.0, 0.0, 0.0);
    }
    let share_within = |from: &[[f64; 3]], to: &[[f64; 3]]| {
        let tree = KdTree::build(to);
        let near = from
            .iter()
            .filter(|p| tree.nearest_k_within::<1>(**p, threshold)[0].0 != u32::MAX)
            .count();
        near as f64 / from.len() as f64
    };
    let precision = share_within(&from_p, &to_t);
    let recall = share_within(&from_t, &to_p);
    let f = if precision + recall > 0.0 {
        2.0 * precision * recall / (precision + recall)
    } else {
        0.0
    };
    (precision, recall, f)
}

/// Length of the bounding-box diagonal.
pub fn bbox_diagonal(mesh: &TriMesh) -> f64 {
    points_diagonal(&mesh.vertices)
}

pub fn bbox(mesh: &TriMesh) -> ([f64; 3], [f64; 3]) {
    points_bbox(&mesh.vertices)
}

/// Length of the bounding-box diagonal of a point set (0 when it is empty).
pub fn points_diagonal(points: &[[f64; 3]]) -> f64 {
    if points.is_empty() {
        return 0.0;
    }
    let (min, max) = points_bbox(points);
    ((max[0] - min[0]).powi(2) + (max[1] - min[1]).powi(2) + (max[2] - min[2]).powi(2)).sqrt()
}

pub fn points_bbox(points: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut min = [f64::INFINITY; 3];
    let mut max = [f64::NEG_INFINITY; 3];
    for v in points {
        for i in 0..3 {
            min[i] = min[i].min(v[i]);
            max[i] = max[i].max(v[i]);
        }
    }
    (min, max)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(z: f64) -> TriMesh {
        TriMesh {
            vertices: vec![[0.0, 0.0, z], [1.0, 0.0, z], [1.0, 1.0, z], [0.0, 1.0, z]],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        }
    }

    #[test]
    fn chamfer_of_parallel_squares_is_their_gap() {
        let d = chamfer(&square(0.0), &square(0.01));
        // Sampled: at least the gap, plus a little for the sample spacing.
        assert!((0.01..0.0115).contains(&d), "{d}");
        assert!(chamfer(&square(0.0), &square(0.0)) < 0.004);
    }

    #[test]
    fn fit_quality_counts_inliers() {
        let cloud = PointCloud {
            points: vec![[0.5, 0.5, 0.001], [0.5, 0.5, 0.5]],
            normals: vec![[0.0, 0.0, 1.0]; 2],
        };
        let (fitness, rmse) = fit_quality(&square(0.0), &cloud, 0.01);
        assert_eq!(fitness, 0.5);
        assert!(rmse < 0.01);
    }
}
