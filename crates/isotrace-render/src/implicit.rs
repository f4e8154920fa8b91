//! Direct ray casting of implicit surfaces (blobby fields, signed-distance shapes and their CSG):
//! segment tracing (Galin et al. 2020, "Segment tracing using local Lipschitz bounds"), the
//! refinement of sphere tracing (Hart 1996, "Sphere tracing: a geometric method for the
//! antialiased ray tracing of implicit surfaces") that bounds each step by the field's slope over
//! only the stretch of ray it may cover, made exact at the surface by a probe and a bracketed
//! refinement.
//!
//! Along the ray, the field is asked for a bound L on `|dφ/dt|` over a candidate segment `[t, t +
//! s]` ([`isotrace_field::Field::directional_slope_bound`], the directional Lipschitz bound of
//! segment tracing: for a blobby field the sum, over only the primitives whose support meets the
//! segment's box (found through the field's spatial index), of each kernel's largest slope over
//! the segment's exact range of distances times the largest cosine between the ray and the
//! direction to the primitive; 1 for distance shapes). No zero of φ lies within `|φ(t)| / L` of
//! `t` on the segment, so:
//! - the ray is clipped to the field's box (outside which φ > 0) and then to where it first meets
//!   the support of a primitive ([`isotrace_field::Field::support_entry`], a walk through the
//!   spatial index): before that φ is constant, and a ray that meets none misses, unevaluated;
//! - the first segment is an eighth of the remaining span (a box around the whole span would
//!   gather the slopes of every primitive along it, a bound far looser than needed);
//! - along a segment whose bound is 0, φ is constant: the march jumps to the next support's
//!   entry without evaluating anything;
//! - if `|φ(t)| / L` reaches past the segment, the whole segment is skipped and the next doubles;
//! - else the march steps `|φ(t)| / L` and the next segment is twice that;
//! - once the step is below the tolerance (`1e-6` of the field's box diagonal), the march probes
//!   one tolerance ahead: a change of sign there brackets a root; no change, and it goes on from
//!   the probe. The root is the secant's zero inside that bracket (far closer than the tolerance
//!   to it, and no evaluation more); a wider bracket is first narrowed by the Illinois method.
//!
//! A field of distance shapes only (no blobby sum; their Booleans and similarities keep the
//! slope at most 1) is marched with the bound 1 over the whole ray, without asking the field, and
//! over-relaxed (Keinert et al. 2014, "Enhanced sphere tracing"): a step of 1.2 times the safe one
//! is kept where the balls |φ| around its two ends cover it, and the first that fails ends the
//! relaxation for that ray.
//! φ is evaluated only where a step needs it: a ray entering the box starts outside the solid.
//! [`Marching::Sphere`] marches with one global Lipschitz constant instead (plain sphere tracing,
//! the baseline segment tracing is measured against).
//!
//! A hit is reported only where φ changes sign (or is exactly 0), so no hit is invented on a ray
//! that merely passes near the surface; a root is missed only inside a feature thinner than the
//! tolerance, which the probe may step across. Rays starting inside the solid find where they leave
//! it. The normal is the normalized gradient (outward, since φ < 0 inside).

use crate::RenderError;
use glam::Vec3;
use isotrace_field::Field;
use isotrace_geom::{Aabb, Point3, Ray, Vector3};

/// The most march iterations a ray may take (a budget against pathological fields, never reached by
/// sound bounds on ordinary scenes).
pub const MAX_STEPS: u32 = 100_000;

/// The over-relaxation factor ω of sphere tracing on distance fields (Keinert et al. 2014). On
/// random rays at the `csg-part` field: 16.6 evaluations a ray without, 15.1 at 1.2, 16.2 at 1.4,
/// 16.9 at 1.6 (a failed try costs an evaluation and ends the relaxation for the ray; trying
/// again after each failure cost more).
const RELAXATION: f64 = 1.2;

/// What a march spent.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MarchCost {
    /// Evaluations of the field (march steps, the probe, the refinement).
    pub evaluations: u32,
    /// Steps: the march's iterations (each takes a slope bound; one along which φ is constant
    /// evaluates nothing) and the refinement's evaluations.
    pub steps: u32,
}

