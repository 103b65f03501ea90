//! What one view tells about space, and the mirror planes a single view supports.
//!
//! Every point is classified against the noise-free render of the task's view: in front of the
//! surface the camera saw (free), on the object's seen surface, behind the object (its shadow:
//! unseen, could be object), behind a background surface, or outside the picture. The stand-in
//! keeps the truth where the view observed it and invents the rest from these classes only.

use crate::mesh::{Vec3, add, dot, normalize, scale, sub};
use crate::pose::RigidPose;
use crate::render::{Camera, INTRINSICS, Render, back_project};

/// What the view says about a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Seen {
    /// In front of what the camera saw: empty space, observed.
    Free,
    /// On the object's seen surface (within the tolerance).
    ObjectSurface,
    /// Behind the object's seen surface: never observed, may be object.
    Shadow,
    /// On or behind a background surface.
    Occluded,
    /// Outside the picture or behind the camera.
    Unknown,
}

/// A single view of the object: its render, the camera and where the object stood.
pub struct View<'a> {
    pub camera: Camera,
    pub render: &'a Render,
    pub world_from_object: RigidPose,
    /// Depth tolerance in metres for "on the seen surface".
    pub tolerance: f64,
    /// World height of the surface the object rests on: nothing of it lies below.
    pub support_z: f64,
}

impl View<'_> {
    fn depth_at(&self, u: i64, v: i64) -> Option<(f64, bool)> {
        let (w, h) = (self.render.width as i64, self.render.height as i64);
        if u < 0 || v < 0 || u >= w || v >= h {
            return None;
        }
        let i = (v * w + u) as usize;
        let d = self.render.depth[i];
        Some((if d > 0.0 { d } else { f64::INFINITY }, self.render.mask[i]))
    }

    /// Camera-frame coordinates of an object-frame point.
    fn in_camera(&self, p_object: Vec3) -> Vec3 {
        let p = sub(self.world_from_object.apply(p_object), self.camera.eye);
        let [x, y, z] = self.camera.rotation_columns;
        [dot(x, p), dot(y, p), dot(z, p)]
    }

    pub fn is_below_support(&self, p_object: Vec3) -> bool {
        self.world_from_object.apply(p_object)[2] < self.support_z
    }

    /// The pixel an object-frame point projects to and its depth along the optical axis
    /// (`None` behind the camera).
    fn pixel_of(&self, p_object: Vec3) -> Option<(i64, i64, f64)> {
        let c = self.in_camera(p_object);
        if c[2] <= 1e-6 {
            return None;
        }
        let u = (INTRINSICS.fx * c[0] / c[2] + INTRINSICS.cx).round() as i64;
        let v = (INTRINSICS.fy * c[1] / c[2] + INTRINSICS.cy).round() as i64;
        Some((u, v, c[2]))
    }

    /// The class of an object-frame point. "Free" is decided conservatively: the point must be
    /// in front of the nearest surface of its pixel's 3 × 3 neighbourhood.
    pub fn classify(&self, p_object: Vec3) -> Seen {
        let Some((u, v, z)) = self.pixel_of(p_object) else {
            return Seen::Unknown;
        };
        let Some((depth, on_object)) = self.depth_at(u, v) else {
            return Seen::Unknown;
        };
        let mut nearest = depth;
        let mut object_near = on_object;
        for dv in -1..=1 {
            for du in -1..=1 {
                if let Some((d, m)) = self.depth_at(u + du, v + dv) {
                    nearest = nearest.min(d);
                    object_near |= m;
                }
            }
        }
        if z < nearest - self.tolerance {
            Seen::Free
        } else if (z - depth).abs() <= self.tolerance {
            if on_object {
                Seen::ObjectSurface
            } else {
                Seen::Occluded
            }
        } else if object_near {
            Seen::Shadow
        } else {
            Seen::Occluded
        }
    }

    /// How far behind the seen surface of its pixel a point lies (negative in front).
    pub fn depth_behind(&self, p_object: Vec3) -> f64 {
        let Some((u, v, z)) = self.pixel_of(p_object) else {
            return f64::INFINITY;
        };
        match self.depth_at(u, v) {
            Some((d, _)) if d.is_finite() => z - d,
            _ => f64::INFINITY,
        }
    }

    /// The object's seen surface: every masked pixel with a depth, back-projected into the
    /// object frame (noise-free).
    pub fn seen_points(&self) -> Vec<Vec3> {
        let mut points = Vec::new();
        for v in 0..self.render.height {
            for u in 0..self.render.width {
                let i = (v * self.render.width + u) as usize;
                let d = self.render.depth[i];
                if !self.render.mask[i] || d <= 0.0 {
                    continue;
                }
                let in_camera = back_project(&INTRINSICS, u as f64, v as f64, d);
                points.push(
                    self.world_from_object
                        .inverse_apply(self.camera.world_from_camera(in_camera)),
                );
            }
        }
        points
    }

    /// The camera's optical axis and its right and down axes, in the object frame.
    pub fn camera_axes_in_object(&self) -> [Vec3; 3] {
        self.camera
            .rotation_columns
            .map(|axis| self.world_from_object.inverse_rotate(axis))
    }

    /// World up in the object frame.
    pub fn up_in_object(&self) -> Vec3 {
        self.world_from_object.inverse_rotate([0.0, 0.0, 1.0])
    }
}

