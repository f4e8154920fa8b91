//! A hash map from lattice keys (packed lattice points or cells) to `u32` indices, for the
//! sparse polygonizers (the octree and continuation), whose cells are too few to pay for a dense
//! lattice and too many for a general-purpose map to be cheap.
//!
//! Open addressing with linear probing (Knuth, TAOCP vol. 3, 6.4, algorithm L) and Fibonacci
//! hashing (multiplication by 2⁶⁴/φ, keeping the top bits). The table is kept at most half full,
//! never shrinks, and [`LatticeMap::clear`] keeps its memory, so a polygonizer that meshes frame
//! after frame allocates nothing once it has grown. Keys are at most [`MAX_KEY`].

/// The number of bits per lattice coordinate in a packed key: lattice indices are below 2²⁰.
pub(crate) const COORD_BITS: u32 = 20;

/// The largest lattice index a key can hold, per axis: 2²⁰ − 1.
pub(crate) const MAX_COORD: u32 = (1 << COORD_BITS) - 1;

/// The largest key: every [`point_key`] is at most this, and `u64::MAX` marks an empty slot.
pub(crate) const MAX_KEY: u64 = (1 << (3 * COORD_BITS)) - 1;

const EMPTY: u64 = u64::MAX;

/// The key of lattice point (or cell) `p`: its three coordinates, 20 bits each.
#[inline(always)]
pub(crate) fn point_key(p: [u32; 3]) -> u64 {
    debug_assert!(p.iter().all(|&c| c <= MAX_COORD));
    p[0] as u64 | (p[1] as u64) << COORD_BITS | (p[2] as u64) << (2 * COORD_BITS)
}

/// The lattice point of a [`point_key`].
#[cfg(test)]
pub(crate) fn key_point(key: u64) -> [u32; 3] {
    let m = MAX_COORD as u64;
    [(key & m) as u32, ((key >> COORD_BITS) & m) as u32, ((key >> (2 * COORD_BITS)) & m) as u32]
}

/// Keys to `u32` values, with no deletion.
#[derive(Clone, Debug, Default)]
pub(crate) struct LatticeMap {
    keys: Vec<u64>,
    values: Vec<u32>,
    len: usize,
    /// 64 − log₂(capacity): the shift that keeps the top bits of the hash.
    shift: u32,
}

impl LatticeMap {
    /// The number of keys.
    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// Forgets every key, keeping the memory.
    pub(crate) fn clear(&mut self) {
        if self.len > 0 {
            self.keys.fill(EMPTY);
            self.len = 0;
        }
    }

    /// The bytes held.
    pub(crate) fn bytes(&self) -> usize {
        self.keys.capacity() * 8 + self.values.capacity() * 4
    }

    #[inline(always)]
    fn slot(&self, key: u64) -> usize {
        (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> self.shift) as usize
    }

    fn rehash(&mut self, capacity: usize) {
        let old_keys = std::mem::replace(&mut self.keys, vec![EMPTY; capacity]);
        let old_values = std::mem::replace(&mut self.values, vec![0; capacity]);
        self.shift = 64 - capacity.trailing_zeros();
        let mask = capacity - 1;
        for (k, v) in old_keys.into_iter().zip(old_values) {
            if k != EMPTY {
                let mut s = self.slot(k);
                while self.keys[s] != EMPTY {
                    s = (s + 1) & mask;
                }
                self.keys[s] = k;
                self.values[s] = v;
            }
        }
    }

    /// The value of `key`, if present.
    #[inline]
    pub(crate) fn get(&self, key: u64) -> Option<u32> {
        if self.len == 0 {
            return None;
        }
        let mask = self.keys.len() - 1;
        let mut s = self.slot(key);
        loop {
            let k = self.keys[s];
            if k == key {
                return Some(self.values[s]);
            }
            if k == EMPTY {
                return None;
            }
            s = (s + 1) & mask;
        }
    }

    /// The value of `key`, inserting `value` first if the key is new; the flag says whether it was.
    #[inline]
    pub(crate) fn get_or_insert(&mut self, key: u64, value: u32) -> (u32, bool) {
        debug_assert!(key <= MAX_KEY);
        if 2 * (self.len + 1) > self.keys.len() {
            self.rehash((2 * self.keys.len()).max(16));
        }
        let mask = self.keys.len() - 1;
        let mut s = self.slot(key);
        loop {
            let k = self.keys[s];
            if k == key {
                return (self.values[s], false);
            }
            if k == EMPTY {
                self.keys[s] = key;
                self.values[s] = value;
                self.len += 1;
                return (value, true);
            }
            s = (s + 1) & mask;
        }
    }
}

/// Lattices of at most this many points are indexed directly ([`PointIndex`]): 8 bytes a point,
/// 16 MiB at most (a 127³-cell grid).
pub(crate) const DIRECT_MAX_POINTS: usize = 1 << 21;

