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
    fn an_impossible_allocation_is_refused() {
        let e = try_zeroed::<u64>(usize::MAX / 4, "a test buffer").unwrap_err();
        assert!(matches!(e, PolygonizeError::OutOfMemory { what: "a test buffer", .. }), "{e}");
        let e = zeroed::<u64>(usize::MAX / 4, "a test buffer").unwrap_err();
        assert!(matches!(e, PolygonizeError::OutOfMemory { what: "a test buffer", .. }), "{e}");
        assert_eq!(zeroed::<u32>(5, "five").unwrap(), vec![0; 5]);
    }
}
