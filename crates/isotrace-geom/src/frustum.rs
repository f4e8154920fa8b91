//! View frusta and conservative visibility tests of boxes and spheres against them.
//!
//! A [`Frustum`] is the intersection of six closed half-spaces, each a [`Plane`] whose unit normal
//! points inward (`normal · p + offset >= 0` inside). It is made from a perspective camera
//! description ([`Frustum::perspective`]: eye, forward, up, vertical field of view, aspect, near, far)
//! or from six planes directly ([`Frustum::from_planes`]).
//!
//! The tests follow the plane/box "positive and negative vertex" method (Greene, "Detecting
//! Intersection of a Rectangular Solid and a Convex Polyhedron", Graphics Gems IV, 1994; Assarsson
//! and Möller, "Optimized View Frustum Culling Algorithms for Bounding Boxes", JGT 2000): a box is
//! outside when, for some plane, even its corner farthest along the normal is behind it; inside when,
//! for every plane, its nearest corner is in front. Spheres compare the signed center distance with
//! the radius.
//!
//! Semantics: "at least partly visible". [`Visibility::Outside`] is certain (the volume has no point in
//! the frustum). [`Visibility::Inside`] is certain (every point is in the frustum).
//! [`Visibility::Intersecting`] is conservative: it may be returned for a volume that lies outside the
//! frustum near one of its edges or corners (outside two planes' intersection but behind none of them
//! alone), so culling by `!= Outside` never drops a visible volume.
//!
//! ```
//! use isotrace_geom::{Aabb, BoundingSphere, Frustum, Point3, Visibility};
//! let fov = 60f64.to_radians();
//! let frustum = Frustum::perspective(Point3::ZERO, -Point3::Z, Point3::Y, fov, 1.5, 0.1, 100.0).unwrap();
//! assert!(frustum.contains(Point3::new(0.0, 0.0, -10.0)));
//! assert_eq!(frustum.classify_aabb(&Aabb::around(Point3::new(0.0, 0.0, -10.0), 1.0)), Visibility::Inside);
//! assert_eq!(frustum.classify_aabb(&Aabb::around(Point3::new(0.0, 0.0, 10.0), 1.0)), Visibility::Outside);
//! assert_eq!(frustum.classify_sphere(&BoundingSphere::new(Point3::ZERO, 1.0)), Visibility::Intersecting);
//! ```

use crate::{Aabb, BoundingSphere, Point3, Vector3};
use glam::DVec3;

/// The closed half-space `normal · p + offset >= 0`, with a unit `normal`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// The unit normal, pointing into the half-space.
    pub normal: Vector3,
    /// The offset: `-normal · q` for any point `q` on the plane.
    pub offset: f64,
}

impl Plane {
    /// The half-space `normal · p + offset >= 0`, rescaled so that the normal is unit; `None` for a
    /// zero or non-finite normal or a non-finite offset.
    pub fn new(normal: Vector3, offset: f64) -> Option<Self> {
        let length = normal.length();
        if !(length > 0.0 && length.is_finite() && offset.is_finite()) {
            return None;
        }
        Some(Self { normal: normal / length, offset: offset / length })
    }

    /// The half-space through `point` whose inward normal is `normal` (normalized); `None` as for
    /// [`Plane::new`].
    pub fn through(point: Point3, normal: Vector3) -> Option<Self> {
        let unit = normal.try_normalize()?;
        Self::new(unit, -unit.dot(point))
    }

    /// The signed distance from the plane, positive inside.
    pub fn signed_distance(&self, p: Point3) -> f64 {
        self.normal.dot(p) + self.offset
    }
}

/// How much of a volume lies in a frustum (see the module page for what is certain).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Visibility {
    /// Certainly no point inside.
    Outside,
    /// Possibly partly inside (conservative).
    Intersecting,
    /// Certainly every point inside.
    Inside,
}

/// The intersection of six half-spaces: near, far, left, right, bottom, top for a perspective frustum.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frustum {
    /// The six inward-facing planes.
    pub planes: [Plane; 6],
}

impl Frustum {
    /// The frustum of a perspective camera at `eye` looking along `forward` with `up` roughly up,
    /// `vertical_fov` (radians) between the bottom and top planes, `aspect` = width / height, and
    /// clip distances `near` and `far` along `forward`. `None` when the description is degenerate: a
    /// zero or non-finite vector, `up` parallel to `forward`, a field of view outside `(0, π)`, a
    /// non-positive aspect, or not `0 <= near < far`.
    pub fn perspective(
        eye: Point3,
        forward: Vector3,
        up: Vector3,
        vertical_fov: f64,
        aspect: f64,
        near: f64,
        far: f64,
    ) -> Option<Self> {
        if !(eye.is_finite()
            && vertical_fov > 0.0
            && vertical_fov < std::f64::consts::PI
            && aspect > 0.0
            && aspect.is_finite())
        {
            return None;
        }
        if !(near >= 0.0 && near < far) {
            return None;
        }
        let forward = forward.try_normalize()?;
        let right = forward.cross(up).try_normalize()?;
        let true_up = right.cross(forward);
        let half_height = (0.5 * vertical_fov).tan();
        let half_width = half_height * aspect;
        // Each side plane passes through the eye and contains one edge direction of the view pyramid.
        let side = |edge: DVec3, along: DVec3| {
            let normal = along.cross(edge);
            let normal = if normal.dot(forward) < 0.0 { -normal } else { normal };
            Plane::through(eye, normal)
        };
        let far_plane = if far.is_finite() {
            Plane::through(eye + forward * far, -forward)?
        } else {
            // No far clipping: a half-space holding everything (0 · p + 1 >= 0).
            Plane { normal: -forward, offset: f64::INFINITY }
        };
        Some(Self {
            planes: [
                Plane::through(eye + forward * near, forward)?,
                far_plane,
                side(forward - right * half_width, true_up)?,
                side(forward + right * half_width, true_up)?,
                side(forward - true_up * half_height, right)?,
                side(forward + true_up * half_height, right)?,
            ],
        })
    }

