//! A scene-graph hierarchy: instances of objects under transforms, indexed by a top-level BVH over
//! their world-space boxes, tested from the top down (the two-level scheme of Wald, Benthin and
//! Slusallek 2003, "Distributed interactive ray tracing of dynamic scenes", nested to any depth).
//!
//! Anything that answers rays in its own space is [`Traceable`]: a [`MeshAccel`], or a [`Group`] of
//! instances of other traceables, so groups nest (a city of streets of houses, each house one mesh
//! referenced many times). A ray reaching an instance's box is carried into the instance's object
//! space by the inverse transform; the direction is transformed without normalizing, so the ray
//! parameter `t` means the same point in both spaces and hits compare directly. The hit records
//! the path: which instance at every level ([`GroupHit`]), then the object's own hit.
//!
//! Moving an instance ([`Group::set_transform`]) and then [`Group::refit`] updates the top level
//! only; the objects themselves are shared (`Arc`) and never copied.
//!
//! ```
//! use isotrace_accel::{Group, MeshAccel, Ray, Traceable};
//! use glam::{Affine3A, Vec3};
//! use std::sync::Arc;
//! // one triangle in the plane z = 0, instanced twice: moved 5 along x, and moved up 2
//! let triangle = Arc::new(MeshAccel::new(&[Vec3::ZERO, Vec3::X, Vec3::Y], &[[0, 1, 2]], isotrace_accel::StructureKind::default()).unwrap());
//! let group = Group::new(vec![
//!     (triangle.clone(), Affine3A::from_translation(Vec3::new(5.0, 0.0, 0.0))),
//!     (triangle, Affine3A::from_translation(Vec3::new(0.0, 0.0, 2.0))),
//! ])
//! .unwrap();
//! let (t, hit) = group.intersect(&Ray::new(Vec3::new(5.25, 0.25, 10.0), -Vec3::Z)).unwrap();
//! assert_eq!((t, hit.instance, hit.inner.primitive), (10.0, 0, 0));
//! let (t, hit) = group.intersect(&Ray::new(Vec3::new(0.25, 0.25, 10.0), -Vec3::Z)).unwrap();
//! assert_eq!((t, hit.instance), (8.0, 1));
//! ```

use crate::Ray;
use crate::bvh::{Quality, WideBvh};
use crate::error::BuildError;
use crate::mesh::{MeshAccel, MeshHit};
use crate::structure::Accelerator;
use glam::Affine3A;
use isotrace_geom::{Aabb, Point3};
use rayon::prelude::*;
use std::sync::Arc;

/// Something rays can be cast against in its own space: a mesh, or a group of instances.
pub trait Traceable: Send + Sync {
    /// What a hit reports beyond its distance.
    type Hit: Copy + std::fmt::Debug + PartialEq + Send;

    /// The box holding everything, in this object's space.
    fn bounds(&self) -> Aabb;

    /// The nearest hit within the ray's `[tmin, tmax]`: its parameter and what was hit.
    fn intersect(&self, ray: &Ray) -> Option<(f32, Self::Hit)>;

    /// Whether anything is hit within the ray's `[tmin, tmax]`.
    fn occluded(&self, ray: &Ray) -> bool;
}

impl Traceable for MeshAccel {
    type Hit = MeshHit;

    fn bounds(&self) -> Aabb {
        self.bounds().iter().fold(Aabb::EMPTY, |acc, b| acc.union(b))
    }

    fn intersect(&self, ray: &Ray) -> Option<(f32, MeshHit)> {
        MeshAccel::intersect(self, ray).map(|h| (h.t, h))
    }

    fn occluded(&self, ray: &Ray) -> bool {
        MeshAccel::occluded(self, ray)
    }
}

/// What [`Traceable::intersect`] returns for a hit: the ray parameter and the object's hit.
pub type Traced<T> = (f32, <T as Traceable>::Hit);

/// A hit in a [`Group`]: which of its instances, and that object's own hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroupHit<H> {
    /// The instance, an index into the group's instances.
    pub instance: u32,
    /// The hit inside the instance's object (in object space; the same `t`).
    pub inner: H,
}

/// What [`Group::new`] and [`Group::set_transform`] refuse.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GroupError {
    /// A transform has a NaN or infinite entry, or cannot be inverted.
    #[error("instance {instance}: the transform is not finite or not invertible")]
    BadTransform {
        /// The instance.
        instance: usize,
    },
    /// There is no such instance.
    #[error("no instance {instance}; the group has {count}")]
    NoInstance {
        /// The index asked for.
        instance: usize,
        /// The number of instances.
        count: usize,
    },
    /// The top-level structure could not be built.
    #[error(transparent)]
    Build(#[from] BuildError),
}

