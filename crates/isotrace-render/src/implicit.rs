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
//!   gather the slopes of every primitive along it: 4.5× slower on `trace1001`);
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
//! the baseline of `trace1001`).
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
mod tests {
    use super::*;
    use isotrace_field::{Blobby, Kernel, Shape, Transform};

    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.next()
        }
    }

    /// The reference: φ sampled at `n` points along the clipped ray, the first change of sign
    /// bisected (in f64).
    fn dense(field: &Field, bounds: &Aabb, ray: &Ray, n: usize) -> Option<f64> {
        let (a, b) = bounds.ray_interval(ray)?;
        let (o, d) = (ray.origin.as_dvec3(), ray.direction.as_dvec3());
        let at = |t: f64| field.value(o + t * d);
        let inside = at(a) < 0.0;
        let mut prev = a;
        for k in 1..=n {
            let t = a + (b - a) * k as f64 / n as f64;
            if (at(t) < 0.0) != inside {
                let (mut lo, mut hi) = (prev, t);
                for _ in 0..100 {
                    let mid = 0.5 * (lo + hi);
                    if (at(mid) < 0.0) == inside { lo = mid } else { hi = mid }
                }
                return Some(0.5 * (lo + hi));
            }
            prev = t;
        }
        None
    }

    fn random_blobs(rng: &mut Lcg, count: usize) -> Field {
        let mut blobby = Blobby::new(0.5);
        for _ in 0..count {
            let c = Point3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
            let kernel = [Kernel::SoftObject, Kernel::Metaball, Kernel::Cubic][(rng.next() * 3.0) as usize % 3];
            blobby.add_ball(c, rng.range(0.3, 0.8), 1.0, kernel);
        }
        Field::Blobby(blobby)
    }

    /// Both marchings find the same hits as the reference (the shared test base of the ray
    /// casters).
    #[test]
    fn hits_agree_with_dense_sampling_on_random_blob_scenes() {
        for marching in [Marching::Segment, Marching::Sphere] {
            agree_with_dense_sampling(marching);
        }
    }

    fn agree_with_dense_sampling(marching: Marching) {
        let mut rng = Lcg(5);
        let (mut hits, mut rays) = (0, 0);
        for scene in 0..12 {
            let field = random_blobs(&mut rng, 3 + scene);
            let surface = Implicit::new(field.clone()).unwrap().with_marching(marching);
            let bounds = surface.bounds();
            for _ in 0..150 {
                let o =
                    Vec3::new(rng.range(-3.0, 3.0) as f32, rng.range(-3.0, 3.0) as f32, rng.range(-3.0, 3.0) as f32);
                let target =
                    Vec3::new(rng.range(-1.2, 1.2) as f32, rng.range(-1.2, 1.2) as f32, rng.range(-1.2, 1.2) as f32);
                let ray = Ray::new(o, target - o);
                let want = dense(&field, &bounds, &ray, 20_000);
                let (got, _) = surface.intersect(&ray);
                rays += 1;
                match (want, got) {
                    (None, None) => {}
                    (Some(w), Some(g)) => {
                        assert!(
                            (w - g.t).abs() <= 1e-5 * w.abs().max(1.0),
                            "{marching:?}, scene {scene}: {w} vs {}",
                            g.t
                        );
                        let p = ray.origin.as_dvec3() + g.t * ray.direction.as_dvec3();
                        assert!(field.value(p).abs() < 1e-6, "φ = {} at the hit", field.value(p));
                        hits += 1;
                    }
                    (w, g) => panic!("{marching:?}, scene {scene}, ray {ray:?}: dense sampling {w:?}, marching {g:?}"),
                }
            }
        }
        assert!(hits > rays / 4, "{hits} of {rays}");
    }

    #[test]
    fn grazing_rays_are_neither_missed_nor_invented() {
        // a sphere SDF of radius 1: a ray at distance h from the center hits iff h < 1
        let surface = Implicit::new(Field::shape(Shape::Sphere { radius: 1.0 })).unwrap();
        for &h in &[0.0, 0.5, 0.99, 0.9999, 0.999_999, 1.000_001, 1.0001, 1.01, 1.5] {
            for k in 0..8 {
                let angle = k as f64 * 0.7;
                let side = Vector3::new(angle.cos(), angle.sin(), 0.0);
                let o = (side * h + Vector3::new(0.0, 0.0, 4.0)).as_vec3();
                let ray = Ray::new(o, -Vec3::Z);
                let (hit, cost) = surface.intersect(&ray);
                let steps = cost.steps;
                let expected = h < 1.0;
                assert_eq!(hit.is_some(), expected, "h = {h}, k = {k}");
                if let Some(hit) = hit {
                    let want = 4.0 - (1.0 - h * h).sqrt();
                    // the f32 origin rounds h, which moves a grazing hit along the ray by about
                    // δh / √(1 − h²)
                    let slack = 1e-6 + 1e-7 / (1.0 - h * h).max(1e-12).sqrt();
                    assert!((hit.t - want).abs() < slack, "h {h}: {} vs {want}", hit.t);
                    assert!((hit.normal.length() - 1.0).abs() < 1e-9);
                }
                // a ray within the tolerance of the surface walks it a tolerance at a time
                assert!(steps < 10_000, "h = {h}: {steps} steps");
                if (h - 1.0f64).abs() > 0.01 {
                    assert!(steps < 200, "h = {h}: {steps} steps");
                }
            }
        }
    }

    /// Where φ crosses 0 going from `center` along +x (bisection; φ < 0 at the center).
    fn surface_radius(field: &Field, center: Point3) -> f64 {
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if field.value(center + Vector3::new(mid, 0.0, 0.0)) < 0.0 { lo = mid } else { hi = mid }
        }
        0.5 * (lo + hi)
    }

    #[test]
    fn grazing_rays_on_a_blob_both_marchings() {
        // one ball of a blobby field: its surface is the sphere where the kernel falls to the
        // threshold, at a radius found here by bisection along a radius
        for kernel in [Kernel::Cubic, Kernel::Metaball, Kernel::SoftObject] {
            let mut blobby = Blobby::new(0.5);
            blobby.add_ball(Point3::ZERO, 1.0, 1.0, kernel);
            let field = Field::Blobby(blobby);
            let r = surface_radius(&field, Point3::ZERO);
            for marching in [Marching::Segment, Marching::Sphere] {
                let surface = Implicit::new(field.clone()).unwrap().with_marching(marching);
                for &f in &[0.0, 0.5, 0.99, 0.9999, 1.0001, 1.01, 1.5] {
                    let h = f * r;
                    let ray = Ray::new(Vec3::new(h as f32, 0.0, 4.0), -Vec3::Z);
                    let (hit, cost) = surface.intersect(&ray);
                    assert_eq!(hit.is_some(), f < 1.0, "{kernel:?} {marching:?} h = {h}");
                    if let Some(hit) = hit {
                        let h = f64::from(h as f32);
                        let want = 4.0 - (r * r - h * h).sqrt();
                        assert!((hit.t - want).abs() < 1e-5, "{kernel:?} {marching:?} h {h}: {} vs {want}", hit.t);
                    }
                    assert!(cost.evaluations <= cost.steps + 1, "{cost:?}");
                }
            }
        }
    }

    #[test]
    fn rays_through_empty_space_are_not_evaluated() {
        // two balls far apart: a ray between them crosses the field's box but no support
        let mut blobby = Blobby::new(0.5);
        blobby.add_ball(Point3::new(-3.0, 0.0, 0.0), 1.0, 1.0, Kernel::Cubic);
        blobby.add_ball(Point3::new(3.0, 0.0, 0.0), 1.0, 1.0, Kernel::Cubic);
        let field = Field::Blobby(blobby);
        let r = surface_radius(&field, Point3::new(3.0, 0.0, 0.0));
        let surface = Implicit::new(field).unwrap();
        let between = Ray::new(Vec3::new(0.0, 0.0, 4.0), -Vec3::Z);
        assert!(surface.bounds().ray_interval(&between).is_some());
        let (hit, cost) = surface.intersect(&between);
        assert_eq!((hit, cost.evaluations), (None, 0));
        // along the x axis: the empty middle is jumped, both surfaces are found
        // from the middle along x: the empty stretch is jumped and the far ball found
        for (origin, want) in [(0.0, 3.0 - r), (-10.0, 7.0 - r), (-1.0, 4.0 - r)] {
            let (hit, cost) = surface.intersect(&Ray::new(Vec3::new(origin, 0.0, 0.0), Vec3::X));
            let t = hit.map(|h| h.t).unwrap_or(f64::NAN);
            assert!((t - want).abs() < 1e-6 && cost.evaluations < 20, "from {origin}: {t} vs {want}, {cost:?}");
        }
    }

    #[test]
    fn csg_and_transformed_fields_and_rays_from_inside() {
        // a unit box minus a sphere of radius 1.2: from outside along z through the center the
        // ray meets nothing until the corners... aim at a corner region instead
        let part = Field::shape(Shape::Box { half_extents: Vector3::splat(1.0) })
            .difference(Field::shape(Shape::Sphere { radius: 1.2 }), 0.0);
        let surface = Implicit::new(part.clone()).unwrap();
        let ray = Ray::new(Vec3::new(0.95, 0.95, 3.0), -Vec3::Z);
        let (hit, _) = surface.intersect(&ray);
        assert!((hit.unwrap().t - 2.0).abs() < 1e-6);
        let through_middle = Ray::new(Vec3::new(0.0, 0.0, 3.0), -Vec3::Z);
        assert!(surface.intersect(&through_middle).0.is_none());
        // transformed: the same sphere moved and scaled
        let moved = Field::shape(Shape::Sphere { radius: 1.0 }).transformed(Transform {
            translation: Vector3::new(2.0, 0.0, 0.0),
            scale: 0.5,
            ..Transform::default()
        });
        let s = Implicit::new(moved).unwrap();
        let (h, _) = s.intersect(&Ray::new(Vec3::new(2.0, 0.0, 5.0), -Vec3::Z));
        assert!((h.unwrap().t - 4.5).abs() < 1e-6);
        // from inside a sphere: the way out
        let ball = Implicit::new(Field::shape(Shape::Sphere { radius: 1.0 })).unwrap();
        let (out, _) = ball.intersect(&Ray::new(Vec3::ZERO, Vec3::X));
        let out = out.unwrap();
        assert!((out.t - 1.0).abs() < 1e-6 && (out.normal - Vector3::X).length() < 1e-6);
        // NaN and zero-length rays hit nothing
        assert!(ball.intersect(&Ray::new(Vec3::new(f32::NAN, 0.0, 0.0), Vec3::X)).0.is_none());
        assert!(ball.intersect(&Ray::new(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO)).0.is_none());
    }

    /// The over-relaxed march of distance fields finds what dense sampling finds, on random rays at
    /// a smoothly blended part with holes (thin walls, concave corners).
    #[test]
    fn relaxed_distance_fields_agree_with_dense_sampling() {
        let plate = Field::shape(Shape::RoundBox { half_extents: Vector3::new(1.0, 0.15, 0.8), rounding: 0.05 });
        let hole = |x: f64| {
            Field::shape(Shape::Cylinder { radius: 0.2, half_height: 1.0 })
                .transformed(Transform { translation: Vector3::new(x, 0.0, 0.0), ..Transform::default() })
        };
        let ring = Field::shape(Shape::Torus { major: 0.5, minor: 0.08 })
            .transformed(Transform { translation: Vector3::new(0.0, 0.25, 0.0), ..Transform::default() });
        let field = plate.difference(hole(-0.5), 0.0).difference(hole(0.5), 0.05).union(ring, 0.1);
        let surface = Implicit::new(field.clone()).unwrap();
        assert!(surface.distance_only);
        let bounds = surface.bounds();
        let mut rng = Lcg(9);
        let mut hits = 0;
        for _ in 0..600 {
            let o = Vec3::new(rng.range(-3.0, 3.0) as f32, rng.range(-3.0, 3.0) as f32, rng.range(-3.0, 3.0) as f32);
            let target =
                Vec3::new(rng.range(-1.1, 1.1) as f32, rng.range(-0.4, 0.4) as f32, rng.range(-0.9, 0.9) as f32);
            let ray = Ray::new(o, target - o);
            let (got, _) = surface.intersect(&ray);
            match (dense(&field, &bounds, &ray, 20_000), got) {
                (None, None) => {}
                (Some(w), Some(g)) => {
                    assert!((w - g.t).abs() <= 1e-5 * w.abs().max(1.0), "{ray:?}: {w} vs {}", g.t);
                    hits += 1;
                }
                (w, g) => panic!("{ray:?}: dense sampling {w:?}, marching {g:?}"),
            }
        }
        assert!(hits > 150, "{hits}");
    }

    #[test]
    fn an_unbounded_or_empty_solid_is_refused() {
        let everything =
            Field::shape(Shape::Sphere { radius: 1.0 }).difference(Field::shape(Shape::Sphere { radius: 2.0 }), 0.0);
        assert!(Implicit::new(everything).is_err());
    }
}