    /// The frustum bounded by these six planes (any convex region of six half-spaces, in any order).
    pub const fn from_planes(planes: [Plane; 6]) -> Self {
        Self { planes }
    }

    /// True when `p` lies in the closed frustum.
    pub fn contains(&self, p: Point3) -> bool {
        self.planes.iter().all(|plane| plane.signed_distance(p) >= 0.0)
    }

    /// How much of `aabb` lies in the frustum (conservative; see the module page).
    pub fn classify_aabb(&self, aabb: &Aabb) -> Visibility {
        if aabb.is_empty() {
            return Visibility::Outside;
        }
        let mut inside = true;
        for plane in &self.planes {
            let toward = plane.normal.cmpge(DVec3::ZERO);
            // The corner farthest along the normal ("positive vertex") and the nearest one.
            let farthest = DVec3::select(toward, aabb.max, aabb.min);
            let nearest = DVec3::select(toward, aabb.min, aabb.max);
            if plane.signed_distance(farthest) < 0.0 {
                return Visibility::Outside;
            }
            // Written so that a NaN (an infinite box, 0 · inf) is never called inside, nor culled.
            let nearest_distance = plane.signed_distance(nearest);
            if nearest_distance.is_nan() || nearest_distance < 0.0 {
                inside = false;
            }
        }
        if inside { Visibility::Inside } else { Visibility::Intersecting }
    }

    /// How much of `sphere` lies in the frustum (conservative; see the module page).
    pub fn classify_sphere(&self, sphere: &BoundingSphere) -> Visibility {
        let mut inside = true;
        for plane in &self.planes {
            let distance = plane.signed_distance(sphere.center);
            if distance < -sphere.radius {
                return Visibility::Outside;
            }
            if distance.is_nan() || distance < sphere.radius {
                inside = false;
            }
        }
        if inside { Visibility::Inside } else { Visibility::Intersecting }
    }

    /// A box holding the whole frustum (its corners, where three planes meet inside the others,
    /// enlarged by a relative `1e-9` for rounding), or `None` when the frustum is unbounded (a
    /// plane at infinity, as a perspective frustum without far clip has) or empty.
    pub fn bounding_box(&self) -> Option<Aabb> {
        if self.planes.iter().any(|p| !p.offset.is_finite() || !p.normal.is_finite()) {
            return None;
        }
        // Unbounded exactly when some direction d ≠ 0 has n·d >= 0 for every plane (a recession
        // direction). In 3D such a cone, when not {0}, has an edge on two of the planes
        // (d = ±nᵢ × nⱼ), or the normals span at most a plane.
        let normals: Vec<DVec3> = self.planes.iter().map(|p| p.normal).collect();
        let scale = normals.iter().map(|n| n.length()).fold(0.0, f64::max);
        let mut spans_space = false;
        for i in 0..6 {
            for j in i + 1..6 {
                let d = normals[i].cross(normals[j]);
                if d.length() <= 1e-12 * scale * scale {
                    continue;
                }
                if (0..6).any(|k| normals[k].dot(d).abs() > 1e-12 * d.length() * scale) {
                    spans_space = true;
                }
                for d in [d, -d] {
                    if normals.iter().all(|n| n.dot(d) >= -1e-12 * d.length() * scale) {
                        return None;
                    }
                }
            }
        }
        if !spans_space {
            return None;
        }
        let extent = self.planes.iter().map(|p| p.offset.abs()).fold(1.0, f64::max);
        let mut hull = Aabb::EMPTY;
        for i in 0..6 {
            for j in i + 1..6 {
                for k in j + 1..6 {
                    let (a, b, c) = (self.planes[i], self.planes[j], self.planes[k]);
                    let det = a.normal.dot(b.normal.cross(c.normal));
                    if det.abs() < 1e-12 {
                        continue;
                    }
                    // Cramer's rule for n·p = -offset on the three planes.
                    let p = (b.normal.cross(c.normal) * -a.offset
                        + c.normal.cross(a.normal) * -b.offset
                        + a.normal.cross(b.normal) * -c.offset)
                        / det;
                    if self.planes.iter().all(|q| q.signed_distance(p) >= -1e-9 * extent) {
                        hull = hull.including(p);
                    }
                }
            }
        }
        if hull.is_empty() {
            return None;
        }
        let margin = 1e-9 * extent.max(hull.diagonal());
        Some(hull.expanded(margin))
    }

    /// True unless `aabb` is certainly outside: the culling test.
    pub fn may_see_aabb(&self, aabb: &Aabb) -> bool {
        self.classify_aabb(aabb) != Visibility::Outside
    }

    /// True unless `sphere` is certainly outside: the culling test.
    pub fn may_see_sphere(&self, sphere: &BoundingSphere) -> bool {
        self.classify_sphere(sphere) != Visibility::Outside
    }
}

#[cfg(test)]
mod tests;
