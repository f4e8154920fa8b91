//! Eight coherent rays through the 8-wide BVH at once (packet traversal; Wald, Slusallek, Benthin
//! and Wagner 2001, "Interactive rendering with coherent ray tracing", on the wide nodes of Wald,
//! Benthin and Boulos 2008): the rays sit in the lanes of one AVX2 vector, and a node costs one box
//! test per child for all eight instead of one lane test per ray.
//!
//! The packet must share its direction signs (the octant, `-0.0` counting as negative, as the
//! single-ray lane test reads it): then every ray takes the same near and far planes of a box and
//! each lane computes exactly what the single-ray test of [`WideBvh`] computes for that ray, entry
//! distance included. A child is entered when any lane enters it; each stack entry keeps the lanes
//! that entered it with their entry distances, so a lane whose best hit has come nearer than its
//! entry drops out exactly where its own traversal would have culled. Children are visited nearest
//! first by their nearest lane. Leaves go to the caller with the lanes that reached them, so every
//! ray gets the hit its own traversal finds (the same primitive unless two are equally near).
//!
//! For triangles, [`ShearedPacket`] is the watertight test of Woop, Benthin and Wald 2013 with a
//! ray in each lane: when the lanes also share the test's axis permutation (the dominant axis and
//! the winding swap), one triangle is tested against all eight rays, every lane computing exactly
//! the scalar test's operations (bit for bit, tested); otherwise the caller tests each lane alone.
//! [`crate::MeshAccel`]'s batches trace eight rays at a time this way when they share an octant:
//! coherent rays (pixels of a pinhole camera, shadow rays to an area light) almost always do,
//! incoherent ones rarely, and take the single-ray path.

#![cfg(target_arch = "x86_64")]

use super::wide::{DOWN, EMPTY_LANE, LEAF_BIT, UP, WIDTH, WideBvh, enter, lane_mask, widen_and_enter};
use crate::Ray;
use crate::slab::InlineStack;
use isotrace_geom::cpu::Avx2;
use std::arch::x86_64::*;

/// The squared cosine of the widest angle a packet's directions may make with its first ray's: 4°.
/// Eight neighbouring pixels of a 256-pixel-wide image with a 90° field of view span under 3°.
pub(crate) const CONE_COS2: f32 = 0.995_134_2;

/// Eight rays in structure-of-arrays form, as they are read (written component by component: a
/// `[Ray; 8]` copied in 8-byte pieces reads back across the 12-byte vectors' stores and stalls).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Rays8 {
    /// Origins, one row per axis.
    pub(crate) origin: [[f32; WIDTH]; 3],
    /// Directions, one row per axis.
    pub(crate) direction: [[f32; WIDTH]; 3],
    /// Range starts.
    pub(crate) tmin: [f32; WIDTH],
    /// Range ends.
    pub(crate) tmax: [f32; WIDTH],
}

impl Rays8 {
    /// Stores `ray` in lane `lane`.
    #[inline(always)]
    pub(crate) fn set(&mut self, lane: usize, ray: Ray) {
        for axis in 0..3 {
            self.origin[axis][lane] = ray.origin[axis];
            self.direction[axis][lane] = ray.direction[axis];
        }
        self.tmin[lane] = ray.tmin;
        self.tmax[lane] = ray.tmax;
    }

    /// Lane `lane`'s ray.
    #[inline(always)]
    pub(crate) fn ray(&self, lane: usize) -> Ray {
        let o = glam::Vec3::new(self.origin[0][lane], self.origin[1][lane], self.origin[2][lane]);
        let d = glam::Vec3::new(self.direction[0][lane], self.direction[1][lane], self.direction[2][lane]);
        Ray::with_range(o, d, self.tmin[lane], self.tmax[lane])
    }
}

/// Eight rays in structure-of-arrays form, ready for the packet box test.
pub(crate) struct Packet {
    origin: [[f32; WIDTH]; 3],
    /// Per axis and lane, the factors of the near and the far planes' distances (the single-ray
    /// test's, see `LaneRay` in [`super::wide`]).
    near_scale: [[f32; WIDTH]; 3],
    /// See `near_scale`.
    far_scale: [[f32; WIDTH]; 3],
    tmin: [f32; WIDTH],
    /// Per axis, the bounds row of the near plane (the max row for a negative direction).
    near_row: [usize; 3],
    /// Lanes holding a valid ray.
    pub(crate) valid: u32,
    /// Every lane's `tmin >= 0` (the error factors then need no sign test).
    nonnegative: bool,
}