/// Lattice points to `u32` values: a direct table (a stamp and a value per lattice point, the
/// stamp saying whether the value is from the current use) for lattices of at most
/// [`DIRECT_MAX_POINTS`] points, where it is several times faster than hashing and keeps
/// neighbours close in memory; a [`LatticeMap`] for larger ones.
#[derive(Clone, Debug, Default)]
pub(crate) struct PointIndex {
    /// (stamp, value) per lattice point, x fastest; empty when hashing.
    direct: Vec<(u32, u32)>,
    stamp: u32,
    /// Lattice points per axis (x, y) of the direct table.
    points: [usize; 2],
    map: LatticeMap,
}

impl PointIndex {
    /// Forgets every point and prepares for a lattice of `points` points per axis, keeping the
    /// memory.
    pub(crate) fn reset(&mut self, points: [usize; 3]) {
        self.map.clear();
        let total = points.iter().try_fold(1usize, |n, &p| n.checked_mul(p)).unwrap_or(usize::MAX);
        if total > DIRECT_MAX_POINTS {
            self.direct = Vec::new();
            return;
        }
        self.points = [points[0], points[1]];
        if self.direct.len() < total {
            self.direct.clear();
            self.direct.resize(total, (0, 0));
            self.stamp = 0;
        }
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            // after 2³² uses the stamps wrap: forget them for real
            self.direct.fill((0, 0));
            self.stamp = 1;
        }
    }

    #[inline(always)]
    fn flat(&self, p: [u32; 3]) -> usize {
        p[0] as usize + self.points[0] * (p[1] as usize + self.points[1] * p[2] as usize)
    }

    /// The bytes held.
    pub(crate) fn bytes(&self) -> usize {
        self.direct.capacity() * 8 + self.map.bytes()
    }

    /// The value of `p`, inserting `value` first if `p` is new; the flag says whether it was.
    #[inline(always)]
    pub(crate) fn get_or_insert(&mut self, p: [u32; 3], value: u32) -> (u32, bool) {
        if self.direct.is_empty() {
            return self.map.get_or_insert(point_key(p), value);
        }
        let i = self.flat(p);
        let stamp = self.stamp;
        let slot = &mut self.direct[i];
        if slot.0 == stamp {
            (slot.1, false)
        } else {
            *slot = (stamp, value);
            (value, true)
        }
    }

    /// The value of `p`, if present.
    #[inline(always)]
    pub(crate) fn get(&self, p: [u32; 3]) -> Option<u32> {
        if self.direct.is_empty() {
            return self.map.get(point_key(p));
        }
        let slot = self.direct[self.flat(p)];
        (slot.0 == self.stamp).then_some(slot.1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use isotrace_geom::test_random::SplitMix;
    use std::collections::HashMap;

    #[test]
    fn agrees_with_the_standard_map_through_growth_and_clearing() {
        let mut map = LatticeMap::default();
        let mut reference = HashMap::new();
        let mut rng = SplitMix(1);
        for round in 0..3 {
            for n in 0..5000u32 {
                let state = rng.next_u64();
                let p = [(state >> 20) as u32 & 63, (state >> 30) as u32 & 63, (state >> 40) as u32 & 63];
                let key = point_key(p);
                let expected = *reference.entry(key).or_insert(n);
                assert_eq!(map.get_or_insert(key, n), (expected, expected == n), "round {round}");
                assert_eq!(map.get(key), Some(expected));
            }
            assert_eq!(map.len(), reference.len());
            assert_eq!(map.get(point_key([64, 64, 64])), None);
            map.clear();
            reference.clear();
            assert_eq!(map.len(), 0);
            assert_eq!(map.get(point_key([1, 2, 3])), None);
        }
    }

    #[test]
    fn the_direct_and_the_hashed_index_agree() {
        let mut small = PointIndex::default();
        let mut large = PointIndex::default();
        for round in 0..3u32 {
            small.reset([9, 7, 5]);
            large.reset([2000, 2000, 2000]);
            assert!(!small.direct.is_empty() && large.direct.is_empty());
            for n in 0..400u32 {
                let p = [(n * 7 + round) % 9, (n * 3) % 7, (n / 11) % 5];
                let a = small.get_or_insert(p, n);
                assert_eq!(a, large.get_or_insert(p, n), "{p:?}");
                assert_eq!(small.get(p), Some(a.0));
                assert_eq!(large.get(p), Some(a.0));
            }
            assert_eq!(small.get([8, 6, 4]).is_some(), large.get([8, 6, 4]).is_some());
        }
        // stamps that wrap are forgotten for real
        small.stamp = u32::MAX;
        small.reset([9, 7, 5]);
        assert_eq!(small.get([0, 0, 0]), None);
    }

    #[test]
    fn keys_round_trip_and_stay_distinct() {
        let p = [MAX_COORD, 0, 12345];
        assert_eq!(key_point(point_key(p)), p);
        assert!(point_key([MAX_COORD; 3]) <= MAX_KEY);
        assert_ne!(point_key([1, 0, 0]), point_key([0, 1, 0]));
    }
}