/// The hits of a batch of rays ([`Implicit::intersect_many`]), one entry per ray in each column.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImplicitHits {
    /// The hit distances, `f64::INFINITY` where the ray misses.
    pub t: Vec<f64>,
    /// The unit outward normals at the hits, `[0, 0, 0]` where the ray misses.
    pub normals: Vec<[f64; 3]>,
    /// What each ray's march cost.
    pub costs: Vec<MarchCost>,
}

/// A hit on an implicit surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImplicitHit {
    /// The ray parameter.
    pub t: f64,
    /// The unit outward normal (the normalized gradient).
    pub normal: Vector3,
}

/// How the march bounds its steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Marching {
    /// Segment tracing (Galin et al. 2020): the field's directional slope bound over each step's
    /// candidate segment, through its spatial index.
    #[default]
    Segment,
    /// Plain sphere tracing (Hart 1996): one global Lipschitz constant, the field's slope bound
    /// over its whole box; the baseline segment tracing is measured against.
    Sphere,
}

/// An implicit surface ready for ray casting: a field and a box holding its solid.
#[derive(Clone, Debug, PartialEq)]
pub struct Implicit {
    field: Field,
    bounds: Aabb,
    tolerance: f64,
    marching: Marching,
    global_slope: f64,
    /// Whether the field is made of distance shapes only (no blobby sum): then its slope is at
    /// most 1 everywhere and it is nowhere constant, so the march asks the field for neither.
    distance_only: bool,
}

/// Whether `field` holds no blobby sum.
fn distance_only(field: &Field) -> bool {
    match field {
        Field::Shape(_) => true,
        Field::Blobby(_) => false,
        Field::Csg { a, b, .. } => distance_only(a) && distance_only(b),
        Field::Transformed { child, .. } => distance_only(child),
    }
}

impl Implicit {
    /// The zero set of `field`; refuses a field that does not validate or whose solid is unbounded
    /// or empty.
    pub fn new(field: Field) -> Result<Self, RenderError> {
        field.validate().map_err(|e| RenderError::Shape(format!("implicit surface: {e}")))?;
        field.prepare();
        let bounds = field.surface_bounds(4).ok_or_else(|| {
            RenderError::Shape("implicit surface: its solid is unbounded or empty, so no box holds it".into())
        })?;
        // a margin so that the clipped ray starts strictly outside
        let bounds = bounds.expanded(1e-9 * bounds.diagonal().max(1e-300));
        let tolerance = 1e-6 * bounds.diagonal();
        let global_slope = field.slope_bound(&bounds);
        let distance_only = distance_only(&field);
        Ok(Self { field, bounds, tolerance, marching: Marching::Segment, global_slope, distance_only })
    }

    /// The same surface marched as `marching` says.
    pub fn with_marching(mut self, marching: Marching) -> Self {
        self.marching = marching;
        self
    }

    /// The field.
    pub fn field(&self) -> &Field {
        &self.field
    }

    /// A box holding the solid.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// How the march bounds its steps.
    pub fn marching(&self) -> Marching {
        self.marching
    }

    /// The field's slope bound over the whole box (the constant of plain sphere tracing).
    pub fn global_slope(&self) -> f64 {
        self.global_slope
    }

    /// Whether the field is made of distance shapes only (no blobby sum): its slope is then at
    /// most 1 everywhere and the march over-relaxes its steps.
    pub fn is_distance_only(&self) -> bool {
        self.distance_only
    }

    /// [`Implicit::intersect`] for the rays `ray_at(0) .. ray_at(count - 1)`, on all cores (in chunks
    /// of 64 rays, each ray made when it is cast): per ray its hit distance (`f64::INFINITY` where it
    /// misses), its unit normal (`[0, 0, 0]` where it misses) and its cost.
    pub fn intersect_many(&self, count: usize, ray_at: impl Fn(usize) -> Ray + Sync) -> ImplicitHits {
        use rayon::prelude::*;
        const CHUNK: usize = 64;
        let mut hits = ImplicitHits {
            t: vec![f64::INFINITY; count],
            normals: vec![[0.0; 3]; count],
            costs: vec![MarchCost::default(); count],
        };
        hits.t
            .par_chunks_mut(CHUNK)
            .zip(hits.normals.par_chunks_mut(CHUNK))
            .zip(hits.costs.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(chunk, ((t, normals), costs))| {
                for k in 0..t.len() {
                    let (hit, cost) = self.intersect(&ray_at(chunk * CHUNK + k));
                    costs[k] = cost;
                    if let Some(h) = hit {
                        t[k] = h.t;
                        normals[k] = h.normal.to_array();
                    }
                }
            });
        hits
    }

