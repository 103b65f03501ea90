//! The paper's batched ICP with scale: many initial hypotheses (rotation, scale, translation)
//! refined in parallel against the partial cloud, the best fit kept, and the runner-up reported
//! so that symmetric or ambiguous objects are visible to the user.
//!
//! Hypotheses are refined coarse to fine: all of them for the first `coarse_iterations` against a
//! small subset of the cloud, then only the best eighth to the end. Most hypotheses start in the
//! wrong basin and are obvious after a few iterations, so this spends the time on the ones that
//! can still win. Each iteration matches cloud points to the faces of the mesh's camera-facing,
//! exterior samples and takes a point-to-plane Gauss–Newton step with scale ([`plane_step`]).

use nalgebra::{UnitQuaternion, Vector3};
use rayon::prelude::*;

use crate::inputs::mesh::TriMesh;

use super::cloud::{ObservedDepth, PointCloud, centroid_and_extent, centroid_and_extent_of};
use super::kdtree::{KdTree, squared_distance};
use super::rng::SplitMix64;
use super::surface::{SurfacePoint, closest_point_on_triangle, exterior_samples, sample_surface};
use super::transform::Similarity;
use super::umeyama::umeyama;

/// Correspondences farther apart than this are rejected in the first iteration; the limit then
/// shrinks to [`AlignOptions::inlier_distance`] or [`REJECT_FLOOR_FRACTION`] of the cloud's
/// extent, whichever is larger.
const START_REJECT_DISTANCE: f64 = 0.05;
/// A large object's fit needs room to grow: with a 1 cm limit on a 45 cm microwave, a fit that
/// starts small gains at most a few millimetres per iteration (measured: −20 % scale after 20
/// iterations, −1.2 % with this floor after 50).
const REJECT_FLOOR_FRACTION: f64 = 0.05;
/// The shrinking ends at this fraction of the iterations; the rest refine at the final limit.
const REJECT_RAMP_FRACTION: f64 = 0.6;
/// Cloud points used by the refinement: more only add time, not accuracy (the full cloud is
/// still used to score the result).
const REFINE_CLOUD_POINTS: usize = 2000;
/// Cloud points used while every hypothesis is still alive.
const COARSE_CLOUD_POINTS: usize = 400;
/// Samples whose faces are tried for each cloud point.
const FACE_CANDIDATES: usize = 4;
/// Fewer matched pairs than this cannot fix 7 degrees of freedom reliably.
const MIN_PAIRS: usize = 10;
/// The partial cloud over- or under-states the object's size by about this much either way.
const SCALE_FACTOR_RANGE: (f64, f64) = (0.8, 1.25);
/// Hypotheses whose results differ by more than these are distinct fits (for the runner-up).
const DISTINCT_ROTATION_DEG: f64 = 10.0;
const DISTINCT_SCALE_RATIO: f64 = 0.1;
const DISTINCT_POSITION: f64 = 0.01;
/// An update smaller than these (radians, relative scale, metres) has converged.
const CONVERGED_ROTATION: f64 = 1e-4;
const CONVERGED_SCALE: f64 = 1e-4;
const CONVERGED_POSITION: f64 = 1e-5;

/// How hard [`align`] searches.
#[derive(Debug, Clone, PartialEq)]
pub struct AlignOptions {
    /// Initial hypotheses: the identity, the other three yaw quarter turns, then uniformly
    /// random rotations.
    pub hypotheses: usize,
    /// ICP iterations per hypothesis (at most; converged ones stop early).
    pub iterations: usize,
    /// Of those, the iterations every hypothesis gets before only the best eighth go on.
    pub coarse_iterations: usize,
    /// Mesh surface points sampled once and shared by every hypothesis.
    pub samples: usize,
    /// Metres: a cloud point with a mesh point this close is an inlier.
    pub inlier_distance: f64,
    pub seed: u64,
}

impl Default for AlignOptions {
    fn default() -> Self {
        Self {
            hypotheses: 64,
            iterations: 50,
            coarse_iterations: 10,
            samples: 1500,
            inlier_distance: 0.01,
            seed: 0,
        }
    }
}