impl Packet {
    /// The packet of `rays`, or `None` when they are not coherent enough to gain from it: their valid
    /// rays must share one octant, run within [`CONE_COS2`]'s cone of the first valid one and start
    /// within `spread` of its origin (or no ray is valid). A packet of rays that part ways costs more
    /// than its rays one by one (a box test per child for eight lanes of which few still care).
    ///
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) fn new(_avx2: Avx2, rays: &Rays8, spread: f32) -> Option<Self> {
        let Rays8 { origin, direction, tmin, tmax } = *rays;
        // SAFETY (all loads and stores): 8 f32 arrays, unaligned access.
        unsafe {
            // `Ray::is_valid` on all lanes: finite origin and direction, a non-zero direction, tmin <= tmax
            let finite = |v: __m256| {
                let magnitude = _mm256_andnot_ps(_mm256_set1_ps(-0.0), v);
                _mm256_cmp_ps::<_CMP_LT_OQ>(magnitude, _mm256_set1_ps(f32::INFINITY))
            };
            let (o, d) = (
                [0, 1, 2].map(|a| _mm256_loadu_ps(origin[a].as_ptr())),
                [0, 1, 2].map(|a| _mm256_loadu_ps(direction[a].as_ptr())),
            );
            let zero = _mm256_setzero_ps();
            let nonzero = _mm256_or_ps(
                _mm256_or_ps(_mm256_cmp_ps::<_CMP_NEQ_OQ>(d[0], zero), _mm256_cmp_ps::<_CMP_NEQ_OQ>(d[1], zero)),
                _mm256_cmp_ps::<_CMP_NEQ_OQ>(d[2], zero),
            );
            let mut ok = _mm256_and_ps(
                nonzero,
                _mm256_cmp_ps::<_CMP_LE_OQ>(_mm256_loadu_ps(tmin.as_ptr()), _mm256_loadu_ps(tmax.as_ptr())),
            );
            for axis in 0..3 {
                ok = _mm256_and_ps(ok, _mm256_and_ps(finite(o[axis]), finite(d[axis])));
            }
            let valid = _mm256_movemask_ps(ok) as u32;
            if valid == 0 {
                return None;
            }
            // one octant first (the cheap test that incoherent rays fail): the direction's sign bits
            // (`-0.0` negative, as its reciprocal `-inf` is, the sign the single-ray test reads)
            let mut near_row = [0usize; 3];
            for axis in 0..3 {
                let negative = _mm256_movemask_ps(d[axis]) as u32 & valid;
                if negative != 0 && negative != valid {
                    return None;
                }
                near_row[axis] = if negative != 0 { 3 + axis } else { axis };
            }
            // coherence: every valid lane within the cone about the first one's direction and
            // within `spread` of its origin (written so that a NaN in an invalid lane cannot matter)
            let first = valid.trailing_zeros() as usize;
            let d0 = [0, 1, 2].map(|a| _mm256_set1_ps(direction[a][first]));
            let o0 = [0, 1, 2].map(|a| _mm256_set1_ps(origin[a][first]));
            let dot3 = |a: &[__m256; 3], b: &[__m256; 3]| {
                _mm256_add_ps(
                    _mm256_add_ps(_mm256_mul_ps(a[0], b[0]), _mm256_mul_ps(a[1], b[1])),
                    _mm256_mul_ps(a[2], b[2]),
                )
            };
            let dot = dot3(&d, &d0);
            let cone = _mm256_cmp_ps::<_CMP_GE_OQ>(
                _mm256_mul_ps(dot, dot),
                _mm256_mul_ps(_mm256_set1_ps(CONE_COS2), _mm256_mul_ps(dot3(&d, &d), dot3(&d0, &d0))),
            );
            let ahead = _mm256_cmp_ps::<_CMP_GT_OQ>(dot, zero);
            let offset = [0, 1, 2].map(|a| _mm256_sub_ps(o[a], o0[a]));
            let near = _mm256_cmp_ps::<_CMP_LE_OQ>(dot3(&offset, &offset), _mm256_set1_ps(spread * spread));
            let coherent = _mm256_movemask_ps(_mm256_and_ps(_mm256_and_ps(cone, ahead), near)) as u32;
            if coherent & valid != valid {
                return None;
            }
            let nonnegative = tmin.iter().enumerate().all(|(lane, &t)| valid & (1 << lane) == 0 || t >= 0.0);
            let (mut near_scale, mut far_scale) = ([[0f32; WIDTH]; 3], [[0f32; WIDTH]; 3]);
            for axis in 0..3 {
                let inv = _mm256_div_ps(_mm256_set1_ps(1.0), d[axis]);
                // `plane_scales`, on eight lanes
                let (n, f) = if nonnegative {
                    (_mm256_mul_ps(inv, _mm256_set1_ps(DOWN)), _mm256_mul_ps(inv, _mm256_set1_ps(UP)))
                } else {
                    (inv, inv)
                };
                _mm256_storeu_ps(near_scale[axis].as_mut_ptr(), n);
                _mm256_storeu_ps(far_scale[axis].as_mut_ptr(), f);
            }
            Some(Packet { origin, near_scale, far_scale, tmin, near_row, valid, nonnegative })
        }
    }
}

