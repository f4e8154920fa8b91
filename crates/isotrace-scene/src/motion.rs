//! How a scene moves: a tree that mirrors the scene's [`Field`] tree where something is animated
//! (moving blobby primitives, animated transforms) and says "still" for every subtree that is not.
//!
//! [`Motion::apply`] poses an existing field at a time in place: it replaces the primitives of
//! moving blobby leaves ([`isotrace_field::Blobby::set_primitives`]) and the transforms of animated nodes, and
//! leaves still subtrees, and the spatial indices their blobby leaves have built, untouched.

use crate::animation::Track;
use glam::DQuat;
use isotrace_field::{Field, Kernel, Primitive, Transform};
use std::sync::Arc;

/// A node's `translate`, `rotate` (degrees about x, then y, then z) and `scale` over time.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct TransformTrack {
    pub(crate) translate: Track<3>,
    pub(crate) rotate: Track<3>,
    pub(crate) scale: Track<1>,
}

impl TransformTrack {
    /// The transform at time `t`: p_world = translate + R · (scale · p_local), R = R_z · R_y · R_x.
    pub(crate) fn at(&self, t: f64) -> Transform {
        let d = self.rotate.vector_at(t);
        let rotation = DQuat::from_rotation_z(d.z.to_radians())
            * DQuat::from_rotation_y(d.y.to_radians())
            * DQuat::from_rotation_x(d.x.to_radians());
        Transform { translation: self.translate.vector_at(t), rotation, scale: self.scale.number_at(t) }
    }

    /// True when none of the three changes.
    pub(crate) fn is_still(&self) -> bool {
        self.translate.is_still() && self.rotate.is_still() && self.scale.is_still()
    }

    fn tracks(&self) -> [(&[f64], bool); 3] {
        [
            (self.translate.key_times(), self.translate.loops()),
            (self.rotate.key_times(), self.rotate.loops()),
            (self.scale.key_times(), self.scale.loops()),
        ]
    }
}

/// The skeleton of a blobby primitive over time.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum SkeletonTrack {
    /// A ball's center.
    Ball(Track<3>),
    /// A segment's start and end.
    Segment(Track<3>, Track<3>),
}

/// A blobby primitive over time (its kernel does not change).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct PrimitiveTrack {
    pub(crate) skeleton: SkeletonTrack,
    pub(crate) radius: Track<1>,
    pub(crate) strength: Track<1>,
    pub(crate) kernel: Kernel,
}

impl PrimitiveTrack {
    /// The primitive at time `t`.
    pub(crate) fn at(&self, t: f64) -> Primitive {
        let (radius, strength) = (self.radius.number_at(t), self.strength.number_at(t));
        match &self.skeleton {
            SkeletonTrack::Ball(c) => Primitive::ball(c.vector_at(t), radius, strength, self.kernel),
            SkeletonTrack::Segment(a, b) => {
                Primitive::segment(a.vector_at(t), b.vector_at(t), radius, strength, self.kernel)
            }
        }
    }

    /// True when nothing of it changes.
    pub(crate) fn is_still(&self) -> bool {
        let skeleton = match &self.skeleton {
            SkeletonTrack::Ball(c) => c.is_still(),
            SkeletonTrack::Segment(a, b) => a.is_still() && b.is_still(),
        };
        skeleton && self.radius.is_still() && self.strength.is_still()
    }

    fn tracks(&self) -> Vec<(&[f64], bool)> {
        let mut out =
            vec![(self.radius.key_times(), self.radius.loops()), (self.strength.key_times(), self.strength.loops())];
        match &self.skeleton {
            SkeletonTrack::Ball(c) => out.push((c.key_times(), c.loops())),
            SkeletonTrack::Segment(a, b) => out.extend([(a.key_times(), a.loops()), (b.key_times(), b.loops())]),
        }
        out
    }
}

/// The moving parts of a field tree, in the tree's shape.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Motion {
    /// Nothing below moves.
    Still,
    /// A blobby leaf whose primitives move: all of them, in order.
    Blobby(Vec<PrimitiveTrack>),
    /// A Boolean node: the motions of its two operands.
    Csg(Arc<Motion>, Arc<Motion>),
    /// A transformed node whose transform, or whose child, moves (never merged with the child's).
    Transformed(Arc<TransformTrack>, Arc<Motion>),
}

