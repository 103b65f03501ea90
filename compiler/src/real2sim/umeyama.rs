//! The closed-form similarity between matched point sets (Umeyama 1991), ICP's update step.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use super::transform::Similarity;

/// The similarity `target ≈ scale · rotation · source + translation` minimising the summed
/// squared error, or `None` when the source is degenerate (fewer than 3 points, collapsed to a
/// point, or non-finite).
pub(crate) fn umeyama(source: &[[f64; 3]], target: &[[f64; 3]]) -> Option<Similarity> {
    let n = source.len();
    if n < 3 || target.len() != n {
        return None;
    }
    let inv_n = 1.0 / n as f64;
    let mut source_mean = Vector3::zeros();
    let mut target_mean = Vector3::zeros();
    for (s, t) in source.iter().zip(target) {
        source_mean += Vector3::from(*s);
        target_mean += Vector3::from(*t);
    }
    source_mean *= inv_n;
    target_mean *= inv_n;

    let mut covariance = Matrix3::zeros();
    let mut source_variance = 0.0;
    for (s, t) in source.iter().zip(target) {
        let ds = Vector3::from(*s) - source_mean;
        let dt = Vector3::from(*t) - target_mean;
        covariance += dt * ds.transpose();
        source_variance += ds.norm_squared();
    }
    covariance *= inv_n;
    source_variance *= inv_n;
    if source_variance.is_nan()
        || source_variance <= 1e-300
        || !covariance.iter().all(|x| x.is_finite())
    {
        return None;
    }

    let svd = covariance.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    // A reflection would fit mirrored data better; flip the weakest axis to stay a rotation.
    let reflect = u.determinant() * v_t.determinant() < 0.0;
    let signs = Vector3::new(1.0, 1.0, if reflect { -1.0 } else { 1.0 });
    let rotation_matrix = u * Matrix3::from_diagonal(&signs) * v_t;
    let scale = svd.singular_values.dot(&signs) / source_variance;
    if !(scale.is_finite() && scale > 0.0) {
        return None;
    }
    let rotation =
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rotation_matrix));
    let translation = target_mean - rotation * source_mean * scale;
    Some(Similarity {
        scale,
        rotation,
        translation,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::real2sim::rng::SplitMix64;

    #[test]
    fn recovers_a_known_similarity_from_exact_correspondences() {
        let world_from_mesh = Similarity {
            scale: 0.2,
            rotation: UnitQuaternion::from_euler_angles(0.7, -1.1, 2.5),
            translation: Vector3::new(0.55, -0.1, 0.08),
        };
        let mut rng = SplitMix64::new(11);
        let source: Vec<[f64; 3]> = (0..50)
            .map(|_| {
                [
                    rng.next_f64() - 0.5,
                    rng.next_f64() - 0.5,
                    rng.next_f64() - 0.5,
                ]
            })
            .collect();
        let target: Vec<[f64; 3]> = source.iter().map(|p| world_from_mesh.apply(*p)).collect();
        let found = umeyama(&source, &target).expect("well-posed");
        assert!((found.scale - 0.2).abs() < 1e-9, "scale {}", found.scale);
        assert!(found.rotation.angle_to(&world_from_mesh.rotation) < 1e-9);
        assert!((found.translation - world_from_mesh.translation).norm() < 1e-9);
    }

    #[test]
    fn mirrored_data_still_gives_a_rotation() {
        let source = [
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, 0.0],
        ];
        let target = source.map(|p| [-p[0], p[1], p[2]]);
        let found = umeyama(&source, &target).expect("well-posed");
        assert!((found.rotation.to_rotation_matrix().matrix().determinant() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn degenerate_input_is_refused() {
        let same = [[0.5, 0.5, 0.5]; 5];
        assert!(umeyama(&same, &same).is_none());
        assert!(umeyama(&same[..2], &same[..2]).is_none());
    }
}
