//! Analytic shapes: parallelograms (Mitsuba's `rectangle`), transformed cubes (its `cube`) and
//! spheres, each with a ray test, its bounds, its area and uniform sampling by area (for area
//! lights).
//!
//! A rectangle is the square `[-1, 1]²` of the plane `z = 0`, normal `+z`, under an affine
//! `to_world`; a cube is `[-1, 1]³` under one, normals outward. Normals transform by the inverse
//! transpose, so any invertible affine map is allowed (shears and non-uniform scales included), and
//! a map that mirrors space keeps the normals on the side `to_world` sends `+z` to. Ray parameters
//! are the same in object and world space, since the maps are affine. Sphere hits use the
//! discriminant of Hart's (and Haines et al.'s, *Ray Tracing Gems* ch. 7) form that keeps its
//! precision for a ray far from a small sphere.

use crate::RenderError;
use crate::implicit::Implicit;
use crate::sampling::uniform_sphere;
use crate::trimesh::TriangleMesh;
use glam::{Affine3A, Mat3A, Vec2, Vec3, Vec3A};
use isotrace_geom::{Aabb, Point3, Ray};

/// A hit on a shape: the ray parameter and the unit geometric normal (the shape's outward side,
/// whichever side the ray came from).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeHit {
    /// The ray parameter.
    pub t: f32,
    /// The unit normal there.
    pub normal: Vec3,
}

/// A point sampled on a shape's surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    /// The point.
    pub point: Vec3,
    /// The unit normal there.
    pub normal: Vec3,
}

/// A parallelogram: `center + a·e1 + b·e2` for `a, b` in `[-1, 1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rectangle {
    center: Vec3,
    e1: Vec3,
    e2: Vec3,
    normal: Vec3,
    /// The dual vectors of `e1`, `e2` in the plane: `dot(p - center, f1)` is `a`.
    f1: Vec3,
    f2: Vec3,
    area: f32,
}

/// A parallelogram in the form the small-scene intersector tests eight at a time: center, unit
/// normal and the dual vectors of its half-edges (`dot(p − center, f1)` is the first coordinate,
/// in `[-1, 1]` on the parallelogram).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quad {
    /// The center.
    pub center: Vec3,
    /// The unit normal (the side hits report).
    pub normal: Vec3,
    /// The dual of the first half-edge.
    pub f1: Vec3,
    /// The dual of the second half-edge.
    pub f2: Vec3,
}

impl Quad {
    /// The parallelogram `center + a·e1 + b·e2`, `a, b` in `[-1, 1]`, facing `normal` (unit,
    /// perpendicular to both half-edges).
    fn new(center: Vec3, e1: Vec3, e2: Vec3, normal: Vec3) -> Self {
        let f1 = e2.cross(normal) / e1.dot(e2.cross(normal));
        let f2 = normal.cross(e1) / e2.dot(normal.cross(e1));
        Self { center, normal, f1, f2 }
    }
}

/// `[-1, 1]³` under an affine map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cuboid {
    to_world: Affine3A,
    to_object: Affine3A,
    /// The inverse transpose of `to_world`'s linear part: object normals to world normals.
    normal_matrix: Mat3A,
    /// The areas of the faces across x, y and z (each of the two).
    face_area: [f32; 3],
}

/// A sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// The center.
    pub center: Vec3,
    /// The radius, > 0.
    pub radius: f32,
}

/// A shape: analytic, an implicit surface ray cast directly, or a triangle mesh.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// A parallelogram.
    Rectangle(Rectangle),
    /// A transformed cube.
    Cuboid(Cuboid),
    /// A sphere.
    Sphere(Sphere),
    /// The zero set of a field (see [`Implicit`](crate::Implicit)); it cannot be an area light.
    Implicit(std::sync::Arc<Implicit>),
    /// A triangle mesh (see [`TriangleMesh`](crate::TriangleMesh)).
    Mesh(std::sync::Arc<TriangleMesh>),
}

fn check_affine(to_world: &Affine3A, what: &str) -> Result<f32, RenderError> {
    let det = to_world.matrix3.determinant();
    if !to_world.is_finite() || !det.is_finite() || det == 0.0 {
        return Err(RenderError::Shape(format!("a {what}'s to_world must be finite and invertible")));
    }
    Ok(det)
}