impl Motion {
    /// True when nothing moves.
    pub(crate) fn is_still(&self) -> bool {
        matches!(self, Motion::Still)
    }

    /// A Boolean of two operands' motions (still when both are).
    pub(crate) fn csg(a: Motion, b: Motion) -> Motion {
        if a.is_still() && b.is_still() { Motion::Still } else { Motion::Csg(Arc::new(a), Arc::new(b)) }
    }

    /// Poses `field`, which must have the shape this motion was built for, at time `t`. Returns
    /// false (having changed part of it) when the shapes differ. A moving node that `field` shares
    /// with another field is copied first ([`Arc::make_mut`]); still subtrees stay shared.
    pub(crate) fn apply(&self, t: f64, field: &mut Field) -> bool {
        match (self, field) {
            (Motion::Still, _) => true,
            (Motion::Blobby(tracks), Field::Blobby(blobby)) => {
                blobby.set_primitives(tracks.iter().map(|p| p.at(t)).collect());
                true
            }
            (Motion::Csg(ma, mb), Field::Csg { a, b, .. }) => {
                (ma.is_still() || ma.apply(t, Arc::make_mut(a))) && (mb.is_still() || mb.apply(t, Arc::make_mut(b)))
            }
            (Motion::Transformed(track, child_motion), Field::Transformed { transform, child }) => {
                *transform = track.at(t);
                child_motion.is_still() || child_motion.apply(t, Arc::make_mut(child))
            }
            _ => false,
        }
    }

    /// Whether the scene at t = 1 is the scene at t = 0, and the times of every key.
    pub(crate) fn loops_and_key_times(&self, key_times: &mut Vec<f64>) -> bool {
        let mut loops = true;
        let mut visit = |tracks: &mut dyn Iterator<Item = (&[f64], bool)>| {
            for (times, track_loops) in tracks {
                key_times.extend_from_slice(times);
                loops &= track_loops;
            }
        };
        match self {
            Motion::Still => {}
            Motion::Blobby(primitives) => visit(&mut primitives.iter().flat_map(|p| p.tracks())),
            Motion::Csg(a, b) => {
                loops &= a.loops_and_key_times(key_times);
                loops &= b.loops_and_key_times(key_times);
            }
            Motion::Transformed(track, child) => {
                visit(&mut track.tracks().into_iter());
                loops &= child.loops_and_key_times(key_times);
            }
        }
        loops
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use isotrace_geom::Point3;

    fn orbit() -> Track<3> {
        Track::Orbit { center: [0.0; 3], semi_axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], turns: 1.0 }
    }

    #[test]
    fn apply_moves_primitives_and_transforms() {
        let ball = PrimitiveTrack {
            skeleton: SkeletonTrack::Ball(orbit()),
            radius: Track::Still([1.0]),
            strength: Track::Still([1.0]),
            kernel: Kernel::SoftObject,
        };
        assert!(!ball.is_still());
        let motion = Motion::Blobby(vec![ball.clone()]);
        let mut field = Field::from(isotrace_field::Blobby::from_primitives(0.5, vec![ball.at(0.0)]));
        assert!(motion.apply(0.25, &mut field));
        let Field::Blobby(b) = &field else { panic!() };
        let Primitive { skeleton: isotrace_field::Skeleton::Point(c), .. } = b.primitives()[0] else { panic!() };
        assert!((c - Point3::new(0.0, 1.0, 0.0)).length() < 1e-12);
        // the pose does not fit another tree's shape
        assert!(!motion.apply(0.25, &mut Field::shape(isotrace_field::Shape::Sphere { radius: 1.0 })));

        let spin = TransformTrack {
            translate: Track::Still([0.0; 3]),
            rotate: Track::Orbit { center: [0.0; 3], semi_axes: [[0.0; 3], [0.0, 90.0, 0.0]], turns: 0.25 },
            scale: Track::Still([2.0]),
        };
        let t = spin.at(1.0);
        assert!((t.rotation * glam::DVec3::Z - glam::DVec3::X).length() < 1e-12);
        assert_eq!(t.scale, 2.0);
        let mut keys = Vec::new();
        assert!(!Motion::Transformed(Arc::new(spin), Arc::new(Motion::Still)).loops_and_key_times(&mut keys));
        assert!(motion.loops_and_key_times(&mut keys) && keys.is_empty());
    }
}