/// The best fit of the mesh to the cloud, with how much better it is than the alternatives.
#[derive(Debug, Clone, PartialEq)]
pub struct Alignment {
    pub world_from_mesh: Similarity,
    /// Fraction of cloud points with a camera-facing mesh sample within the inlier distance.
    pub fitness: f64,
    /// RMS distance of the inliers to their mesh samples, metres.
    pub rmse: f64,
    /// Share of the fit's camera-facing samples that lie more than [`FREE_SPACE_TOLERANCE`] in
    /// front of what the depth image observed around their pixel (0 without a depth image).
    pub free_space_violation: f64,
    /// Fitness of the best refined hypothesis that is a different fit (over 10° or 10 % scale or
    /// 1 cm from the best); 0 when every refined hypothesis found the same fit.
    pub runner_up_fitness: f64,
    /// `fitness − runner_up_fitness`: small means the view cannot tell the fits apart (e.g. a
    /// symmetric object).
    pub runner_up_gap: f64,
    /// Hypotheses that gave a usable fit (the others lost all their correspondences).
    pub hypotheses: usize,
}

/// Why no alignment was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AlignError {
    #[error("the object point cloud is empty; nothing to align the mesh to")]
    EmptyCloud,
    #[error("the mesh has no surface area to sample; check that it has triangles")]
    EmptyMesh,
    #[error(
        "none of the {hypotheses} ICP hypotheses converged (each lost its correspondences); check that the mask covers the object and the mesh is the right object"
    )]
    NoConvergence { hypotheses: usize },
}

/// Aligns `mesh` (any frame, any scale) to the partial `cloud` seen from `camera_position`.
/// Deterministic for a seed, whatever the number of threads.
pub fn align(
    mesh: &TriMesh,
    cloud: &PointCloud,
    camera_position: [f64; 3],
    options: &AlignOptions,
) -> Result<Alignment, AlignError> {
    align_in_view(mesh, cloud, camera_position, None, options)
}

/// [`align`], and when `observed` is given, fits are also ranked by how much of their
/// camera-facing surface would lie in space the depth image saw through
/// ([`Alignment::free_space_violation`]). A partial view constrains the scale weakly: a
/// larger mesh whose flatter side matches the cloud fits it as well, but juts out past the
/// silhouette in front of the background the camera saw (measured by the test
/// `generated_meshes_align_to_the_task_views`: the `typical` stand-in of the bottle in the
/// shelf, whose back is invented, fits +53 % large from the cloud alone, −1.4 % with this
/// ranking).
pub fn align_in_view(
    mesh: &TriMesh,
    cloud: &PointCloud,
    camera_position: [f64; 3],
    observed: Option<&ObservedDepth>,
    options: &AlignOptions,
) -> Result<Alignment, AlignError> {
    if cloud.points.is_empty() {
        return Err(AlignError::EmptyCloud);
    }
    // Twice the samples, then the ones outside the mesh: a mesh with hidden inner faces keeps
    // its density on the faces a camera can see.
    let (mut samples, _) = exterior_samples(
        mesh,
        sample_surface(mesh, 2 * options.samples, options.seed),
    );
    samples.truncate(options.samples);
    if samples.len() < MIN_PAIRS {
        return Err(AlignError::EmptyMesh);
    }
    let problem = Problem::new(mesh, &samples, cloud, camera_position, observed, options);
    let shuffled = shuffled(&cloud.points, options.seed);
    let coarse_points = &shuffled[..shuffled.len().min(COARSE_CLOUD_POINTS)];
    let refine_points = &shuffled[..shuffled.len().min(REFINE_CLOUD_POINTS)];

    let coarse_end = options
        .coarse_iterations
        .clamp(1, options.iterations.max(1));
    let coarse: Vec<Option<Fit>> = (0..options.hypotheses)
        .into_par_iter()
        .map(|index| {
            let start = problem.initial_guess(index);
            let world_from_mesh = problem.refine(start, 0..coarse_end, coarse_points)?;
            problem.score(world_from_mesh, coarse_points)
        })
        .collect();
    let usable = coarse.iter().flatten().count();

    let mut ranked: Vec<(usize, Fit)> = coarse
        .into_iter()
        .enumerate()
        .filter_map(|(index, fit)| Some((index, fit?)))
        .collect();
    ranked.sort_by(|a, b| a.1.better_than(&b.1).then(a.0.cmp(&b.0)));
    ranked.truncate((options.hypotheses / 8).max(4));

    let refined: Vec<Fit> = ranked
        .par_iter()
        .filter_map(|(_, fit)| {
            let world_from_mesh = problem.refine(
                fit.world_from_mesh,
                coarse_end..options.iterations,
                refine_points,
            )?;
            problem.score(world_from_mesh, &cloud.points)
        })
        .collect();

    let Some(best) = refined.iter().min_by(|a, b| a.better_than(b)) else {
        return Err(AlignError::NoConvergence {
            hypotheses: options.hypotheses,
        });
    };
    let runner_up_fitness = refined
        .iter()
        .filter(|fit| problem.distinct(&fit.world_from_mesh, &best.world_from_mesh))
        .map(|fit| fit.fitness)
        .fold(0.0, f64::max);
    Ok(Alignment {
        world_from_mesh: best.world_from_mesh,
        fitness: best.fitness,
        rmse: best.rmse,
        free_space_violation: best.free_space,
        runner_up_fitness,
        runner_up_gap: best.fitness - runner_up_fitness,
        hypotheses: usable,
    })
}