impl WideBvh {
    /// The closest (or with `any`, some) hit of each valid lane of `packet`: `leaf(first, count,
    /// lanes, tmax)` is called for each leaf reached with the lanes that entered it and every lane's
    /// current `tmax`, tests the leaf's primitives for those lanes, lowers `tmax[lane]` to each hit
    /// it finds and returns the lanes it found a hit for. Returns the lanes that hit; `tmax` holds
    /// their distances. `tmax` comes in as the rays' range ends.
    ///
    #[target_feature(enable = "avx2")]
    pub(crate) fn traverse_packet<L: FnMut(u32, u32, u32, &mut [f32; WIDTH]) -> u32>(
        &self,
        avx2: Avx2,
        packet: &Packet,
        any: bool,
        tmax: &mut [f32; WIDTH],
        mut leaf: L,
    ) -> u32 {
        if self.nodes.is_empty() || packet.valid == 0 {
            return 0;
        }
        let (mut active, mut hit) = (packet.valid, 0u32);
        // (child reference, count, lanes, their entry distances)
        let mut stack: InlineStack<(u32, u32, u32, [f32; WIDTH]), 96> = InlineStack::new();
        let (mut child, mut count, mut lanes, mut entry) = (0u32, 0u32, active, packet.tmin);
        loop {
            // the lanes still wanting this entry: active, and their best not nearer than their entry
            // SAFETY: AVX2 is enabled for this function; both arrays are 8 f32.
            let near_enough = unsafe {
                let (e, t) = (_mm256_loadu_ps(entry.as_ptr()), _mm256_loadu_ps(tmax.as_ptr()));
                _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(e, t)) as u32
            };
            lanes &= active & near_enough;
            if lanes != 0 {
                if child & LEAF_BIT != 0 {
                    let found = leaf(child & !LEAF_BIT, count, lanes, tmax);
                    hit |= found;
                    if any {
                        active &= !found;
                        if active == 0 {
                            return hit;
                        }
                    }
                } else {
                    let node = &self.nodes[child as usize];
                    // SAFETY: AVX2 is enabled for this function.
                    let (masks, near, nearest) = packet_node_test(avx2, packet, node, lanes, tmax);
                    // children entered, ordered by their nearest lane's entry (far first)
                    let mut order = [(0f32, 0usize); WIDTH];
                    let mut n = 0;
                    for c in 0..WIDTH {
                        if masks[c] == 0 {
                            continue;
                        }
                        let t = nearest[c];
                        let mut k = n;
                        while k > 0 && order[k - 1].0 <= t {
                            order[k] = order[k - 1];
                            k -= 1;
                        }
                        order[k] = (t, c);
                        n += 1;
                    }
                    if n > 0 {
                        for &(_, c) in &order[..n - 1] {
                            stack.push((node.child[c], node.count[c], masks[c], near[c]));
                        }
                        let c = order[n - 1].1;
                        (child, count, lanes, entry) = (node.child[c], node.count[c], masks[c], near[c]);
                        continue;
                    }
                }
            }
            match stack.pop() {
                Some(next) => (child, count, lanes, entry) = next,
                None => return hit,
            }
        }
    }
}

