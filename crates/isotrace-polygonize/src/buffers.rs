//! Allocation that refuses instead of aborting, and cutting one buffer into per-task pieces: what
//! every polygonizer's parallel passes use to size and share their output.

use crate::PolygonizeError;

/// Splits `s` into consecutive pieces of the given lengths.
pub(crate) fn split_lengths<T>(mut s: &mut [T], lengths: impl Iterator<Item = usize>) -> Vec<&mut [T]> {
    let mut out = Vec::new();
    for len in lengths {
        let (head, tail) = std::mem::take(&mut s).split_at_mut(len);
        out.push(head);
        s = tail;
    }
    out
}

/// Splits a mesh's vertex positions and normals into consecutive pieces of the given lengths, as
/// pairs; without `normals` (and so with `nrm` empty) every normal piece is empty.
pub(crate) fn split_vertex_slabs<'a, T>(
    pos: &'a mut [T],
    nrm: &'a mut [T],
    normals: bool,
    lengths: impl Iterator<Item = usize> + Clone,
) -> Vec<(&'a mut [T], &'a mut [T])> {
    let count = lengths.clone().count();
    let pos = split_lengths(pos, lengths.clone());
    let nrm: Vec<&mut [T]> =
        if normals { split_lengths(nrm, lengths) } else { (0..count).map(|_| &mut [][..]).collect() };
    pos.into_iter().zip(nrm).collect()
}

/// `[0, c₀, c₀ + c₁, ...]`: the running totals of `len` counts, or an error when the memory
/// cannot be had.
pub(crate) fn prefix_sums(counts: impl Iterator<Item = u64>, len: usize) -> Result<Vec<u64>, PolygonizeError> {
    let mut sums: Vec<u64> = try_zeroed(len + 1, "row offsets")?;
    for (r, c) in counts.enumerate() {
        sums[r + 1] = sums[r] + c;
    }
    Ok(sums)
}

/// `len` default values, or [`PolygonizeError::OutOfMemory`] naming `what` when the memory cannot
/// be reserved.
pub(crate) fn try_zeroed<T: Clone + Default>(len: usize, what: &'static str) -> Result<Vec<T>, PolygonizeError> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| PolygonizeError::OutOfMemory {
        what,
        bytes: (len as u64).saturating_mul(std::mem::size_of::<T>() as u64),
    })?;
    v.resize(len, T::default());
    Ok(v)
}

/// `len` zeros, from zeroed memory (fresh pages from the system, no memset), or an error naming `what`.
pub(crate) fn zeroed<T: bytemuck::Zeroable + Copy>(len: usize, what: &'static str) -> Result<Vec<T>, PolygonizeError> {
    let bytes = (len as u64).saturating_mul(std::mem::size_of::<T>() as u64);
    if bytes > isize::MAX as u64 {
        return Err(PolygonizeError::OutOfMemory { what, bytes });
    }
    Ok(bytemuck::allocation::zeroed_vec(len))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_lengths_cuts_in_order() {
        let mut v = [1, 2, 3, 4, 5, 6];
        let parts = split_lengths(&mut v, [2usize, 0, 3, 1].into_iter());
        assert_eq!(parts.iter().map(|p| p.len()).collect::<Vec<_>>(), vec![2, 0, 3, 1]);
        assert_eq!(parts[2], &[3, 4, 5]);
    }

    #[test]
    fn prefix_sums_start_at_zero_and_end_with_the_total() {
        assert_eq!(prefix_sums([3u64, 0, 2].into_iter(), 3).unwrap(), vec![0, 3, 3, 5]);
        assert_eq!(prefix_sums(std::iter::empty(), 0).unwrap(), vec![0]);
    }

    #[test]
    fn vertex_slabs_pair_positions_with_normals_or_nothing() {
        let (mut pos, mut nrm) = ([1, 2, 3, 4, 5], [10, 20, 30, 40, 50]);
        let slabs = split_vertex_slabs(&mut pos, &mut nrm, true, [3usize, 0, 2].into_iter());
        let lengths: Vec<_> = slabs.iter().map(|(p, n)| (p.len(), n.len())).collect();
        assert_eq!(lengths, vec![(3, 3), (0, 0), (2, 2)]);
        assert_eq!((&*slabs[2].0, &*slabs[2].1), (&[4, 5][..], &[40, 50][..]));
        let slabs = split_vertex_slabs(&mut pos, &mut [], false, [3usize, 0, 2].into_iter());
        let lengths: Vec<_> = slabs.iter().map(|(p, n)| (p.len(), n.len())).collect();
        assert_eq!(lengths, vec![(3, 0), (0, 0), (2, 0)]);
    }

    #[test]
    fn an_impossible_allocation_is_refused() {
        let e = try_zeroed::<u64>(usize::MAX / 4, "a test buffer").unwrap_err();
        assert!(matches!(e, PolygonizeError::OutOfMemory { what: "a test buffer", .. }), "{e}");
        let e = zeroed::<u64>(usize::MAX / 4, "a test buffer").unwrap_err();
        assert!(matches!(e, PolygonizeError::OutOfMemory { what: "a test buffer", .. }), "{e}");
        assert_eq!(zeroed::<u32>(5, "five").unwrap(), vec![0; 5]);
    }
}