#[derive(Debug, Clone, Copy)]
struct Fit {
    world_from_mesh: Similarity,
    fitness: f64,
    rmse: f64,
    free_space: f64,
}

/// Metres in front of the observed depth before a mesh sample counts as in free space: depth
/// noise, pixel rounding at the silhouette and a stand-in's few-percent errors stay below it.
pub const FREE_SPACE_TOLERANCE: f64 = 0.02;

impl Fit {
    /// `Less` when `self` is the better fit: higher fitness less free-space violation, then
    /// lower rmse.
    fn better_than(&self, other: &Fit) -> std::cmp::Ordering {
        let key = |f: &Fit| f.fitness - f.free_space;
        key(other)
            .total_cmp(&key(self))
            .then(self.rmse.total_cmp(&other.rmse))
    }
}

/// What every hypothesis shares.
struct Problem<'a> {
    samples: &'a [SurfacePoint],
    /// The corners of each sample's triangle, in the mesh frame.
    faces: Vec<[[f64; 3]; 3]>,
    /// Centroid of all samples, in the mesh frame: where "the object" is for distinctness.
    mesh_centroid: Vector3<f64>,
    camera: Vector3<f64>,
    cloud_centroid: Vector3<f64>,
    cloud_extent: f64,
    seed: u64,
    iterations: usize,
    inlier_distance: f64,
    /// How far from a cloud point to look for the sample whose face it is matched to.
    search_radius: f64,
    /// Where the rejection distance stops shrinking, metres.
    reject_floor: f64,
    /// What the depth image saw, for the free-space ranking.
    observed: Option<&'a ObservedDepth>,
}