/// A mirror plane {p : n · p = offset} in the object frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub normal: Vec3,
    pub offset: f64,
}

impl Plane {
    pub fn reflect(&self, p: Vec3) -> Vec3 {
        let distance = dot(self.normal, p) - self.offset;
        sub(p, scale(self.normal, 2.0 * distance))
    }
}

/// How a candidate plane's reflection of the seen surface lands in the view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneScore {
    pub plane: Plane,
    /// Reflected seen points landing on the seen surface.
    pub matched: f64,
    /// Landing in observed free space or below the support: the plane contradicts the view.
    pub violated: f64,
    /// Landing where the view cannot tell (the object's shadow).
    pub hidden: f64,
}

/// Fraction of reflected points allowed in free space for a plane to count as a symmetry.
pub const MAX_VIOLATION: f64 = 0.02;
/// Fraction of reflected points that must land on the seen surface or in its shadow.
pub const MIN_SUPPORT: f64 = 0.9;
/// At most this many planes are used.
pub const MAX_PLANES: usize = 12;

/// How the reflection of `points` about `plane` lands in the view.
fn score(view: &View, points: &[Vec3], plane: Plane) -> PlaneScore {
    let up = view.up_in_object();
    let (mut matched, mut violated, mut hidden) = (0usize, 0usize, 0usize);
    for &p in points {
        let r = plane.reflect(p);
        if view.is_below_support(add(r, scale(up, view.tolerance))) {
            violated += 1;
            continue;
        }
        match view.classify(r) {
            Seen::Free => violated += 1,
            Seen::ObjectSurface => matched += 1,
            Seen::Shadow => hidden += 1,
            Seen::Occluded | Seen::Unknown => {}
        }
    }
    let n = points.len() as f64;
    PlaneScore {
        plane,
        matched: matched as f64 / n,
        violated: violated as f64 / n,
        hidden: hidden as f64 / n,
    }
}

/// What the plane search minimises: contradictions weigh four times agreement.
fn cost(score: &PlaneScore) -> f64 {
    4.0 * score.violated - score.matched
}

fn is_symmetry(score: &PlaneScore) -> bool {
    score.violated <= MAX_VIOLATION && score.matched + score.hidden >= MIN_SUPPORT
}

fn same_plane(a: &Plane, b: &Plane, angle_deg: f64, offset: f64) -> bool {
    let cos = dot(a.normal, b.normal);
    let sign = if cos >= 0.0 { 1.0 } else { -1.0 };
    cos.abs() > angle_deg.to_radians().cos() && (a.offset - sign * b.offset).abs() < offset
}

/// `normal` turned by `angle` radians about `axis` (both unit, perpendicular).
fn turned(normal: Vec3, axis: Vec3, angle: f64) -> Vec3 {
    let (sin, cos) = angle.sin_cos();
    normalize(add(
        scale(normal, cos),
        scale(crate::mesh::cross(axis, normal), sin),
    ))
}

/// A local pattern search from `start`: the normal turned about two axes and the offset moved,
/// steps halved when no move lowers the cost.
fn refine(view: &View, points: &[Vec3], start: PlaneScore) -> PlaneScore {
    let mut best = start;
    let mut angle = 3f64.to_radians();
    let mut shift = 2.0 * view.tolerance;
    for _ in 0..5 {
        for _ in 0..12 {
            let n = best.plane.normal;
            let helper = if n[0].abs() < 0.9 {
                [1.0, 0.0, 0.0]
            } else {
                [0.0, 1.0, 0.0]
            };
            let a = normalize(crate::mesh::cross(n, helper));
            let b = crate::mesh::cross(n, a);
            let moves = [
                Plane {
                    normal: turned(n, a, angle),
                    offset: best.plane.offset,
                },
                Plane {
                    normal: turned(n, a, -angle),
                    offset: best.plane.offset,
                },
                Plane {
                    normal: turned(n, b, angle),
                    offset: best.plane.offset,
                },
                Plane {
                    normal: turned(n, b, -angle),
                    offset: best.plane.offset,
                },
                Plane {
                    normal: n,
                    offset: best.plane.offset + shift,
                },
                Plane {
                    normal: n,
                    offset: best.plane.offset - shift,
                },
            ];
            let candidate = moves
                .into_iter()
                .map(|plane| score(view, points, plane))
                .min_by(|x, y| cost(x).total_cmp(&cost(y)));
            match candidate {
                Some(c) if cost(&c) < cost(&best) - 1e-12 => best = c,
                _ => break,
            }
        }
        angle *= 0.5;
        shift *= 0.5;
    }
    best
}

