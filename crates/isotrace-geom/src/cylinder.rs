//! Bounding cylinders: a solid capped cylinder around an axis segment, fitted along the points'
//! principal axis.
//!
//! [`BoundingCylinder::fit`] follows the usual principal-component fit of oriented bounding volumes
//! (as in Gottschalk, Lin and Manocha, "OBBTree", SIGGRAPH 1996, for boxes; Eberly, "Fitting 3D Data
//! with a Cylinder", for cylinders): the axis is the eigenvector of the largest eigenvalue of the
//! points' covariance (cyclic Jacobi, see the crate-private `eigen` module), the segment spans the
//! range of the points' projections on it, and the radius is the largest distance to the axis line.
//! This is a good cylinder, not the minimal one.
//!
//! [`BoundingCylinder::union`] refits to both cylinders' cap rims and then bounds both exactly along
//! the new axis (the extent from the cap disks' exact projections, the radius from each cap center's
//! distance to the axis plus its radius), so it holds both, but it is *not* minimal.
//!
//! Invariants: `radius >= 0`; `start == end` is allowed (a disk of no thickness, axis taken as +z).
//! A fit holds every input point up to rounding (about `1e-12` of the points' coordinate scale).
//!
//! ```
//! use isotrace_geom::{BoundingCylinder, Point3};
//! let points: Vec<Point3> = (0..=10).flat_map(|i| {
//!     let z = i as f64;
//!     [Point3::new(1.0, 0.0, z), Point3::new(-1.0, 0.0, z), Point3::new(0.0, 1.0, z), Point3::new(0.0, -1.0, z)]
//! }).collect();
//! let c = BoundingCylinder::fit(&points).unwrap();
//! assert!((c.length() - 10.0).abs() < 1e-9 && (c.radius - 1.0).abs() < 1e-9);
//! assert!(c.axis().z.abs() > 0.999_999);
//! ```

use crate::eigen::symmetric_eigen;
use crate::sphere::triangle_vertices;
use crate::{Aabb, Point3, Ray, Triangle};
use glam::DVec3;

/// A solid capped cylinder: the points within `radius` of the segment `[start, end]`, measured
/// perpendicular to it, and between the two cap planes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundingCylinder {
    /// The center of the first cap.
    pub start: Point3,
    /// The center of the second cap.
    pub end: Point3,
    /// The radius, `>= 0`.
    pub radius: f64,
}

impl BoundingCylinder {
    /// The cylinder with this axis segment and radius.
    pub const fn new(start: Point3, end: Point3, radius: f64) -> Self {
        Self { start, end, radius }
    }

    /// The unit axis from `start` to `end` (+z when they coincide).
    pub fn axis(&self) -> DVec3 {
        (self.end - self.start).try_normalize().unwrap_or(DVec3::Z)
    }

    /// The length of the axis segment.
    pub fn length(&self) -> f64 {
        self.start.distance(self.end)
    }

    /// The principal-axis cylinder of `points` (see the module page); `None` for no points.
    pub fn fit(points: &[Point3]) -> Option<Self> {
        if points.is_empty() {
            return None;
        }
        let mean = points.iter().copied().sum::<DVec3>() / points.len() as f64;
        let mut covariance = [[0.0; 3]; 3];
        for p in points {
            let d = *p - mean;
            for (i, row) in covariance.iter_mut().enumerate() {
                for (j, entry) in row.iter_mut().enumerate() {
                    *entry += d[i] * d[j];
                }
            }
        }
        let (_, vectors) = symmetric_eigen(covariance);
        let axis = DVec3::from_array(vectors[0]).try_normalize().unwrap_or(DVec3::Z);
        Some(Self::bounding_along(mean, axis, points))
    }

    /// The principal-axis cylinder of every vertex of `triangles`; `None` for no triangles.
    pub fn fit_triangles(triangles: &[Triangle]) -> Option<Self> {
        Self::fit(&triangle_vertices(triangles))
    }

    /// A cylinder holding both (not minimal; see the module page).
    pub fn union(&self, other: &BoundingCylinder) -> BoundingCylinder {
        let mut samples = Vec::with_capacity(36);
        for c in [self, other] {
            samples.extend(c.rim_points(8));
        }
        let fitted = Self::fit(&samples).expect("samples are not empty");
        let axis = fitted.axis();
        let origin = fitted.start;
        let (mut low, mut high, mut radius) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
        for c in [self, other] {
            let cap_normal = c.axis();
            // A disk of radius r and normal n reaches r·√(1 − (n·u)²) past its center along u.
            let reach = c.radius * (1.0 - cap_normal.dot(axis).powi(2)).max(0.0).sqrt();
            for center in [c.start, c.end] {
                let offset = center - origin;
                let s = offset.dot(axis);
                low = low.min(s - reach);
                high = high.max(s + reach);
                radius = radius.max((offset - axis * s).length() + c.radius);
            }
        }
        let union = BoundingCylinder::new(origin + axis * low, origin + axis * high, radius);
        // Rounding in the endpoints can cost an ulp of coverage: grow by a relative hair.
        let scale = samples.iter().fold(0.0f64, |m, p| m.max(p.abs().max_element()));
        union.grown(1e-12 * scale.max(1e-300))
    }

    /// True when `p` lies in the closed solid cylinder.
    pub fn contains(&self, p: Point3) -> bool {
        self.distance_squared_to(p) == 0.0
    }