    /// The nearest zero crossing of φ along `ray` with `t` in `(tmin, tmax]`, and what finding it
    /// cost.
    pub fn intersect(&self, ray: &Ray) -> (Option<ImplicitHit>, MarchCost) {
        let o = Point3::new(ray.origin.x.into(), ray.origin.y.into(), ray.origin.z.into());
        let d = Vector3::new(ray.direction.x.into(), ray.direction.y.into(), ray.direction.z.into());
        if !ray.is_valid() {
            return (None, MarchCost::default());
        }
        let tmin = f64::from(ray.tmin);
        let Some((enter, leave)) = self.bounds.ray_interval(ray) else {
            return (None, MarchCost::default());
        };
        let at = |t: f64| o + t * d;
        let speed = d.length();
        let unit = d / speed;
        // field evaluations, and the march's iterations
        let (mut evals, mut iterations) = (0u32, 0u32);
        let cost = |evaluations: u32, iterations: u32| MarchCost { evaluations, steps: iterations };
        let mut t = enter.max(tmin);
        // φ at t, evaluated only when a step needs it: a ray that starts on the box starts outside
        // (φ > 0 there), and along a segment whose slope bound is 0 φ does not change
        let mut v = None;
        if enter <= tmin {
            let v0 = self.field.value(at(t));
            (evals, iterations) = (1, 1);
            if v0 == 0.0 && t > tmin {
                return (self.hit(at(t), t, d), cost(evals, iterations));
            }
            v = Some(v0);
        }
        let inside = v.is_some_and(|v| v < 0.0);
        // local bounds over candidate segments (segment tracing of a blobby field), or one bound
        // for the whole ray (a distance field, or plain sphere tracing)
        let local = self.marching == Marching::Segment && !self.distance_only;
        // φ is constant until the ray meets the support of some part of the field
        let skip =
            |from: f64| self.field.support_entry(o, unit, from * speed, leave * speed).map(|s| (s / speed).max(from));
        if local {
            match skip(t) {
                Some(entry) => t = entry,
                None => return (None, cost(evals, iterations)),
            }
        }
        // the candidate segment's length in t: the first an eighth of the ray's span in the box (a
        // box of the whole span would gather the slopes of every primitive along it: a step too
        // small and costly); with one bound for the whole ray, no segment to fit it to
        let mut segment = if local { ((leave - t) / 8.0).max(self.tolerance / speed) } else { f64::INFINITY };
        let mut relaxed = self.marching == Marching::Segment && self.distance_only;
        while t < leave && iterations < MAX_STEPS {
            iterations += 1;
            let end = (t + segment).min(leave);
            // the slope along the segment (arc length s = t · speed), per unit of t
            let slope = match self.marching {
                Marching::Segment if self.distance_only => speed,
                Marching::Segment => self.field.directional_slope_bound(o, unit, t * speed, end * speed) * speed,
                Marching::Sphere => self.global_slope * speed,
            };
            if slope == 0.0 {
                // φ is constant along the segment: nothing to evaluate
                match skip(end) {
                    Some(entry) => (t, segment) = (entry, 2.0 * segment),
                    None => return (None, cost(evals, iterations)),
                }
                continue;
            }
            let v_t = match v {
                Some(v) => v,
                None => {
                    let v0 = self.field.value(at(t));
                    evals += 1;
                    if v0 <= 0.0 {
                        // only a box that does not hold the solid gets here: report the point
                        return (self.hit(at(t), t, d), cost(evals, iterations));
                    }
                    v0
                }
            };
            let safe = v_t.abs() / slope;
            let (next, grow) = if safe >= end - t {
                (end, true)
            } else if safe * speed > self.tolerance {
                (t + safe, false)
            } else {
                // within the tolerance of the surface: probe one tolerance ahead
                ((t + self.tolerance / speed).min(leave), false)
            };
            // over-relaxed sphere tracing (Keinert et al. 2014) on distance fields: a step of ω
            // times the safe one, kept where the two ends' balls cover it (then no root lies
            // between) and its end is on the same side; at the first failure the ray goes on
            // with plain steps
            if relaxed && !grow && safe * speed > self.tolerance {
                let far = t + RELAXATION * safe;
                if far < leave {
                    let w = self.field.value(at(far));
                    evals += 1;
                    if ((w < 0.0) == inside && w != 0.0) && (v_t.abs() + w.abs()) / slope >= far - t {
                        (t, v) = (far, Some(w));
                        continue;
                    }
                    relaxed = false;
                }
            }
            let w = self.field.value(at(next));
            evals += 1;
            if (w < 0.0) != inside || w == 0.0 {
                let (root, refinements) = self.refine(&at, (t, v_t), (next, w));
                return (self.hit(at(root), root, d), cost(evals + refinements, iterations + refinements));
            }
            if local {
                segment = if grow { 2.0 * segment } else { (2.0 * (next - t)).max(self.tolerance / speed) };
            }
            (t, v) = (next, Some(w));
        }
        (None, cost(evals, iterations))
    }