/// One placed copy of an object.
#[derive(Clone, Debug)]
struct Instance<T> {
    object: Arc<T>,
    to_world: Affine3A,
    to_object: Affine3A,
}

/// Instances of objects of one type under transforms, with a top-level BVH over their world boxes.
#[derive(Clone, Debug)]
pub struct Group<T> {
    instances: Vec<Instance<T>>,
    world_bounds: Vec<Aabb>,
    top: WideBvh,
}

/// The world box of an object box under a transform: the box of its eight transformed corners.
fn transformed_box(b: &Aabb, m: &Affine3A) -> Aabb {
    if b.is_empty() {
        return Aabb::EMPTY;
    }
    // f32 rounding in the transform: widen by a relative margin so the box surely holds the object
    let world = b.transformed(|p| m.transform_point3(p.as_vec3()).as_dvec3());
    world.expanded(1e-6 * world.diagonal().max(world.min.abs().max(world.max.abs()).max_element()))
}

fn checked(instance: usize, to_world: Affine3A) -> Result<Instance<()>, GroupError> {
    let det = to_world.matrix3.determinant();
    if !(to_world.is_finite() && det.is_finite() && det != 0.0) {
        return Err(GroupError::BadTransform { instance });
    }
    let to_object = to_world.inverse();
    if !to_object.is_finite() {
        return Err(GroupError::BadTransform { instance });
    }
    Ok(Instance { object: Arc::new(()), to_world, to_object })
}

impl<T: Traceable> Group<T> {
    /// A group of `(object, object-to-world transform)` instances (objects may repeat). Refuses
    /// transforms that are not finite or not invertible.
    pub fn new(instances: Vec<(Arc<T>, Affine3A)>) -> Result<Self, GroupError> {
        let mut placed = Vec::with_capacity(instances.len());
        for (i, (object, to_world)) in instances.into_iter().enumerate() {
            let Instance { to_world, to_object, .. } = checked(i, to_world)?;
            placed.push(Instance { object, to_world, to_object });
        }
        let mut group = Group { instances: placed, world_bounds: Vec::new(), top: WideBvh::default() };
        group.rebuild()?;
        Ok(group)
    }

    fn rebuild(&mut self) -> Result<(), GroupError> {
        self.world_bounds = self.instances.iter().map(|i| transformed_box(&i.object.bounds(), &i.to_world)).collect();
        // an empty object (no primitives) has an empty box: give it a point box it is never hit in
        let boxes: Vec<Aabb> =
            self.world_bounds.iter().map(|b| if b.is_empty() { Aabb::around(Point3::ZERO, 0.0) } else { *b }).collect();
        let centroids: Vec<Point3> = boxes.iter().map(Aabb::center).collect();
        self.top = WideBvh::build(&boxes, &centroids, Quality::High.into())?;
        Ok(())
    }

    /// The number of instances.
    pub fn len(&self) -> usize {
        self.instances.len()
    }

    /// Whether there are no instances.
    pub fn is_empty(&self) -> bool {
        self.instances.is_empty()
    }

    /// Instance `i`'s world boxes (as the top level holds them).
    pub fn world_bounds(&self) -> &[Aabb] {
        &self.world_bounds
    }

    /// Moves instance `instance` (takes effect at the next [`Group::refit`]).
    pub fn set_transform(&mut self, instance: usize, to_world: Affine3A) -> Result<(), GroupError> {
        let count = self.instances.len();
        let checked = checked(instance, to_world)?;
        let slot = self.instances.get_mut(instance).ok_or(GroupError::NoInstance { instance, count })?;
        slot.to_world = checked.to_world;
        slot.to_object = checked.to_object;
        Ok(())
    }

    /// Recomputes the world boxes and refits the top level (same topology) after instances moved.
    pub fn refit(&mut self) -> Result<(), GroupError> {
        self.world_bounds = self.instances.iter().map(|i| transformed_box(&i.object.bounds(), &i.to_world)).collect();
        let boxes: Vec<Aabb> =
            self.world_bounds.iter().map(|b| if b.is_empty() { Aabb::around(Point3::ZERO, 0.0) } else { *b }).collect();
        let centroids: Vec<Point3> = boxes.iter().map(Aabb::center).collect();
        Accelerator::refit(&mut self.top, &boxes, &centroids)?;
        Ok(())
    }

    /// The ray in instance `i`'s object space (same parameterization).
    fn to_object(&self, i: u32, ray: &Ray) -> Ray {
        let m = &self.instances[i as usize].to_object;
        Ray { origin: m.transform_point3(ray.origin), direction: m.transform_vector3(ray.direction), ..*ray }
    }