    /// The squared distance from `p` to the solid cylinder (0 inside); exact.
    pub fn distance_squared_to(&self, p: Point3) -> f64 {
        let (axial, radial) = self.local(p);
        let axial_gap = (-axial).max(axial - self.length()).max(0.0);
        let radial_gap = (radial - self.radius).max(0.0);
        axial_gap * axial_gap + radial_gap * radial_gap
    }

    /// The point of the solid cylinder farthest along `direction` (its support mapping).
    pub fn support(&self, direction: DVec3) -> Point3 {
        let axis = self.axis();
        let along = direction.dot(axis);
        let cap = if along >= 0.0 { self.end } else { self.start };
        // For a direction nearly along the axis the first projection is mostly cancellation noise,
        // which need not be perpendicular; projecting again makes it so (any rim point is then a support).
        let perpendicular = direction - axis * along;
        let perpendicular = perpendicular - axis * perpendicular.dot(axis);
        cap + perpendicular.normalize_or_zero() * self.radius
    }

    /// The exact bounding box (each cap disk reaches `r·√(1 − a_k²)` along axis `k`).
    pub fn bounds(&self) -> Aabb {
        let a = self.axis();
        let reach = (DVec3::ONE - a * a).max(DVec3::ZERO).powf(0.5) * self.radius;
        Aabb::new(self.start.min(self.end) - reach, self.start.max(self.end) + reach)
    }

    /// The range `[t_enter, t_exit]` of ray parameters inside the solid cylinder, clipped to
    /// `[tmin, tmax]`; `None` on a miss or for an invalid ray. Computed in `f64` as the intersection of
    /// the infinite cylinder's interval (a quadratic in the plane perpendicular to the axis) with the
    /// slab between the cap planes.
    pub fn ray_interval(&self, ray: &Ray) -> Option<(f64, f64)> {
        if !ray.is_valid() {
            return None;
        }
        let axis = self.axis();
        let origin = ray.origin.as_dvec3() - self.start;
        let direction = ray.direction.as_dvec3();
        let (mut enter, mut exit) = (f64::from(ray.tmin), f64::from(ray.tmax));
        // Slab between the caps: 0 <= origin·a + t direction·a <= length.
        let (o_axial, d_axial) = (origin.dot(axis), direction.dot(axis));
        if d_axial == 0.0 {
            if o_axial < 0.0 || o_axial > self.length() {
                return None;
            }
        } else {
            let (mut near, mut far) = ((-o_axial) / d_axial, (self.length() - o_axial) / d_axial);
            if near > far {
                std::mem::swap(&mut near, &mut far);
            }
            enter = enter.max(near);
            exit = exit.min(far);
        }
        // Infinite cylinder: |o⊥ + t d⊥|² <= r².
        let o_perp = origin - axis * o_axial;
        let d_perp = direction - axis * d_axial;
        let a = d_perp.length_squared();
        let r2 = self.radius * self.radius;
        if a <= 1e-30 * direction.length_squared() {
            // Parallel to the axis: inside for every t or for none.
            if o_perp.length_squared() > r2 {
                return None;
            }
        } else {
            let (t0, t1) = crate::sphere::ball_roots(o_perp, d_perp, r2)?;
            enter = enter.max(t0);
            exit = exit.min(t1);
        }
        (enter <= exit).then_some((enter, exit))
    }

    /// The axial coordinate (from `start`) and distance to the axis line of `p`.
    fn local(&self, p: Point3) -> (f64, f64) {
        let axis = self.axis();
        let d = p - self.start;
        let axial = d.dot(axis);
        (axial, (d - axis * axial).length())
    }

    /// The cylinder along `axis` through `origin` that bounds `points`: extent from the projections'
    /// range, radius from the largest distance to the axis.
    fn bounding_along(origin: Point3, axis: DVec3, points: &[Point3]) -> Self {
        let (mut low, mut high) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in points {
            let s = (*p - origin).dot(axis);
            low = low.min(s);
            high = high.max(s);
        }
        let mut cylinder = BoundingCylinder::new(origin + axis * low, origin + axis * high, 0.0);
        // The radius is measured from the stored segment (as `contains` will), so it holds every point.
        for p in points {
            cylinder.radius = cylinder.radius.max(cylinder.local(*p).1);
        }
        let scale = points.iter().fold(0.0f64, |m, p| m.max(p.abs().max_element()));
        cylinder.grown(1e-12 * scale.max(1e-300))
    }

    /// This cylinder grown by `margin` in radius and at both ends.
    fn grown(&self, margin: f64) -> Self {
        let axis = self.axis();
        BoundingCylinder::new(self.start - axis * margin, self.end + axis * margin, self.radius + margin)
    }

    /// The two cap centers and `per_cap` points on each cap's rim.
    fn rim_points(&self, per_cap: usize) -> Vec<Point3> {
        let axis = self.axis();
        let (u, v) = axis.any_orthonormal_pair();
        let mut points = vec![self.start, self.end];
        for center in [self.start, self.end] {
            for k in 0..per_cap {
                let angle = std::f64::consts::TAU * k as f64 / per_cap as f64;
                points.push(center + (u * angle.cos() + v * angle.sin()) * self.radius);
            }
        }
        points
    }
}

#[cfg(test)]
mod tests;