/// Seeds refined by [`refine`].
const SEEDS: usize = 40;

/// The mirror planes the view supports, best first. A coarse search over 240 normal
/// directions (a Fibonacci half-sphere) and 48 offsets spanning the seen points picks the 40
/// lowest-cost distinct planes; each is refined by a local pattern search. A refined plane is
/// kept when its reflection of the seen surface contradicts the view (lands in observed free
/// space or under the support) for at most [`MAX_VIOLATION`] of the points and lands on the
/// surface or in its shadow for at least [`MIN_SUPPORT`]; kept planes are ranked by the share
/// that lands on the seen surface, near-duplicates (normals within 8°, offsets within 3
/// tolerances) dropped.
pub fn symmetry_planes(view: &View, seen: &[Vec3]) -> Vec<PlaneScore> {
    let stride = (seen.len() / 1500).max(1);
    let points: Vec<Vec3> = seen.iter().step_by(stride).copied().collect();
    if points.len() < 16 {
        return Vec::new();
    }
    let directions = 240;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut coarse = Vec::new();
    for d in 0..directions {
        // Half of a Fibonacci sphere: z from 1 down to just above 0.
        let z = 1.0 - (d as f64 + 0.5) / directions as f64;
        let r = (1.0 - z * z).sqrt();
        let angle = golden * d as f64;
        let normal = normalize([r * angle.cos(), r * angle.sin(), z]);
        let projections: Vec<f64> = points.iter().map(|&p| dot(normal, p)).collect();
        let lo = projections.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = projections
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        for o in 0..48 {
            let offset = lo + (hi - lo) * (o as f64 + 0.5) / 48.0;
            let s = score(view, &points, Plane { normal, offset });
            if s.matched + s.hidden >= 0.5 {
                coarse.push(s);
            }
        }
    }
    coarse.sort_by(|a, b| cost(a).total_cmp(&cost(b)));
    let seeds = first_distinct(coarse, 10.0, 6.0 * view.tolerance, SEEDS);
    let mut refined: Vec<PlaneScore> = seeds
        .into_iter()
        .map(|s| refine(view, &points, s))
        .filter(|s| is_symmetry(s) && (s.matched >= MIN_TILTED_MATCH || vertical(view, s)))
        .collect();
    refined.sort_by(|a, b| {
        b.matched
            .total_cmp(&a.matched)
            .then(a.violated.total_cmp(&b.violated))
    });
    first_distinct(refined, 8.0, 3.0 * view.tolerance, MAX_PLANES)
}

/// A plane tilted more than [`VERTICAL_DEG`] from vertical is kept only when at least this share
/// of the seen points' mirror images land back on the seen surface. Image-to-3D models invent the
/// back as a mirror of the front about a vertical plane; a tilted plane whose mirror images of
/// the seen side all land in the unseen part (1 % matched, tilted 45-60°, facing the camera) is no
/// evidence of a symmetry, and carving with it emptied the invented base of the bottles, which
/// then stood on a quarter of their footprint. A lying can's tilted planes through its axis map
/// 24-98 % of its seen side onto itself and stay.
const MIN_TILTED_MATCH: f64 = 0.05;

/// Within this many degrees of vertical, a plane is the mirror a model would guess.
const VERTICAL_DEG: f64 = 5.0;

/// Whether the plane is vertical in the world within [`VERTICAL_DEG`].
fn vertical(view: &View, s: &PlaneScore) -> bool {
    dot(s.plane.normal, normalize(view.up_in_object())).abs() <= VERTICAL_DEG.to_radians().sin()
}

/// The first `limit` of `ranked` (best first) that are not the same plane as an earlier kept one
/// (normals within `degrees`, offsets within `offset`).
fn first_distinct(
    ranked: Vec<PlaneScore>,
    degrees: f64,
    offset: f64,
    limit: usize,
) -> Vec<PlaneScore> {
    let mut kept: Vec<PlaneScore> = Vec::new();
    for s in ranked {
        if !kept
            .iter()
            .any(|k| same_plane(&k.plane, &s.plane, degrees, offset))
        {
            kept.push(s);
        }
        if kept.len() == limit {
            break;
        }
    }
    kept
}