    /// The nearest hit of every ray, on all cores, into `out` (the same length).
    ///
    /// # Panics
    /// When `out` and `rays` differ in length.
    pub fn intersect_many(&self, rays: &[Ray], out: &mut [Option<Traced<Self>>]) {
        assert_eq!(rays.len(), out.len(), "one output slot per ray");
        out.par_iter_mut().zip(rays).with_min_len(64).for_each(|(o, r)| *o = self.intersect(r));
    }

    /// The object-to-world transform of instance `i`.
    pub fn transform(&self, i: usize) -> Option<Affine3A> {
        self.instances.get(i).map(|i| i.to_world)
    }
}

impl<T: Traceable> Traceable for Group<T> {
    type Hit = GroupHit<T::Hit>;

    fn bounds(&self) -> Aabb {
        self.world_bounds.iter().fold(Aabb::EMPTY, |acc, b| acc.union(b))
    }

    fn intersect(&self, ray: &Ray) -> Option<(f32, GroupHit<T::Hit>)> {
        let mut best: Option<(f32, GroupHit<T::Hit>)> = None;
        self.top.closest_hit(ray, |i, shrunk| {
            let local = self.to_object(i, shrunk);
            let (t, inner) = self.instances[i as usize].object.intersect(&local)?;
            best = Some((t, GroupHit { instance: i, inner }));
            Some(t)
        })?;
        // the closure recorded the last accepted hit, which is the closest: traversal accepts only
        // hits nearer than the best so far
        best
    }

    fn occluded(&self, ray: &Ray) -> bool {
        self.top
            .any_hit(ray, |i, r| {
                let local = self.to_object(i, r);
                self.instances[i as usize].object.occluded(&local).then_some(r.tmin)
            })
            .is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Quat, Vec3};

    fn cube() -> Arc<MeshAccel> {
        // the unit cube [0, 1]³ as 12 triangles
        let v: Vec<Vec3> =
            (0..8).map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32)).collect();
        let faces = [
            [0, 2, 1],
            [1, 2, 3],
            [4, 5, 6],
            [5, 7, 6],
            [0, 1, 4],
            [1, 5, 4],
            [2, 6, 3],
            [3, 6, 7],
            [0, 4, 2],
            [2, 4, 6],
            [1, 3, 5],
            [3, 7, 5],
        ];
        Arc::new(MeshAccel::new(&v, &faces, Quality::Medium).unwrap())
    }

    #[test]
    fn bad_transforms_are_refused() {
        let flat = Affine3A::from_scale(Vec3::new(1.0, 0.0, 1.0));
        assert_eq!(Group::new(vec![(cube(), flat)]).unwrap_err(), GroupError::BadTransform { instance: 0 });
        let nan = Affine3A::from_translation(Vec3::new(f32::NAN, 0.0, 0.0));
        assert!(Group::new(vec![(cube(), Affine3A::IDENTITY), (cube(), nan)]).is_err());
        let mut g = Group::new(vec![(cube(), Affine3A::IDENTITY)]).unwrap();
        assert!(matches!(
            g.set_transform(3, Affine3A::IDENTITY),
            Err(GroupError::NoInstance { instance: 3, count: 1 })
        ));
        assert!(g.set_transform(0, flat).is_err());
        let empty: Group<MeshAccel> = Group::new(vec![]).unwrap();
        assert!(
            empty.intersect(&Ray::new(Vec3::ZERO, Vec3::X)).is_none()
                && !empty.occluded(&Ray::new(Vec3::ZERO, Vec3::X))
        );
    }

    #[test]
    fn rotated_scaled_instances_hit_where_their_transformed_triangles_are() {
        let m = Affine3A::from_scale_rotation_translation(
            Vec3::splat(2.0),
            Quat::from_rotation_z(0.5),
            Vec3::new(3.0, 1.0, 0.0),
        );
        let g = Group::new(vec![(cube(), m)]).unwrap();
        // a ray aimed at the world position of the cube's center hits, at the distance to its surface
        let center = m.transform_point3(Vec3::splat(0.5));
        let ray = Ray::new(center + Vec3::new(0.0, 0.0, 10.0), -Vec3::Z);
        let (t, hit) = g.intersect(&ray).unwrap();
        assert!((t - (10.0 - 1.0)).abs() < 1e-4, "{t}");
        assert_eq!(hit.instance, 0);
        assert!(g.occluded(&ray));
        assert!(!g.occluded(&Ray::with_range(ray.origin, ray.direction, 0.0, 8.5)));
    }
}