impl<'a> Problem<'a> {
    fn new(
        mesh: &TriMesh,
        samples: &'a [SurfacePoint],
        cloud: &PointCloud,
        camera: [f64; 3],
        observed: Option<&'a ObservedDepth>,
        options: &AlignOptions,
    ) -> Problem<'a> {
        let (cloud_centroid, cloud_extent) = centroid_and_extent(cloud);
        let points: Vec<[f64; 3]> = samples.iter().map(|s| s.point).collect();
        let (mesh_centroid, _) = centroid_and_extent_of(&points);
        // Sampled triangles have valid indices (the sampler skips the others).
        let corner = |i: u32| mesh.vertices.get(i as usize).copied().unwrap_or_default();
        let faces = samples
            .iter()
            .map(|s| {
                let [a, b, c] = mesh
                    .triangles
                    .get(s.triangle as usize)
                    .copied()
                    .unwrap_or_default();
                [corner(a), corner(b), corner(c)]
            })
            .collect();
        Problem {
            samples,
            faces,
            mesh_centroid: mesh_centroid.into(),
            camera: camera.into(),
            cloud_centroid: cloud_centroid.into(),
            cloud_extent,
            seed: options.seed,
            iterations: options.iterations,
            inlier_distance: options.inlier_distance,
            search_radius: START_REJECT_DISTANCE.max(options.inlier_distance),
            reject_floor: options
                .inlier_distance
                .max(REJECT_FLOOR_FRACTION * cloud_extent),
            observed,
        }
    }

    /// Hypothesis `index`: its rotation (a yaw quarter turn for the first four, else uniform),
    /// and the scale and translation that put the part of the mesh facing the camera under that
    /// rotation onto the cloud, size to size and centroid to centroid. Matching the visible part
    /// rather than the whole mesh accounts for the cloud being one side of the object.
    fn initial_guess(&self, index: usize) -> Similarity {
        let mut rng = SplitMix64::for_stream(self.seed, index as u64);
        let (rotation, factor) = if index < 4 {
            let yaw = index as f64 * std::f64::consts::FRAC_PI_2;
            (
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
                1.0,
            )
        } else {
            let rotation = uniform_rotation(&mut rng);
            let (lo, hi) = (SCALE_FACTOR_RANGE.0.ln(), SCALE_FACTOR_RANGE.1.ln());
            (rotation, (lo + rng.next_f64() * (hi - lo)).exp())
        };
        let towards_camera_in_mesh = rotation.inverse() * (self.camera - self.cloud_centroid);
        let facing: Vec<[f64; 3]> = self
            .samples
            .iter()
            .filter(|s| Vector3::from(s.normal).dot(&towards_camera_in_mesh) > 0.0)
            .map(|s| s.point)
            .collect();
        let (visible_centroid, visible_extent) = if facing.len() >= MIN_PAIRS {
            centroid_and_extent_of(&facing)
        } else {
            let all: Vec<[f64; 3]> = self.samples.iter().map(|s| s.point).collect();
            centroid_and_extent_of(&all)
        };
        let scale = if visible_extent > 0.0 && self.cloud_extent > 0.0 {
            self.cloud_extent / visible_extent * factor
        } else {
            factor
        };
        Similarity {
            scale,
            rotation,
            translation: self.cloud_centroid - rotation * Vector3::from(visible_centroid) * scale,
        }
    }

    /// The rejection distance of iteration `k`: geometric from [`START_REJECT_DISTANCE`] down to
    /// the inlier distance, then constant.
    fn reject_distance(&self, k: usize) -> f64 {
        let ramp = (REJECT_RAMP_FRACTION * self.iterations as f64).max(1.0);
        let t = (k as f64 / ramp).min(1.0);
        if self.reject_floor >= START_REJECT_DISTANCE {
            return self.reject_floor;
        }
        START_REJECT_DISTANCE * (self.reject_floor / START_REJECT_DISTANCE).powf(t)
    }

    fn ramp_done(&self, k: usize) -> bool {
        k as f64 >= REJECT_RAMP_FRACTION * self.iterations as f64
    }

    /// ICP iterations `iterations` from `start`; `None` when the fit loses its correspondences.
    fn refine(
        &self,
        start: Similarity,
        iterations: std::ops::Range<usize>,
        cloud: &[[f64; 3]],
    ) -> Option<Similarity> {
        let mut current = start;
        let mut visible = Visible::default();
        let mut source = Vec::with_capacity(cloud.len());
        let mut normals = Vec::with_capacity(cloud.len());
        let mut target = Vec::with_capacity(cloud.len());
        for k in iterations {
            visible.update(self.samples, &current, self.camera);
            if visible.points.len() < MIN_PAIRS {
                return None;
            }
            let tree = KdTree::build(&visible.points);
            let reject = self.reject_distance(k);
            let mesh_from_world = current.inverse();
            source.clear();
            normals.clear();
            target.clear();
            for point in cloud {
                let radius = self.search_radius.max(reject);
                let Some((on_face, sample)) =
                    self.closest_on_surface(&tree, &visible, &mesh_from_world, *point, radius)
                else {
                    continue;
                };
                if squared_distance(current.apply(on_face), *point) <= reject * reject {
                    source.push(on_face);
                    normals.push(self.samples[sample].normal);
                    target.push(*point);
                }
            }
            if source.len() < MIN_PAIRS {
                return None;
            }
            let next = plane_step(&current, &source, &normals, &target)
                .or_else(|| umeyama(&source, &target))?;
            let converged = self.ramp_done(k) && self.small_update(&current, &next);
            current = next;
            if converged {
                break;
            }
        }
        Some(current)
    }

    /// The nearest point of the faces of the few samples nearest to `point_in_world`, in the
    /// mesh frame. One sample's face is not enough: near an edge the nearest sample often lies on
    /// the neighbouring face, and clamping to that face pulls convex shapes smaller.
    fn closest_on_surface(
        &self,
        tree: &KdTree,
        visible: &Visible,
        mesh_from_world: &Similarity,
        point_in_world: [f64; 3],
        radius: f64,
    ) -> Option<([f64; 3], usize)> {
        let point_in_mesh = mesh_from_world.apply(point_in_world);
        let mut best: Option<([f64; 3], f64, usize)> = None;
        for (j, _) in tree.nearest_k_within::<FACE_CANDIDATES>(point_in_world, radius) {
            let Some(&sample) = visible.sample_index.get(j as usize) else {
                break; // fewer candidates than slots
            };
            let on_face = closest_point_on_triangle(point_in_mesh, self.faces[sample]);
            let d2 = squared_distance(on_face, point_in_mesh);
            if best.is_none_or(|(_, b, _)| d2 < b) {
                best = Some((on_face, d2, sample));
            }
        }
        best.map(|(on_face, _, sample)| (on_face, sample))
    }

    fn small_update(&self, before: &Similarity, after: &Similarity) -> bool {
        before.rotation.angle_to(&after.rotation) < CONVERGED_ROTATION
            && (after.scale / before.scale - 1.0).abs() < CONVERGED_SCALE
            && self.position_change(before, after) < CONVERGED_POSITION
    }

    /// How far the mesh centroid lands apart under two fits.
    fn position_change(&self, a: &Similarity, b: &Similarity) -> f64 {
        let centroid = [
            self.mesh_centroid.x,
            self.mesh_centroid.y,
            self.mesh_centroid.z,
        ];
        let (pa, pb) = (
            Vector3::from(a.apply(centroid)),
            Vector3::from(b.apply(centroid)),
        );
        (pa - pb).norm()
    }

    /// Fitness and inlier rmse of a fit against `cloud`.
    fn score(&self, world_from_mesh: Similarity, cloud: &[[f64; 3]]) -> Option<Fit> {
        let mut visible = Visible::default();
        visible.update(self.samples, &world_from_mesh, self.camera);
        let tree = KdTree::build(&visible.points);
        let mesh_from_world = world_from_mesh.inverse();
        let (mut inliers, mut squared_sum) = (0usize, 0.0);
        for point in cloud {
            // Nearby samples find the faces; the distance is to the faces themselves, searched
            // beyond the inlier distance so that faces with no sample that close still count.
            let radius = self.search_radius;
            if let Some((on_face, _)) =
                self.closest_on_surface(&tree, &visible, &mesh_from_world, *point, radius)
            {
                let d2 = squared_distance(world_from_mesh.apply(on_face), *point);
                if d2 <= self.inlier_distance * self.inlier_distance {
                    inliers += 1;
                    squared_sum += d2;
                }
            }
        }
        if inliers == 0 || cloud.is_empty() {
            return None;
        }
        let free_space = self.observed.map_or(0.0, |observed| {
            let (mut decided, mut free) = (0usize, 0usize);
            for point in &visible.points {
                if let Some(in_free) = observed.in_free_space(*point, FREE_SPACE_TOLERANCE) {
                    decided += 1;
                    free += usize::from(in_free);
                }
            }
            if decided == 0 {
                0.0
            } else {
                free as f64 / decided as f64
            }
        });
        Some(Fit {
            world_from_mesh,
            fitness: inliers as f64 / cloud.len() as f64,
            rmse: (squared_sum / inliers as f64).sqrt(),
            free_space,
        })
    }

    fn distinct(&self, a: &Similarity, b: &Similarity) -> bool {
        a.rotation.angle_to(&b.rotation).to_degrees() > DISTINCT_ROTATION_DEG
            || (a.scale / b.scale - 1.0).abs() > DISTINCT_SCALE_RATIO
            || self.position_change(a, b) > DISTINCT_POSITION
    }
}