/// For every child of `node`: the lanes of `lanes` whose rays enter it within `[tmin, tmax]`, their
/// entry distances (each bit for bit the single-ray lane test's) and the nearest of them.
///
#[target_feature(enable = "avx2")]
#[inline]
fn packet_node_test(
    avx2: Avx2,
    packet: &Packet,
    node: &super::WideNode,
    lanes: u32,
    tmax: &[f32; WIDTH],
) -> ([u32; WIDTH], [[f32; WIDTH]; WIDTH], [f32; WIDTH]) {
    let mut masks = [0u32; WIDTH];
    // (entries of children not entered are never read)
    let mut near = [[f32::INFINITY; WIDTH]; WIDTH];
    // SAFETY (every load below): each array is 8 f32; unaligned loads.
    let o = unsafe { [0, 1, 2].map(|a| _mm256_loadu_ps(packet.origin[a].as_ptr())) };
    let near_scale = unsafe { [0, 1, 2].map(|a| _mm256_loadu_ps(packet.near_scale[a].as_ptr())) };
    let far_scale = unsafe { [0, 1, 2].map(|a| _mm256_loadu_ps(packet.far_scale[a].as_ptr())) };
    let tmin = unsafe { _mm256_loadu_ps(packet.tmin.as_ptr()) };
    let tmax_v = unsafe { _mm256_loadu_ps(tmax.as_ptr()) };
    let far_row = packet.near_row.map(|r| if r >= 3 { r - 3 } else { r + 3 });
    let mut nearest = [f32::INFINITY; WIDTH];
    // the lanes asked for, as a vector mask
    // SAFETY: AVX2 is enabled for this function.
    let lane_mask = _mm256_castsi256_ps(lane_mask(avx2, lanes));
    for c in 0..WIDTH {
        if node.child[c] == EMPTY_LANE {
            continue;
        }
        let mut lo = tmin;
        let mut hi = if packet.nonnegative { tmax_v } else { _mm256_set1_ps(f32::INFINITY) };
        for axis in 0..3 {
            let bn = _mm256_set1_ps(node.bounds[packet.near_row[axis]][c]);
            let bf = _mm256_set1_ps(node.bounds[far_row[axis]][c]);
            // the single-ray test's operations in its order: (b − o) · scale, then max/min with the
            // accumulator second (a NaN distance leaves it unchanged)
            let tn = _mm256_mul_ps(_mm256_sub_ps(bn, o[axis]), near_scale[axis]);
            let tf = _mm256_mul_ps(_mm256_sub_ps(bf, o[axis]), far_scale[axis]);
            lo = _mm256_max_ps(tn, lo);
            hi = _mm256_min_ps(tf, hi);
        }
        // SAFETY: AVX2 is enabled for this function.
        let (lo, entered) =
            if packet.nonnegative { (lo, enter(avx2, lo, hi)) } else { widen_and_enter(avx2, lo, hi, tmin, tmax_v) };
        let inside = _mm256_and_ps(entered, lane_mask);
        masks[c] = _mm256_movemask_ps(inside) as u32;
        if masks[c] != 0 {
            // SAFETY: 8 f32; unaligned store.
            unsafe { _mm256_storeu_ps(near[c].as_mut_ptr(), lo) };
            // the nearest entering lane's entry: the others as +inf, then a horizontal minimum
            let t = _mm256_blendv_ps(_mm256_set1_ps(f32::INFINITY), lo, inside);
            let t = _mm_min_ps(_mm256_castps256_ps128(t), _mm256_extractf128_ps::<1>(t));
            let t = _mm_min_ps(t, _mm_movehl_ps(t, t));
            let t = _mm_min_ss(t, _mm_shuffle_ps::<1>(t, t));
            nearest[c] = _mm_cvtss_f32(t);
        }
    }
    (masks, near, nearest)
}

/// A packet's rays in the form of the watertight ray-triangle test ([`isotrace_geom::ShearedRay`]),
/// when every lane has the same axis permutation: then a triangle is tested against all eight rays
/// at once, each lane computing exactly what [`isotrace_geom::Triangle::intersect`] computes for its
/// ray (the same operations in the same order, the same `f64` recomputation of edge functions that
/// come out exactly zero).
pub(crate) struct ShearedPacket {
    /// The permutation `(kx, ky, kz)` shared by every lane.
    k: [usize; 3],
    /// The origins' components on the permuted axes, `kx`, `ky`, `kz`.
    origin: [__m256; 3],
    shear: [__m256; 3],
    tmin: __m256,
}

