//! The vertex numbering of a cell row's edges, in O(1) a cell, for the drivers that number each point
//! row's crossed edges in order (the dense field driver and the volume engine).

/// The vertex ids of the 12 edges of each cell along a cell row, for drivers that number a point
/// row's vertices x-edges first, then y-, then z-edges, each by x: the first id of each kind on the
/// four point rows around the cell row, and running counts of the crossed edges already passed.
/// Cells must be visited by increasing x; cells with no crossed edge may be skipped (they pass none).
pub(crate) struct EdgeIds {
    /// The first x-edge vertex of point rows (j, k), (j + 1, k), (j, k + 1), (j + 1, k + 1).
    x: [u32; 4],
    /// The first y-edge vertex of rows (j, k) and (j, k + 1); the first z-edge vertex of rows
    /// (j, k) and (j + 1, k).
    y: [u32; 2],
    z: [u32; 2],
    /// Crossed edges passed so far on each of those.
    cx: [u32; 4],
    cy: [u32; 2],
    cz: [u32; 2],
}

impl EdgeIds {
    /// The numbering of a cell row whose four point rows start their x-, y- and z-edge vertices at
    /// `first(row, axis)` (row 0..4 as in [`EdgeIds::x`]).
    #[inline]
    pub(crate) fn new(first: impl Fn(usize, usize) -> u32) -> Self {
        Self {
            x: std::array::from_fn(|q| first(q, 0)),
            y: [first(0, 1), first(2, 1)],
            z: [first(0, 2), first(1, 2)],
            cx: [0; 4],
            cy: [0; 2],
            cz: [0; 2],
        }
    }

    /// The ids of the next cell's edges (0..12, in the table's edge order; the rest zero, for the
    /// cell's interior vertices) given its crossed-edge mask, and moves past it.
    #[inline]
    pub(crate) fn next(&mut self, crossed: u16) -> [u32; 16] {
        let cr = crossed as u32;
        let bit = |e: u32| (cr >> e) & 1;
        let mut id = [0u32; 16];
        for (e, ((slot, &first), passed)) in id.iter_mut().zip(&self.x).zip(&mut self.cx).enumerate() {
            *slot = first + *passed;
            *passed += bit(e as u32);
        }
        id[4] = self.y[0] + self.cy[0];
        id[5] = id[4] + bit(4);
        id[6] = self.y[1] + self.cy[1];
        id[7] = id[6] + bit(6);
        id[8] = self.z[0] + self.cz[0];
        id[9] = id[8] + bit(8);
        id[10] = self.z[1] + self.cz[1];
        id[11] = id[10] + bit(10);
        self.cy[0] += bit(4);
        self.cy[1] += bit(6);
        self.cz[0] += bit(8);
        self.cz[1] += bit(10);
        id
    }

    /// The crossed x-edges passed on each of the four point rows (all of them, after the row).
    pub(crate) fn x_passed(&self) -> [u32; 4] {
        self.cx
    }
}