/// The mesh samples facing the camera under a fit, in the world, reused across iterations.
#[derive(Default)]
struct Visible {
    points: Vec<[f64; 3]>,
    sample_index: Vec<usize>,
}

impl Visible {
    /// Keeps samples whose turned normal points towards the camera: the cloud can only show
    /// that side of the object.
    fn update(
        &mut self,
        samples: &[SurfacePoint],
        world_from_mesh: &Similarity,
        camera: Vector3<f64>,
    ) {
        self.points.clear();
        self.sample_index.clear();
        let rotation = world_from_mesh.rotation.to_rotation_matrix();
        for (index, sample) in samples.iter().enumerate() {
            let point = rotation * Vector3::from(sample.point) * world_from_mesh.scale
                + world_from_mesh.translation;
            let normal = rotation * Vector3::from(sample.normal);
            if (camera - point).dot(&normal) > 0.0 {
                self.points.push([point.x, point.y, point.z]);
                self.sample_index.push(index);
            }
        }
    }
}

/// Weight of the point-to-point term next to the point-to-plane one in [`plane_step`]: enough to
/// hold a fit that slides along a flat face, small enough not to bring back its shrinking.
const POINT_WEIGHT: f64 = 0.05;

/// One Gauss–Newton step (every iteration; Umeyama's closed form only when this one is singular)
/// of point-to-plane ICP with scale (Chen & Medioni 1992, with the scale
/// as a 7th unknown): the small similarity about the targets' centroid m,
/// c ↦ m + (1 + σ)·R(ω)·(c − m) + δ, minimising Σ (n·(c′ − q))² + w·‖c′ − q‖² over the pairs
/// (c = `current` applied to a source point, n its face's normal, q its target).
///
/// Point-to-point updates (Umeyama) pull a partial view's fit smaller: the cloud's edge points
/// match the mesh's edges, which gives the face's extent no push outwards, and with trimming
/// the shrunken fit is self-consistent (the microwave's stopped at −12 % scale after 20
/// iterations). Distances along the normal do not care where on the face a point lands, so the
/// scale converges in a few steps. `None` when the system is singular.
fn plane_step(
    current: &Similarity,
    source: &[[f64; 3]],
    normals: &[[f64; 3]],
    target: &[[f64; 3]],
) -> Option<Similarity> {
    use nalgebra::{SMatrix, SVector};
    let n = source.len();
    if n < 7 {
        return None;
    }
    let m = target
        .iter()
        .map(|q| Vector3::from(*q))
        .sum::<Vector3<f64>>()
        / n as f64;
    let mut a = SMatrix::<f64, 7, 7>::zeros();
    let mut b = SVector::<f64, 7>::zeros();
    let point_row = POINT_WEIGHT.sqrt();
    let mut add = |row: SVector<f64, 7>, residual: f64| {
        a += row * row.transpose();
        b -= row * residual;
    };
    for ((p, normal), q) in source.iter().zip(normals).zip(target) {
        let c = Vector3::from(current.apply(*p));
        let q = Vector3::from(*q);
        let normal = Vector3::from(current.rotate(*normal));
        let d = c - m;
        let e = c - q;
        // Unknowns x = (σ, ω, δ): c′ − q ≈ e + σ·d + ω × d + δ.
        let dxn = d.cross(&normal);
        add(
            SVector::<f64, 7>::from_column_slice(&[
                normal.dot(&d),
                dxn.x,
                dxn.y,
                dxn.z,
                normal.x,
                normal.y,
                normal.z,
            ]),
            normal.dot(&e),
        );
        let rows = [
            [d.x, 0.0, d.z, -d.y, 1.0, 0.0, 0.0],
            [d.y, -d.z, 0.0, d.x, 0.0, 1.0, 0.0],
            [d.z, d.y, -d.x, 0.0, 0.0, 0.0, 1.0],
        ];
        for (k, row) in rows.iter().enumerate() {
            add(
                SVector::<f64, 7>::from_column_slice(row) * point_row,
                e[k] * point_row,
            );
        }
    }
    let x = a.cholesky()?.solve(&b);
    if !x.iter().all(|v| v.is_finite()) || x[0] <= -0.5 {
        return None;
    }
    let rotation = UnitQuaternion::from_scaled_axis(Vector3::new(x[1], x[2], x[3]));
    let scale = 1.0 + x[0];
    let update = Similarity {
        scale,
        rotation,
        translation: m - rotation * m * scale + Vector3::new(x[4], x[5], x[6]),
    };
    Some(update.compose(current))
}

/// Uniform over SO(3) (Shoemake 1992).
fn uniform_rotation(rng: &mut SplitMix64) -> UnitQuaternion<f64> {
    let (u1, u2, u3) = (rng.next_f64(), rng.next_f64(), rng.next_f64());
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        b * (tau * u3).cos(),
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
    ))
}

/// The cloud in a seeded random order (Fisher–Yates), so that any prefix is a random subset.
fn shuffled(points: &[[f64; 3]], seed: u64) -> Vec<[f64; 3]> {
    let mut shuffled = points.to_vec();
    let mut rng = SplitMix64::new(seed ^ 0x5EED_C10D);
    for i in (1..shuffled.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        shuffled.swap(i, j);
    }
    shuffled
}

#[cfg(test)]
#[path = "icp_tests.rs"]
mod tests;
