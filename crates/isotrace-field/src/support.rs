//! The supports of a blobby field's primitives indexed by any acceleration structure of
//! `isotrace-accel` ([`SupportIndex`]), for the queries along rays that direct rendering needs: which
//! primitives can contribute anywhere on a segment of a ray (Galin et al. 2020, "Segment tracing using
//! local Lipschitz bounds", bound the field on a segment by those alone), and which meet a box.
//!
//! The structure is built from the support boxes and the skeletons' centers, as every structure is
//! (from bounds and centroids only). A segment query traverses it with the segment as the ray's
//! range and keeps the primitives whose support region, a ball or a capsule of the kernel's support
//! radius about the skeleton, comes within reach of the segment (exactly: the distance between the
//! segment and the skeleton in `f64`), each once, in increasing order.
//!
//! Point evaluation goes through the uniform grid of `isotrace-accel` in its own form
//! ([`crate::index`]): cells of half the median support radius, refined by the exact distance to
//! each skeleton, with packed copies of each cell's primitives for streaming.
//!
//! ```
//! use isotrace_accel::{Ray, StructureKind};
//! use isotrace_field::{Blobby, Kernel};
//! use isotrace_geom::Point3;
//! use glam::Vec3;
//! let mut f = Blobby::new(0.5);
//! f.add_ball(Point3::new(0.0, 0.0, 0.0), 1.0, 1.0, Kernel::SoftObject);
//! f.add_ball(Point3::new(5.0, 0.0, 0.0), 1.0, 1.0, Kernel::SoftObject);
//! let index = f.support_index(StructureKind::default()).unwrap();
//! let mut near = Vec::new();
//! // a ray along x from -3: within t in [0, 4] it reaches only the first ball's support
//! index.along(&Ray::with_range(Vec3::new(-3.0, 0.0, 0.0), Vec3::X, 0.0, 4.0), &mut near);
//! assert_eq!(near, vec![0]);
//! index.along(&Ray::with_range(Vec3::new(-3.0, 0.0, 0.0), Vec3::X, 0.0, 20.0), &mut near);
//! assert_eq!(near, vec![0, 1]);
//! ```

use crate::{Blobby, Primitive, Skeleton};
use isotrace_accel::{Accelerator, AnyStructure, BuildError, Ray, StructureKind};
use isotrace_geom::{Aabb, Point3};

/// A blobby field's primitive supports under an acceleration structure (see the module page).
#[derive(Debug)]
pub struct SupportIndex {
    structure: AnyStructure,
    bounds: Vec<Aabb>,
    /// Per primitive: its skeleton and support radius.
    reach: Vec<(Skeleton, f64)>,
}

