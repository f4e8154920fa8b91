//! How a crossed lattice edge of a field becomes a vertex: the one rule of every polygonizer of
//! fields (dense, octree, continuation), so that they agree to the bit.

use crate::Refinement;
use crate::refine::refine_root;
use glam::{DVec3, Vec3};
use isotrace_field::Field;

/// Converts φ to the stored f32: NaN stays NaN (and is refused), infinities and values beyond
/// f32's range become ±f32::MAX.
#[inline]
pub(crate) fn to_f32(v: f64) -> f32 {
    if v.is_nan() { f32::NAN } else { v.clamp(-(f32::MAX as f64), f32::MAX as f64) as f32 }
}

/// The vertex at fraction `t` along the lattice edge from point `p` in the +`axis` direction of
/// the lattice with lowest point `min` and cell size `h` (a grid's `bounds.min` and
/// `cell_size()`, so that the point is [`GridSpec::point`]'s), and, if `normal`, the field's unit
/// gradient there (zero where the gradient vanishes): shared by every polygonizer of fields on
/// the lattice, so that they agree to the bit. With `refine`, `t` is first refined on the field
/// toward the root along the edge ([`refine_root`]), the bracket's sign at t = 0 being
/// `inside_at_0` (the sampled sign of `p`, so the refined vertex stays on its edge's sign change).
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn field_vertex(
    field: &Field,
    min: DVec3,
    h: DVec3,
    p: [usize; 3],
    axis: usize,
    t: f64,
    normal: bool,
    refine: Option<&Refinement>,
    inside_at_0: bool,
) -> (Vec3, Vec3) {
    let start = min + h * DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
    let t = match refine {
        None => t,
        Some(r) => {
            let length = h[axis];
            let eval = |s: f64| {
                let mut q = start;
                q[axis] += s * length;
                let (v, g) = field.value_and_gradient(q);
                (v, g[axis] * length)
            };
            refine_root(eval, t, inside_at_0, length, r)
        }
    };
    let mut q = start;
    q[axis] += t * h[axis];
    let n = if normal {
        let g = field.value_and_gradient(q).1;
        g.try_normalize().map_or(Vec3::ZERO, |g| g.as_vec3())
    } else {
        Vec3::ZERO
    };
    (q.as_vec3(), n)
}
