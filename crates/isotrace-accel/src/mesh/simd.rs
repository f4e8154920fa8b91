//! [`MeshAccel`]'s AVX2 paths: the wide BVH's single-ray query compiled with the vector lane test,
//! and batches of eight coherent rays as one packet ([`crate::bvh::packet`]) with triangles tested
//! against all eight lanes at once. Each is a safe `#[target_feature]` function that takes the
//! `isotrace_geom::cpu::Avx2` token; the scalar forms are in `mod.rs`, and every path gives each ray
//! the hit its scalar query gives.

use super::{MeshAccel, MeshHit};
use crate::bvh::packet::{Packet, Rays8, ShearedPacket};
use crate::bvh::{PAD, WIDTH, WideBvh, lane_mask};
use crate::{Ray, TraversalStats};
use glam::Vec3;
use isotrace_geom::cpu::Avx2;
use isotrace_geom::{ShearedRay, Triangle4};
use std::arch::x86_64::*;

impl MeshAccel {
    /// [`MeshAccel::wide_hit_with`] compiled for AVX2.
    ///
    #[target_feature(enable = "avx2")]
    pub(super) fn wide_hit_avx2(
        &self,
        avx2: Avx2,
        wide: &WideBvh,
        ray: &Ray,
        any: bool,
        stats: &mut TraversalStats,
    ) -> Option<MeshHit> {
        self.wide_hit_with(avx2, wide, *ray, any, stats)
    }

    /// The wide BVH's range loop compiled for AVX2.
    ///
    #[target_feature(enable = "avx2")]
    pub(super) fn wide_range_avx2(
        &self,
        avx2: Avx2,
        wide: &WideBvh,
        range: std::ops::Range<usize>,
        any: bool,
        ray_at: &impl Fn(usize) -> Ray,
        sink: &mut impl FnMut(usize, Option<MeshHit>),
    ) {
        // packets only of rays starting within 1/256 of the scene's diagonal of one another
        let diagonal = Vec3::from(wide.bounds_max) - Vec3::from(wide.bounds_min);
        let spread = diagonal.length() / 256.0;
        let mut i = range.start;
        while i + WIDTH <= range.end {
            // eight rays at a time: as one packet when they share an octant, else one by one
            let mut rays = Rays8::default();
            for k in 0..WIDTH {
                rays.set(k, ray_at(i + k));
            }
            match Packet::new(avx2, &rays, spread) {
                Some(packet) => {
                    let hits = self.packet_hits(avx2, wide, &packet, &rays, any);
                    for (k, hit) in hits.into_iter().enumerate() {
                        sink(i + k, hit);
                    }
                }
                None => {
                    for k in 0..WIDTH {
                        sink(i + k, self.wide_hit_with(avx2, wide, rays.ray(k), any, &mut TraversalStats::default()));
                    }
                }
            }
            i += WIDTH;
        }
        for i in i..range.end {
            sink(i, self.wide_hit_with(avx2, wide, ray_at(i), any, &mut TraversalStats::default()));
        }
    }

    /// The hits of a packet of eight rays sharing an octant ([`crate::bvh::packet`]): each lane's
    /// leaves tested with the single-ray path's block test, so each ray gets the hit it gets alone.
    ///
    #[target_feature(enable = "avx2")]
    fn packet_hits(
        &self,
        avx2: Avx2,
        wide: &WideBvh,
        packet: &Packet,
        rays: &Rays8,
        any: bool,
    ) -> [Option<MeshHit>; WIDTH] {
        let mut tmax = rays.tmax;
        // each lane's ray in the triangle test's form, made at its first leaf (`made` has the bit of
        // each lane made; uninitialized storage, so a packet costs no clearing of eight of them)
        let mut sheared = [std::mem::MaybeUninit::<ShearedRay>::uninit(); WIDTH];
        let mut made = 0u32;
        // per lane: the primitive index entry of its best hit and the hit's barycentrics
        let mut best = [(0u32, 0f32, 0f32); WIDTH];
        // the packet in the triangle test's form, made at the first leaf (`Some(None)`: the lanes'
        // permutations differ, so each is tested alone)
        let mut sheared_packet: Option<Option<ShearedPacket>> = None;
        let hit = wide.traverse_packet(avx2, packet, any, &mut tmax, |first, count, lanes, tmax| {
            let block = first as usize / 4;
            let blocks = &self.blocks[block..block + (count as usize).div_ceil(4)];
            let sp = sheared_packet.get_or_insert_with(|| ShearedPacket::new(avx2, rays, packet.valid));
            if let Some(sp) = sp {
                return packet_leaf(
                    avx2,
                    sp,
                    blocks,
                    &wide.primitive_indices,
                    first,
                    lanes,
                    any,
                    rays,
                    tmax,
                    &mut best,
                );
            }
            let mut found = 0;
            let mut bits = lanes;
            while bits != 0 {
                let lane = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let ray = &rays.ray(lane);
                if made & (1 << lane) == 0 {
                    sheared[lane].write(ShearedRay::new(ray));
                    made |= 1 << lane;
                }
                // SAFETY: lane `lane`'s entry was written (its bit is in `made`).
                let s = unsafe { sheared[lane].assume_init_mut() };
                s.tmax = tmax[lane];
                if let Some((entry, h)) = self.leaf_hit(first, count, s, ray.tmin, any) {
                    tmax[lane] = h.t;
                    best[lane] = (entry, h.u, h.v);
                    found |= 1 << lane;
                }
            }
            found
        });
        std::array::from_fn(|lane| {
            (hit & (1 << lane) != 0).then(|| {
                let (slot, u, v) = best[lane];
                MeshHit { t: tmax[lane], primitive: wide.primitive_indices[slot as usize], u, v }
            })
        })
    }
}