impl Rectangle {
    /// The square `[-1, 1]²` of `z = 0` under `to_world` (Mitsuba's `rectangle`).
    pub fn new(to_world: Affine3A) -> Result<Self, RenderError> {
        let det = check_affine(&to_world, "rectangle")?;
        let center = Vec3::from(to_world.translation);
        let (e1, e2) = (Vec3::from(to_world.matrix3.x_axis), Vec3::from(to_world.matrix3.y_axis));
        let cross = e1.cross(e2);
        if cross.length_squared() == 0.0 || !cross.is_finite() {
            return Err(RenderError::Shape("a rectangle's to_world must not flatten its square".into()));
        }
        let normal = cross.normalize() * det.signum();
        let Quad { f1, f2, .. } = Quad::new(center, e1, e2, normal);
        Ok(Self { center, e1, e2, normal, f1, f2, area: 4.0 * cross.length() })
    }

    /// The unit normal (the side `to_world` sends `+z` to).
    pub fn normal(&self) -> Vec3 {
        self.normal
    }

    /// The rectangle as a [`Quad`].
    pub fn quad(&self) -> Quad {
        Quad { center: self.center, normal: self.normal, f1: self.f1, f2: self.f2 }
    }

    #[inline]
    fn intersect(&self, ray: &Ray) -> Option<ShapeHit> {
        let denom = ray.direction.dot(self.normal);
        let t = (self.center - ray.origin).dot(self.normal) / denom;
        if !(t > ray.tmin && t <= ray.tmax) {
            return None;
        }
        let q = ray.origin + t * ray.direction - self.center;
        let (a, b) = (q.dot(self.f1), q.dot(self.f2));
        (a.abs() <= 1.0 && b.abs() <= 1.0).then_some(ShapeHit { t, normal: self.normal })
    }

    /// The center and the two half-edges: the rectangle is `center + a·e1 + b·e2` for `a, b` in
    /// `[-1, 1]`.
    pub fn frame(&self) -> (Vec3, Vec3, Vec3) {
        (self.center, self.e1, self.e2)
    }

    fn sample(&self, u: Vec2) -> SurfacePoint {
        let p = self.center + (2.0 * u.x - 1.0) * self.e1 + (2.0 * u.y - 1.0) * self.e2;
        SurfacePoint { point: p, normal: self.normal }
    }

    fn bounds(&self) -> Aabb {
        Aabb::from_points(
            [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)]
                .map(|(a, c)| Point3::from((self.center + a * self.e1 + c * self.e2).as_dvec3())),
        )
    }
}

impl Cuboid {
    /// The cube `[-1, 1]³` under `to_world` (Mitsuba's `cube`).
    pub fn new(to_world: Affine3A) -> Result<Self, RenderError> {
        check_affine(&to_world, "cube")?;
        let m = to_world.matrix3;
        let face = |i: Vec3A, j: Vec3A| 4.0 * i.cross(j).length();
        Ok(Self {
            to_world,
            to_object: to_world.inverse(),
            normal_matrix: m.inverse().transpose(),
            face_area: [face(m.y_axis, m.z_axis), face(m.z_axis, m.x_axis), face(m.x_axis, m.y_axis)],
        })
    }

    #[inline]
    fn intersect(&self, ray: &Ray) -> Option<ShapeHit> {
        let o = self.to_object.transform_point3a(ray.origin.into());
        let d = self.to_object.transform_vector3a(ray.direction.into());
        let inv = d.recip();
        let t0 = (Vec3A::splat(-1.0) - o) * inv;
        let t1 = (Vec3A::splat(1.0) - o) * inv;
        let (near, far) = (t0.min(t1), t0.max(t1));
        // an axis-parallel ray on a slab's plane gives NaN there, which constrains nothing
        let clean = |v: Vec3A, fill: f32| Vec3A::select(v.cmpeq(v), v, Vec3A::splat(fill));
        let (near, far) = (clean(near, f32::NEG_INFINITY), clean(far, f32::INFINITY));
        let (tn, tf) = (near.max_element(), far.min_element());
        if tn > tf {
            return None;
        }
        let (t, axis_of, sign) = if tn > ray.tmin {
            (tn, near, -1.0)
        } else if tf > ray.tmin {
            (tf, far, 1.0)
        } else {
            return None;
        };
        if t > ray.tmax {
            return None;
        }
        let axis = if axis_of.x == t {
            0
        } else if axis_of.y == t {
            1
        } else {
            2
        };
        // entering: the face against the direction; leaving: the face along it
        let mut n = Vec3A::ZERO;
        n[axis] = sign * d[axis].signum();
        let world = (self.normal_matrix * n).normalize();
        Some(ShapeHit { t, normal: world.into() })
    }