    /// The crossing in `[lo, hi]` (φ of one sign at `lo`, of the other or 0 at `hi`; both values
    /// given): while the bracket is wider than the tolerance, the Illinois variant of regula falsi
    /// (Dowell and Jarratt 1971), which keeps the bracket and converges superlinearly; then the
    /// secant's zero between the bracket's ends, which for a bracket of the tolerance (the probe's)
    /// lies far closer than the tolerance to the root, without another evaluation. Returns the root
    /// and the evaluations spent.
    fn refine(&self, at: &impl Fn(f64) -> Point3, (lo, f_lo): (f64, f64), (hi, f_hi): (f64, f64)) -> (f64, u32) {
        let speed = (at(1.0) - at(0.0)).length();
        // (a bracket of one probe, give or take rounding, is refined no further)
        let width = 1.001 * self.tolerance / speed;
        // a and b bracket the root; fa and fb their values (signs differ, or fb == 0); fa is
        // weighted by the Illinois method's halvings in the secant
        let (mut a, mut b) = (lo, hi);
        let (mut fa, mut fb) = (f_lo, f_hi);
        let mut weight = 1.0;
        let mut steps = 0;
        let mut last = 0i8;
        while (b - a).abs() > width && fb != 0.0 && steps < 100 {
            let mut c = b - fb * (b - a) / (fb - weight * fa);
            // fall back to bisection when the secant leaves the bracket or does not move
            if !(c > a.min(b) && c < a.max(b)) {
                c = 0.5 * (a + b);
            }
            let fc = self.field.value(at(c));
            steps += 1;
            if fc == 0.0 {
                return (c, steps);
            }
            if (fc < 0.0) == (fb < 0.0) {
                // c replaces b; halve fa's weight when the same end is kept twice (the Illinois step)
                (b, fb) = (c, fc);
                if last == 1 {
                    weight *= 0.5;
                }
                last = 1;
            } else {
                (a, fa) = (b, fb);
                (b, fb) = (c, fc);
                weight = 1.0;
                last = -1;
            }
        }
        if fb == 0.0 {
            return (b, steps);
        }
        let c = b - fb * (b - a) / (fb - fa);
        (if c > a.min(b) && c < a.max(b) { c } else { 0.5 * (a + b) }, steps)
    }

    fn hit(&self, p: Point3, t: f64, d: Vector3) -> Option<ImplicitHit> {
        let g = self.field.gradient(p);
        let normal = if g.length_squared() > 0.0 && g.is_finite() { g.normalize() } else { -d.normalize() };
        Some(ImplicitHit { t, normal })
    }

    /// [`Implicit::intersect`] in the renderer's single precision: `t` and the normal.
    pub fn intersect_f32(&self, ray: &Ray) -> Option<(f32, Vec3)> {
        let h = self.intersect(ray).0?;
        let t = h.t as f32;
        (t > ray.tmin && t <= ray.tmax).then(|| (t, h.normal.as_vec3()))
    }
}

#[cfg(test)]
mod tests;