/// The squared distance between the segments `p0 p1` and `q0 q1` (Ericson, "Real-Time Collision
/// Detection", 5.1.9), degenerate segments included. A segment counts as a point when its squared
/// length is below `f64::EPSILON` of the squared lengths involved, not of 1 (Ericson's absolute
/// epsilon made every segment shorter than 1.5e-8 a point, wrong by its length for skeletons of
/// that size).
fn segment_segment_distance_squared(p0: Point3, p1: Point3, q0: Point3, q1: Point3) -> f64 {
    let (d1, d2, r) = (p1 - p0, q1 - q0, p0 - q0);
    let (a, e, f) = (d1.length_squared(), d2.length_squared(), d2.dot(r));
    let point = f64::EPSILON * (a + e + r.length_squared());
    let (s, t) = if a <= point && e <= point {
        (0.0, 0.0)
    } else if a <= point {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(r);
        if e <= point {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let mut s = if denom > 0.0 { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    ((p0 + d1 * s) - (q0 + d2 * t)).length_squared()
}

impl SupportIndex {
    /// Builds structure `kind` over the supports of `primitives`.
    pub fn new(primitives: &[Primitive], kind: StructureKind) -> Result<Self, BuildError> {
        let bounds: Vec<Aabb> = primitives.iter().map(Primitive::support_bounds).collect();
        let centroids: Vec<Point3> = primitives.iter().map(|p| p.skeleton.bounds().center()).collect();
        let structure = AnyStructure::build(kind, &bounds, &centroids)?;
        let reach = primitives.iter().map(|p| (p.skeleton, p.kernel.support_radius(p.radius))).collect();
        Ok(Self { structure, bounds, reach })
    }

    /// The structure (for its statistics or its own queries over [`SupportIndex::bounds`]).
    pub fn structure(&self) -> &AnyStructure {
        &self.structure
    }

    /// The support boxes the structure was built over, by primitive.
    pub fn bounds(&self) -> &[Aabb] {
        &self.bounds
    }

    /// Replaces `out` with every primitive whose support region meets the segment of `ray` over
    /// its `[tmin, tmax]`, each once, in increasing order (an invalid or infinite ray: only by box,
    /// see the module page).
    pub fn along(&self, ray: &Ray, out: &mut Vec<u32>) {
        out.clear();
        let segment = ray.tmax.is_finite().then(|| (ray.at(ray.tmin).as_dvec3(), ray.at(ray.tmax).as_dvec3()));
        // every primitive whose box the ray meets is offered; none is a "hit", so all are visited
        self.structure.closest_hit(ray, |prim, _| {
            let (skeleton, reach) = self.reach[prim as usize];
            let close = match segment {
                Some((a, b)) => {
                    let (s0, s1) = match skeleton {
                        Skeleton::Point(c) => (c, c),
                        Skeleton::Segment(s, e) => (s, e),
                    };
                    segment_segment_distance_squared(a, b, s0, s1) <= reach * reach
                }
                // a half-line: the box test of the traversal (conservative)
                None => self.bounds[prim as usize].ray_interval(ray).is_some(),
            };
            if close {
                out.push(prim);
            }
            None
        });
        out.sort_unstable();
        out.dedup();
    }

    /// Replaces `out` with every primitive whose support box meets `query`, each once, in increasing order.
    pub fn in_box(&self, query: &Aabb, out: &mut Vec<u32>) {
        out.clear();
        self.structure.for_each_overlapping(&self.bounds, query, |p| out.push(p));
        out.sort_unstable();
        out.dedup();
    }
}

impl Blobby {
    /// Its primitives' supports under acceleration structure `kind` (see [`SupportIndex`]), for
    /// queries along rays and boxes; built anew on each call, as the field may change in between.
    pub fn support_index(&self, kind: StructureKind) -> Result<SupportIndex, BuildError> {
        SupportIndex::new(self.primitives(), kind)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Kernel;

    /// SplitMix64 in [0, 1).
    fn unit(state: &mut u64) -> f64 {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn segment_queries_agree_with_dense_sampling_on_every_structure() {
        let mut s = 7u64;
        let point = |s: &mut u64| Point3::new(unit(s) * 8.0 - 4.0, unit(s) * 8.0 - 4.0, unit(s) * 8.0 - 4.0);
        let mut f = Blobby::new(0.5);
        for i in 0..60 {
            let (a, r) = (point(&mut s), 0.2 + unit(&mut s) * 0.6);
            if i % 3 == 0 {
                let b = a + (point(&mut s) - a) * 0.2;
                f.add_segment(a, b, r, 1.0, Kernel::Metaball);
            } else {
                f.add_ball(a, r, 1.0, if i % 2 == 0 { Kernel::SoftObject } else { Kernel::Cubic });
            }
        }
        let rays: Vec<Ray> = (0..200)
            .map(|_| {
                let o = point(&mut s).as_vec3() * 1.5;
                let d = (point(&mut s).as_vec3() - o).normalize();
                Ray::with_range(o, d, (unit(&mut s) * 2.0) as f32, (2.0 + unit(&mut s) * 10.0) as f32)
            })
            .collect();
        for name in StructureKind::NAMES {
            let index = f.support_index(name.parse().unwrap()).unwrap();
            let mut got = Vec::new();
            for ray in &rays {
                index.along(ray, &mut got);
                // brute force: the support (a ball or capsule) reached by a dense sampling of the segment,
                // or by the exact distance (a sampled point may just miss a grazed support)
                for (p, prim) in f.primitives().iter().enumerate() {
                    let reach = prim.kernel.support_radius(prim.radius);
                    let n = 500;
                    let sampled = (0..=n).any(|k| {
                        let t = ray.tmin + (ray.tmax - ray.tmin) * k as f32 / n as f32;
                        prim.skeleton.distance_squared(ray.at(t).as_dvec3()) < reach * reach * (1.0 - 1e-9)
                    });
                    let listed = got.binary_search(&(p as u32)).is_ok();
                    assert!(!sampled || listed, "{name}: primitive {p} reaches the segment but is not listed");
                    if listed {
                        // listed: within reach (to rounding) somewhere on the segment
                        let close = (0..=n).any(|k| {
                            let t = ray.tmin + (ray.tmax - ray.tmin) * k as f32 / n as f32;
                            prim.skeleton.distance_squared(ray.at(t).as_dvec3()).sqrt()
                                <= reach + 0.01 * (ray.tmax - ray.tmin) as f64
                        });
                        assert!(close, "{name}: primitive {p} is listed but out of reach");
                    }
                }
            }
            // box queries against brute force
            let query = Aabb::new(Point3::splat(-1.0), Point3::splat(1.5));
            index.in_box(&query, &mut got);
            let want: Vec<u32> = (0..f.primitives().len() as u32)
                .filter(|&p| f.primitives()[p as usize].support_bounds().overlaps(&query))
                .collect();
            assert_eq!(got, want, "{name}");
        }
    }

    #[test]
    fn segment_distance_matches_sampling() {
        let mut s = 3u64;
        for case in 0..500 {
            let mut p = || Point3::new(unit(&mut s) * 4.0 - 2.0, unit(&mut s) * 4.0 - 2.0, unit(&mut s) * 4.0 - 2.0);
            let (a, b, c) = (p(), p(), p());
            let d = if case % 5 == 0 { c } else { p() };
            let exact = segment_segment_distance_squared(a, b, c, d).sqrt();
            let n = 300;
            let mut sampled = f64::INFINITY;
            for i in 0..=n {
                for j in 0..=n {
                    let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                    sampled = sampled.min(((a + (b - a) * u) - (c + (d - c) * v)).length());
                }
            }
            assert!(exact <= sampled + 1e-12 && sampled - exact < 0.03, "case {case}: {exact} vs {sampled}");
            // the same configuration shrunk to 1e-9 or grown to 1e9 gives the distance scaled alike
            for scale in [1e-9, 1e9] {
                let scaled = segment_segment_distance_squared(a * scale, b * scale, c * scale, d * scale).sqrt();
                assert!((scaled / scale - exact).abs() <= 1e-9 * (1.0 + exact), "case {case} × {scale:e}: {scaled}");
            }
        }
    }
}