    fn area(&self) -> f32 {
        2.0 * self.face_area.iter().sum::<f32>()
    }

    /// The map of `[-1, 1]³` onto the cube.
    pub fn to_world(&self) -> Affine3A {
        self.to_world
    }

    /// The slab test's frame: `to_object`'s linear part as rows (`[i][j]`: world axis j's
    /// coefficient in object axis i) and its translation, and the unit outward world normal of
    /// each `+axis` face.
    pub(crate) fn slab_frame(&self) -> ([[f32; 3]; 3], [f32; 3], [Vec3; 3]) {
        let m = self.to_object.matrix3.transpose();
        let rows = [m.x_axis.to_array(), m.y_axis.to_array(), m.z_axis.to_array()];
        let normals = [Vec3A::X, Vec3A::Y, Vec3A::Z].map(|e| Vec3::from((self.normal_matrix * e).normalize()));
        (rows, self.to_object.translation.to_array(), normals)
    }

    /// The six faces as [`Quad`]s with outward normals: across x (the −x face first), y, z.
    pub fn quads(&self) -> [Quad; 6] {
        let m = self.to_world.matrix3;
        let axes = [Vec3::from(m.x_axis), Vec3::from(m.y_axis), Vec3::from(m.z_axis)];
        let center = Vec3::from(self.to_world.translation);
        std::array::from_fn(|face| {
            let (axis, side) = (face / 2, if face % 2 == 0 { -1.0 } else { 1.0 });
            let mut n = Vec3A::ZERO;
            n[axis] = side;
            let normal = Vec3::from((self.normal_matrix * n).normalize());
            Quad::new(center + side * axes[axis], axes[(axis + 1) % 3], axes[(axis + 2) % 3], normal)
        })
    }

    fn sample(&self, u: Vec2, pick: f32) -> SurfacePoint {
        // a face by area, then a point on it
        let total = self.area();
        let mut x = pick * total;
        let mut face = 5;
        for k in 0..6 {
            let a = self.face_area[k / 2];
            if x < a {
                face = k;
                break;
            }
            x -= a;
        }
        let (axis, side) = (face / 2, if face % 2 == 0 { -1.0 } else { 1.0 });
        let mut p = Vec3A::ZERO;
        p[axis] = side;
        p[(axis + 1) % 3] = 2.0 * u.x - 1.0;
        p[(axis + 2) % 3] = 2.0 * u.y - 1.0;
        let mut n = Vec3A::ZERO;
        n[axis] = side;
        SurfacePoint {
            point: self.to_world.transform_point3a(p).into(),
            normal: (self.normal_matrix * n).normalize().into(),
        }
    }

    fn bounds(&self) -> Aabb {
        Aabb::from_points((0..8).map(|k| {
            let corner = Vec3A::new(
                if k & 1 == 0 { -1.0 } else { 1.0 },
                if k & 2 == 0 { -1.0 } else { 1.0 },
                if k & 4 == 0 { -1.0 } else { 1.0 },
            );
            Point3::from(Vec3::from(self.to_world.transform_point3a(corner)).as_dvec3())
        }))
    }
}

impl Sphere {
    /// A sphere of `radius > 0` about `center`.
    pub fn new(center: Vec3, radius: f32) -> Result<Self, RenderError> {
        if !(radius > 0.0 && radius.is_finite() && center.is_finite()) {
            return Err(RenderError::Shape(format!(
                "a sphere needs a finite center and a radius > 0, got {center} and {radius}"
            )));
        }
        Ok(Self { center, radius })
    }