impl ShearedPacket {
    /// The sheared form of the valid lanes `valid` of `rays`, or `None` when their permutations differ.
    ///
    #[target_feature(enable = "avx2")]
    pub(crate) fn new(_avx2: Avx2, rays: &Rays8, valid: u32) -> Option<Self> {
        // SAFETY (all loads): 8 f32 arrays, unaligned.
        unsafe {
            let d = [0, 1, 2].map(|a| _mm256_loadu_ps(rays.direction[a].as_ptr()));
            let abs = d.map(|v| _mm256_andnot_ps(_mm256_set1_ps(-0.0), v));
            let ge = |a: __m256, b: __m256| _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(a, b)) as u32;
            // ShearedRay's choice of kz, lane by lane: x if it is the largest (ties to x), else y
            // if y >= z, else z
            let x_largest = ge(abs[0], abs[1]) & ge(abs[0], abs[2]);
            let y_over_z = ge(abs[1], abs[2]);
            let kz = if x_largest & valid == valid {
                0
            } else if x_largest & valid == 0 && y_over_z & valid == valid {
                1
            } else if (x_largest | y_over_z) & valid == 0 {
                2
            } else {
                return None;
            };
            let negative = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(d[kz], _mm256_setzero_ps())) as u32 & valid;
            if negative != 0 && negative != valid {
                return None;
            }
            let (mut kx, mut ky) = ((kz + 1) % 3, (kz + 2) % 3);
            // the winding swap for rays towards −kz
            if negative != 0 {
                std::mem::swap(&mut kx, &mut ky);
            }
            let k = [kx, ky, kz];
            Some(Self {
                k,
                origin: k.map(|a| _mm256_loadu_ps(rays.origin[a].as_ptr())),
                shear: [
                    _mm256_div_ps(d[kx], d[kz]),
                    _mm256_div_ps(d[ky], d[kz]),
                    _mm256_div_ps(_mm256_set1_ps(1.0), d[kz]),
                ],
                tmin: _mm256_loadu_ps(rays.tmin.as_ptr()),
            })
        }
    }

    /// The triangle `(a, b, c)` against every lane: the lanes it hits within `[tmin, tmax]` and
    /// their `t`, `u`, `v` (meaningful in hit lanes only).
    ///
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) fn intersect(
        &self,
        a: [f32; 3],
        b: [f32; 3],
        c: [f32; 3],
        tmax: __m256,
    ) -> (u32, __m256, __m256, __m256) {
        let [kx, ky, kz] = self.k;
        let rel = |p: [f32; 3], i: usize, axis: usize| _mm256_sub_ps(_mm256_set1_ps(p[axis]), self.origin[i]);
        let (akz, bkz, ckz) = (rel(a, 2, kz), rel(b, 2, kz), rel(c, 2, kz));
        let (sx, sy, sz) = (self.shear[0], self.shear[1], self.shear[2]);
        let ax = _mm256_sub_ps(rel(a, 0, kx), _mm256_mul_ps(sx, akz));
        let ay = _mm256_sub_ps(rel(a, 1, ky), _mm256_mul_ps(sy, akz));
        let bx = _mm256_sub_ps(rel(b, 0, kx), _mm256_mul_ps(sx, bkz));
        let by = _mm256_sub_ps(rel(b, 1, ky), _mm256_mul_ps(sy, bkz));
        let cx = _mm256_sub_ps(rel(c, 0, kx), _mm256_mul_ps(sx, ckz));
        let cy = _mm256_sub_ps(rel(c, 1, ky), _mm256_mul_ps(sy, ckz));
        let mut u = _mm256_sub_ps(_mm256_mul_ps(cx, by), _mm256_mul_ps(cy, bx));
        let mut v = _mm256_sub_ps(_mm256_mul_ps(ax, cy), _mm256_mul_ps(ay, cx));
        let mut w = _mm256_sub_ps(_mm256_mul_ps(bx, ay), _mm256_mul_ps(by, ax));
        let zero = _mm256_setzero_ps();
        let exact_zero = _mm256_movemask_ps(_mm256_or_ps(
            _mm256_or_ps(_mm256_cmp_ps::<_CMP_EQ_OQ>(u, zero), _mm256_cmp_ps::<_CMP_EQ_OQ>(v, zero)),
            _mm256_cmp_ps::<_CMP_EQ_OQ>(w, zero),
        ));
        if exact_zero != 0 {
            // the scalar test's f64 recomputation, in the lanes that need it
            let store = |x: __m256| {
                let mut out = [0f32; WIDTH];
                // SAFETY: 8 f32; unaligned store.
                unsafe { _mm256_storeu_ps(out.as_mut_ptr(), x) };
                out
            };
            let (ax, ay, bx, by, cx, cy) = (store(ax), store(ay), store(bx), store(by), store(cx), store(cy));
            let (mut uu, mut vv, mut ww) = (store(u), store(v), store(w));
            for lane in (0..WIDTH).filter(|l| exact_zero & (1 << l) != 0) {
                let (ax, ay, bx, by, cx, cy) = (
                    ax[lane] as f64,
                    ay[lane] as f64,
                    bx[lane] as f64,
                    by[lane] as f64,
                    cx[lane] as f64,
                    cy[lane] as f64,
                );
                uu[lane] = (cx * by - cy * bx) as f32;
                vv[lane] = (ax * cy - ay * cx) as f32;
                ww[lane] = (bx * ay - by * ax) as f32;
            }
            // SAFETY: 8 f32 arrays, unaligned loads.
            unsafe {
                (u, v, w) = (_mm256_loadu_ps(uu.as_ptr()), _mm256_loadu_ps(vv.as_ptr()), _mm256_loadu_ps(ww.as_ptr()))
            };
        }
        let lt = |x| _mm256_cmp_ps::<_CMP_LT_OQ>(x, zero);
        let gt = |x| _mm256_cmp_ps::<_CMP_GT_OQ>(x, zero);
        let negative = _mm256_or_ps(_mm256_or_ps(lt(u), lt(v)), lt(w));
        let positive = _mm256_or_ps(_mm256_or_ps(gt(u), gt(v)), gt(w));
        let det = _mm256_add_ps(_mm256_add_ps(u, v), w);
        let usable = _mm256_and_ps(_mm256_cmp_ps::<_CMP_EQ_OQ>(det, det), _mm256_cmp_ps::<_CMP_NEQ_UQ>(det, zero));
        let t_scaled = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(u, _mm256_mul_ps(sz, akz)), _mm256_mul_ps(v, _mm256_mul_ps(sz, bkz))),
            _mm256_mul_ps(w, _mm256_mul_ps(sz, ckz)),
        );
        let det_negative = lt(det);
        let sign = _mm256_set1_ps(-0.0);
        let t_signed = _mm256_blendv_ps(t_scaled, _mm256_xor_ps(t_scaled, sign), det_negative);
        let det_abs = _mm256_blendv_ps(det, _mm256_xor_ps(det, sign), det_negative);
        let in_range = _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_GE_OQ>(t_signed, _mm256_mul_ps(self.tmin, det_abs)),
            _mm256_cmp_ps::<_CMP_LE_OQ>(t_signed, _mm256_mul_ps(tmax, det_abs)),
        );
        let reciprocal = _mm256_div_ps(_mm256_set1_ps(1.0), det);
        let t = _mm256_mul_ps(t_scaled, reciprocal);
        // (a t past f32's range is no hit, as in the scalar test)
        let finite = _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_andnot_ps(sign, t), _mm256_set1_ps(f32::INFINITY));
        let hit =
            _mm256_andnot_ps(_mm256_and_ps(negative, positive), _mm256_and_ps(_mm256_and_ps(usable, in_range), finite));
        (_mm256_movemask_ps(hit) as u32, t, _mm256_mul_ps(v, reciprocal), _mm256_mul_ps(w, reciprocal))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use isotrace_geom::{ShearedRay, Triangle};

    use isotrace_geom::test_random::SplitMix as Rng;

    fn unit(rng: &mut Rng) -> f32 {
        rng.unit_f32()
    }

    fn rays8(rays: &[Ray]) -> Rays8 {
        let mut r = Rays8::default();
        for (lane, ray) in rays.iter().enumerate() {
            r.set(lane, *ray);
        }
        r
    }

    #[test]
    fn packets_form_only_from_one_octant_and_ignore_invalid_lanes() {
        let Some(avx2) = Avx2::get() else {
            eprintln!("skipped: this CPU has no AVX2, so there are no packets to test");
            return;
        };
        let o = Vec3::new(0.5, -1.0, 2.0);
        let mut rays: Vec<Ray> = (0..8).map(|k| Ray::new(o, Vec3::new(0.01 * k as f32 + 0.05, 0.2, -1.0))).collect();
        // SAFETY: the token proves AVX2 (for every unsafe call below).
        let packet = unsafe { Packet::new(avx2, &rays8(&rays), 1.0) }.unwrap();
        assert_eq!(packet.valid, 0xff);
        assert!(unsafe { ShearedPacket::new(avx2, &rays8(&rays), packet.valid) }.is_some());
        // an invalid lane leaves the packet, whatever its direction
        rays[3] = Ray::new(Vec3::splat(f32::NAN), -Vec3::ONE);
        rays[5] = Ray::new(o, Vec3::ZERO);
        let packet = unsafe { Packet::new(avx2, &rays8(&rays), 1.0) }.unwrap();
        assert_eq!(packet.valid, 0xff & !(1 << 3) & !(1 << 5));
        // another octant (and -0.0 counts as negative, as the lane test reads it)
        rays[6] = Ray::new(o, Vec3::new(-0.01, 0.2, -1.0));
        assert!(unsafe { Packet::new(avx2, &rays8(&rays), 1.0) }.is_none());
        rays[6] = Ray::new(o, Vec3::new(-0.0, 0.2, -1.0));
        assert!(unsafe { Packet::new(avx2, &rays8(&rays), 1.0) }.is_none());
        // one octant but another dominant axis: a packet (given a cone wide enough), not a sheared one
        let axes: Vec<Ray> = (0..8)
            .map(|k| Ray::new(o, Vec3::new(1.0 + 0.001 * k as f32, 0.2, if k % 2 == 0 { -1.01 } else { -0.99 })))
            .collect();
        let packet = unsafe { Packet::new(avx2, &rays8(&axes), 1.0) }.unwrap();
        assert!(unsafe { ShearedPacket::new(avx2, &rays8(&axes), packet.valid) }.is_none());
        // rays that part ways are no packet: directions beyond the cone, origins beyond the spread
        let fan: Vec<Ray> = (0..8).map(|k| Ray::new(o, Vec3::new(0.005 * k as f32 + 0.05, 0.2, -1.0))).collect();
        assert!(unsafe { Packet::new(avx2, &rays8(&fan), 1.0) }.is_some());
        let wide: Vec<Ray> = (0..8).map(|k| Ray::new(o, Vec3::new(0.2 * k as f32 + 0.05, 0.2, -1.0))).collect();
        assert!(unsafe { Packet::new(avx2, &rays8(&wide), 1.0) }.is_none());
        let spread: Vec<Ray> =
            (0..8).map(|k| Ray::new(o + Vec3::X * 0.2 * k as f32, Vec3::new(0.05, 0.2, -1.0))).collect();
        assert!(unsafe { Packet::new(avx2, &rays8(&spread), 2.0) }.is_some());
        assert!(unsafe { Packet::new(avx2, &rays8(&spread), 1.0) }.is_none());
        // nothing valid: no packet
        let none = [Ray::new(o, Vec3::ZERO); 8];
        assert!(unsafe { Packet::new(avx2, &rays8(&none), 1.0) }.is_none());
    }

    #[test]
    fn every_lane_of_the_packet_triangle_test_is_the_scalar_test_bit_for_bit() {
        let Some(avx2) = Avx2::get() else {
            eprintln!("skipped: this CPU has no AVX2, so there are no packets to test");
            return;
        };
        let mut s = Rng(5);
        // a coarse lattice often (rays through vertices and along edges), random otherwise
        let coordinate =
            |s: &mut Rng| if unit(s) < 0.5 { (unit(s) * 8.0).floor() * 0.5 - 2.0 } else { unit(s) * 4.0 - 2.0 };
        let mut tested = 0;
        for case in 0..4000 {
            let mut p = || Vec3::new(coordinate(&mut s), coordinate(&mut s), coordinate(&mut s));
            let (a, b) = (p(), p());
            let c = if case % 11 == 0 { a } else { p() };
            let triangle = Triangle::new(a, b, c);
            // eight rays of one octant and dominant axis (z, negative or positive), aimed near the triangle
            let sign = if case % 2 == 0 { 1.0 } else { -1.0 };
            let origin = Vec3::new(coordinate(&mut s), coordinate(&mut s), -6.0 * sign);
            let target = triangle.point_at(0.3, 0.3);
            let rays: Vec<Ray> = (0..8)
                .map(|k| {
                    let aim = if k < 3 {
                        [a, b, target][k]
                    } else {
                        target + 0.3 * Vec3::new(unit(&mut s) - 0.5, unit(&mut s) - 0.5, 0.0)
                    };
                    let mut d = aim - origin;
                    d.x = d.x.abs().max(1e-3) * if case % 4 < 2 { 1.0 } else { -1.0 };
                    d.y = d.y.abs().max(1e-3);
                    d.z = sign * d.z.abs().max(d.x.abs().max(d.y.abs()) + 1e-3);
                    let range = match k {
                        6 => (2.0, 7.0),
                        7 => (-1.0, f32::INFINITY),
                        _ => (0.0, f32::INFINITY),
                    };
                    Ray::with_range(origin + Vec3::new(0.01 * k as f32, 0.0, 0.0), d, range.0, range.1)
                })
                .collect();
            let soa = rays8(&rays);
            // (every lane valid; the rays aim at different points, so no coherence test here)
            // SAFETY: the token proves AVX2 (for every unsafe call below).
            let sheared = unsafe { ShearedPacket::new(avx2, &soa, 0xff) }.expect("one octant and axis");
            let tmax = unsafe { _mm256_loadu_ps(soa.tmax.as_ptr()) };
            let (mask, t, u, v) = unsafe { sheared.intersect(a.to_array(), b.to_array(), c.to_array(), tmax) };
            let store = |x: __m256| {
                let mut out = [0f32; 8];
                unsafe { _mm256_storeu_ps(out.as_mut_ptr(), x) };
                out
            };
            let (t, u, v) = (store(t), store(u), store(v));
            for (lane, ray) in rays.iter().enumerate() {
                let want = triangle.intersect(&ShearedRay::new(ray));
                let got = (mask & (1 << lane) != 0).then(|| (t[lane].to_bits(), u[lane].to_bits(), v[lane].to_bits()));
                assert_eq!(
                    got,
                    want.map(|h| (h.t.to_bits(), h.u.to_bits(), h.v.to_bits())),
                    "case {case} lane {lane}: {ray:?}"
                );
                tested += want.is_some() as usize;
            }
        }
        assert!(tested > 4000, "too few hits ({tested}) for a real test");
    }

    #[test]
    fn packet_rays_through_edges_whose_f32_edge_functions_cancel_hit_one_of_the_two_triangles() {
        let Some(avx2) = Avx2::get() else {
            eprintln!("skipped: this CPU has no AVX2, so there are no packets to test");
            return;
        };
        for case in isotrace_geom::test_meshes::edge_cancelling_pyramids() {
            // eight lanes of the case's ray, with directions of different lengths (powers of two: the
            // shear stays exact)
            let rays: Vec<Ray> =
                (0..8).map(|lane| Ray::new(case.ray.origin, case.ray.direction * (lane as f32 - 3.0).exp2())).collect();
            let soa = rays8(&rays);
            // SAFETY: the token proves AVX2 (for every unsafe call below).
            let sheared = unsafe { ShearedPacket::new(avx2, &soa, 0xff) }.expect("one octant and axis");
            let tmax = unsafe { _mm256_loadu_ps(soa.tmax.as_ptr()) };
            let mut hits = [0; 8];
            for t in &case.triangles {
                let (mask, _, _, _) =
                    unsafe { sheared.intersect(t[0].to_array(), t[1].to_array(), t[2].to_array(), tmax) };
                for (lane, count) in hits.iter_mut().enumerate() {
                    *count += (mask >> lane) & 1;
                }
            }
            // in through the base (at exactly one of the two triangles sharing the edge), out at a side
            assert_eq!(hits, [2; 8], "{}", case.name);
        }
    }
}