/// A leaf's blocks against the lanes `lanes` of a sheared packet, triangle by triangle on all lanes
/// at once, with the single-ray path's rules: within a block the nearest hit (the lowest lane among
/// equals) against the `tmax` the block started with, kept when within `[tmin, tmax]`; with `any`, a
/// lane stops at its first. Updates `tmax` and `best` (primitive index entry, barycentrics) and
/// returns the lanes that found a hit.
///
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
fn packet_leaf(
    avx2: Avx2,
    sp: &ShearedPacket,
    blocks: &[Triangle4],
    indices: &[u32],
    first: u32,
    lanes: u32,
    any: bool,
    rays: &Rays8,
    tmax: &mut [f32; WIDTH],
    best: &mut [(u32, f32, f32); WIDTH],
) -> u32 {
    let as_vector = |mask: u32| _mm256_castsi256_ps(lane_mask(avx2, mask));
    // SAFETY (loads and stores): 8 f32 arrays, unaligned.
    let tmin = unsafe { _mm256_loadu_ps(rays.tmin.as_ptr()) };
    let (mut active, mut found) = (lanes, 0u32);
    for (k, four) in blocks.iter().enumerate() {
        if active == 0 {
            break;
        }
        let tmax_v = unsafe { _mm256_loadu_ps(tmax.as_ptr()) };
        let (mut bt, mut bu, mut bv) = (_mm256_set1_ps(f32::INFINITY), _mm256_setzero_ps(), _mm256_setzero_ps());
        let (mut block_hit, mut slot) = (0u32, [0u32; WIDTH]);
        for l in 0..4 {
            let entry = first + 4 * k as u32 + l as u32;
            if indices[entry as usize] == PAD {
                continue;
            }
            let corner = |v: &[glam::Vec4; 3]| [v[0][l], v[1][l], v[2][l]];
            let (m, t, u, v) = sp.intersect(corner(&four.a), corner(&four.b), corner(&four.c), tmax_v);
            let closer = m & active & _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(t, bt)) as u32;
            if closer != 0 {
                let c = as_vector(closer);
                (bt, bu, bv) = (_mm256_blendv_ps(bt, t, c), _mm256_blendv_ps(bu, u, c), _mm256_blendv_ps(bv, v, c));
                block_hit |= closer;
                let mut b = closer;
                while b != 0 {
                    slot[b.trailing_zeros() as usize] = entry;
                    b &= b - 1;
                }
            }
        }
        let within = _mm256_and_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(bt, tmin), _mm256_cmp_ps::<_CMP_LE_OQ>(bt, tmax_v));
        let accepted = block_hit & _mm256_movemask_ps(within) as u32;
        if accepted != 0 {
            let (mut t, mut u, mut v) = ([0f32; WIDTH], [0f32; WIDTH], [0f32; WIDTH]);
            unsafe {
                _mm256_storeu_ps(t.as_mut_ptr(), bt);
                _mm256_storeu_ps(u.as_mut_ptr(), bu);
                _mm256_storeu_ps(v.as_mut_ptr(), bv);
            }
            let mut b = accepted;
            while b != 0 {
                let lane = b.trailing_zeros() as usize;
                b &= b - 1;
                tmax[lane] = t[lane];
                best[lane] = (slot[lane], u[lane], v[lane]);
            }
            found |= accepted;
            if any {
                active &= !accepted;
            }
        }
    }
    found
}