    #[inline]
    fn intersect(&self, ray: &Ray) -> Option<ShapeHit> {
        let f = ray.origin - self.center;
        let a = ray.direction.length_squared();
        let b = -f.dot(ray.direction);
        let c = f.length_squared() - self.radius * self.radius;
        // the squared distance of the center from the line, computed from the foot of the
        // perpendicular (no cancellation of b² against a·c)
        let foot = f + (b / a) * ray.direction;
        let discriminant = self.radius * self.radius - foot.length_squared();
        if discriminant < 0.0 {
            return None;
        }
        let q = b + b.signum() * (a * discriminant).sqrt();
        let (t0, t1) = if q == 0.0 { (0.0, 0.0) } else { (c / q, q / a) };
        let (near, far) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
        let t = if near > ray.tmin { near } else { far };
        if !(t > ray.tmin && t <= ray.tmax) {
            return None;
        }
        let normal = ((ray.origin + t * ray.direction - self.center) / self.radius).normalize();
        Some(ShapeHit { t, normal })
    }

    fn sample(&self, u: Vec2) -> SurfacePoint {
        let n = uniform_sphere(u);
        SurfacePoint { point: self.center + self.radius * n, normal: n }
    }
}

impl Shape {
    /// The nearest hit with `t` in `(tmin, tmax]`.
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray) -> Option<ShapeHit> {
        match self {
            Shape::Rectangle(r) => r.intersect(ray),
            Shape::Cuboid(c) => c.intersect(ray),
            Shape::Sphere(s) => s.intersect(ray),
            Shape::Implicit(f) => f.intersect_f32(ray).map(|(t, normal)| ShapeHit { t, normal }),
            Shape::Mesh(m) => m.intersect(ray),
        }
    }

    /// Whether the shape meets the ray within its range (a shadow ray's any-hit query).
    #[inline(always)]
    pub fn occludes(&self, ray: &Ray) -> bool {
        match self {
            Shape::Mesh(m) => m.occludes(ray),
            other => other.intersect(ray).is_some(),
        }
    }

    /// The surface area (`None` for an implicit surface, whose area is not known in closed form,
    /// and for a mesh of degenerate triangles).
    #[inline(always)]
    pub fn area(&self) -> Option<f32> {
        match self {
            Shape::Rectangle(r) => Some(r.area),
            Shape::Cuboid(c) => Some(c.area()),
            Shape::Sphere(s) => Some(4.0 * std::f32::consts::PI * s.radius * s.radius),
            Shape::Implicit(_) => None,
            Shape::Mesh(m) => m.area(),
        }
    }

    /// A point uniformly distributed over the surface (density `1 / area`), from `u` in `[0, 1)²`
    /// and, for shapes of several faces, `pick` in `[0, 1)`; `None` where [`Shape::area`] is.
    #[inline(always)]
    pub fn sample(&self, u: Vec2, pick: f32) -> Option<SurfacePoint> {
        match self {
            Shape::Rectangle(r) => Some(r.sample(u)),
            Shape::Cuboid(c) => Some(c.sample(u, pick)),
            Shape::Sphere(s) => Some(s.sample(u)),
            Shape::Implicit(_) => None,
            Shape::Mesh(m) => m.sample(u, pick),
        }
    }

    /// A box around the shape.
    pub fn bounds(&self) -> Aabb {
        match self {
            Shape::Rectangle(r) => r.bounds(),
            Shape::Cuboid(c) => c.bounds(),
            Shape::Sphere(s) => {
                let r = f64::from(s.radius);
                Aabb::around(Point3::from(s.center.as_dvec3()), r)
            }
            Shape::Implicit(f) => f.bounds(),
            Shape::Mesh(m) => m.bounds(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Mat3;

    fn affine(rows: [[f32; 4]; 3]) -> Affine3A {
        let m = Mat3::from_cols_array_2d(&[
            [rows[0][0], rows[1][0], rows[2][0]],
            [rows[0][1], rows[1][1], rows[2][1]],
            [rows[0][2], rows[1][2], rows[2][2]],
        ]);
        Affine3A::from_mat3_translation(m, Vec3::new(rows[0][3], rows[1][3], rows[2][3]))
    }

    #[test]
    fn a_rectangle_is_hit_inside_and_missed_outside() {
        // the Cornell box's light: normal down
        let light =
            Rectangle::new(affine([[0.23, 0.0, 0.0, 0.0], [0.0, 0.0, -0.19, 0.99], [0.0, 0.19, 0.0, 0.01]])).unwrap();
        assert!((light.normal() - -Vec3::Y).length() < 1e-6);
        assert!((light.area - 4.0 * 0.23 * 0.19).abs() < 1e-6);
        let shape = Shape::Rectangle(light);
        let hit = shape.intersect(&Ray::new(Vec3::new(0.2, 0.0, 0.15), Vec3::Y)).unwrap();
        assert!((hit.t - 0.99).abs() < 1e-6);
        assert!(shape.intersect(&Ray::new(Vec3::new(0.24, 0.0, 0.0), Vec3::Y)).is_none());
        assert!(shape.intersect(&Ray::new(Vec3::new(0.0, 0.0, 0.21), Vec3::Y)).is_none());
        // samples lie on it
        for i in 0..16 {
            let p = shape.sample(Vec2::new(i as f32 / 16.0, 0.7), 0.0).unwrap();
            let back = shape.intersect(&Ray::new(p.point - Vec3::Y, Vec3::Y)).unwrap();
            assert!((back.t - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn a_cube_has_outward_normals_from_outside_and_inside() {
        let rot = Mat3::from_rotation_y(0.3) * Mat3::from_diagonal(Vec3::new(0.3, 0.6, 0.3));
        let cube = Shape::Cuboid(Cuboid::new(Affine3A::from_mat3_translation(rot, Vec3::new(0.1, -0.4, 0.0))).unwrap());
        let hit = cube.intersect(&Ray::new(Vec3::new(0.1, 3.0, 0.0), -Vec3::Y)).unwrap();
        assert!((hit.t - (3.0 - 0.2)).abs() < 1e-5, "{}", hit.t);
        assert!((hit.normal - Vec3::Y).length() < 1e-5);
        // from inside: the exit face, still outward
        let inside = cube.intersect(&Ray::new(Vec3::new(0.1, -0.4, 0.0), Vec3::Y)).unwrap();
        assert!((inside.t - 0.6).abs() < 1e-5 && (inside.normal - Vec3::Y).length() < 1e-5);
        // area: 2 (0.6·1.2) · 2 + 2 (0.6·0.6) · ... faces of the 0.6 × 1.2 × 0.6 box
        let want = 2.0 * (0.6 * 1.2 + 1.2 * 0.6 + 0.6 * 0.6);
        assert!((cube.area().unwrap() - want).abs() < 1e-5);
        // samples lie on the surface with the outward normal
        for k in 0..60 {
            let p = cube.sample(Vec2::new(0.3, 0.8), k as f32 / 60.0).unwrap();
            let from = p.point + 0.01 * p.normal;
            let h = cube.intersect(&Ray::new(from, -p.normal)).unwrap();
            assert!((h.t - 0.01).abs() < 1e-4 && (h.normal - p.normal).length() < 1e-4, "{k}");
        }
    }

    #[test]
    fn sphere_hits_keep_their_precision_far_away() {
        let s = Shape::Sphere(Sphere::new(Vec3::new(0.0, 0.0, 1e4), 0.01).unwrap());
        let hit = s.intersect(&Ray::new(Vec3::ZERO, Vec3::Z)).unwrap();
        assert!((hit.t - (1e4 - 0.01)).abs() < 2e-3, "{}", hit.t);
        assert!((hit.normal - -Vec3::Z).length() < 1e-3);
        let inside =
            Shape::Sphere(Sphere::new(Vec3::ZERO, 2.0).unwrap()).intersect(&Ray::new(Vec3::ZERO, Vec3::X)).unwrap();
        assert!((inside.t - 2.0).abs() < 1e-6 && (inside.normal - Vec3::X).length() < 1e-6);
        assert!(Sphere::new(Vec3::ZERO, 0.0).is_err());
    }

    #[test]
    fn degenerate_maps_are_refused() {
        assert!(Rectangle::new(Affine3A::from_scale(Vec3::new(1.0, 0.0, 1.0))).is_err());
        assert!(Cuboid::new(Affine3A::from_scale(Vec3::new(1.0, 1.0, 0.0))).is_err());
        assert!(Cuboid::new(Affine3A::from_translation(Vec3::new(f32::NAN, 0.0, 0.0))).is_err());
    }
}
