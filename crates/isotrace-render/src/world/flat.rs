//! The small-scene intersector: a world of few objects tests its rectangles eight at a time (a
//! parallelogram test in lane-wise arithmetic that the compiler turns into SIMD), its cubes four
//! at a time (the slab test in each cube's frame) and its other shapes one by one.

use super::Object;
use crate::shape::Shape;
use glam::Vec3;

/// The lanes of a [`QuadGroup`]: eight, one AVX2 vector (two SSE ones without AVX2).
const LANES: usize = 8;

/// Eight parallelograms as structure of arrays (an empty lane has a NaN center, which no ray
/// hits), tested in one pass of lane-wise arithmetic that the compiler turns into SIMD.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub(crate) struct QuadGroup {
    pub(crate) center: [[f32; LANES]; 3],
    pub(crate) normal: [[f32; LANES]; 3],
    pub(crate) f1: [[f32; LANES]; 3],
    pub(crate) f2: [[f32; LANES]; 3],
    pub(crate) object: [u32; LANES],
}

impl QuadGroup {
    const EMPTY: QuadGroup = QuadGroup {
        center: [[f32::NAN; LANES]; 3],
        normal: [[0.0; LANES]; 3],
        f1: [[0.0; LANES]; 3],
        f2: [[0.0; LANES]; 3],
        object: [u32::MAX; LANES],
    };

    /// Per lane the ray parameter of the hit in `(tmin, tmax]`, or infinity.
    #[inline(always)]
    pub(super) fn hits(&self, o: [f32; 3], d: [f32; 3], tmin: f32, tmax: f32) -> [f32; LANES] {
        let mut out = [0.0f32; LANES];
        for (k, slot) in out.iter_mut().enumerate() {
            let (px, py, pz) = (self.center[0][k] - o[0], self.center[1][k] - o[1], self.center[2][k] - o[2]);
            let (nx, ny, nz) = (self.normal[0][k], self.normal[1][k], self.normal[2][k]);
            let denom = d[0] * nx + d[1] * ny + d[2] * nz;
            let t = (px * nx + py * ny + pz * nz) / denom;
            // the hit relative to the center: o + t d − c
            let (qx, qy, qz) = (t * d[0] - px, t * d[1] - py, t * d[2] - pz);
            let a = qx * self.f1[0][k] + qy * self.f1[1][k] + qz * self.f1[2][k];
            let b = qx * self.f2[0][k] + qy * self.f2[1][k] + qz * self.f2[2][k];
            let inside = (t > tmin) & (t <= tmax) & (a.abs() <= 1.0) & (b.abs() <= 1.0);
            *slot = if inside { t } else { f32::INFINITY };
        }
        out
    }

    /// The lanes that hold a parallelogram (they come first).
    pub(crate) fn used(&self) -> usize {
        self.object.iter().take_while(|&&o| o != u32::MAX).count()
    }

    pub(super) fn normal(&self, lane: usize) -> Vec3 {
        Vec3::new(self.normal[0][lane], self.normal[1][lane], self.normal[2][lane])
    }
}

/// The lanes of a [`BoxGroup`]: four, one SSE vector (small scenes have few cubes).
const BOX_LANES: usize = 4;

/// Four cubes (`[-1, 1]³` under an affine map) as structure of arrays, for the slab test in the
/// cube's own frame (an empty lane has NaN coefficients, which no ray hits).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
pub(crate) struct BoxGroup {
    /// `to_object`'s linear part, `linear[i][j]` the coefficient of world axis j in object axis i.
    pub(crate) linear: [[[f32; BOX_LANES]; 3]; 3],
    pub(crate) translation: [[f32; BOX_LANES]; 3],
    /// The outward world normal of each `+axis` face (the `−axis` face's is its negation).
    pub(crate) normals: [[Vec3; 3]; BOX_LANES],
    pub(crate) object: [u32; BOX_LANES],
}

impl BoxGroup {
    const EMPTY: BoxGroup = BoxGroup {
        linear: [[[f32::NAN; BOX_LANES]; 3]; 3],
        translation: [[f32::NAN; BOX_LANES]; 3],
        normals: [[Vec3::ZERO; 3]; BOX_LANES],
        object: [u32::MAX; BOX_LANES],
    };

    /// Lane `k`'s slab intervals: per object axis the ray parameters of the near and far planes
    /// (an axis the ray runs along inside its slab constrains nothing), and the direction in the
    /// cube's frame.
    #[inline(always)]
    fn slabs(&self, k: usize, o: [f32; 3], d: [f32; 3]) -> ([f32; 3], [f32; 3], [f32; 3]) {
        let (mut near, mut far, mut local) = ([0.0f32; 3], [0.0f32; 3], [0.0f32; 3]);
        for i in 0..3 {
            let m = &self.linear[i];
            let lo = m[0][k] * o[0] + m[1][k] * o[1] + m[2][k] * o[2] + self.translation[i][k];
            let ld = m[0][k] * d[0] + m[1][k] * d[1] + m[2][k] * d[2];
            let inv = 1.0 / ld;
            let (a, b) = ((-1.0 - lo) * inv, (1.0 - lo) * inv);
            // (NaN: the ray runs in the slab's plane)
            let clean = !a.is_nan() && !b.is_nan();
            near[i] = if !clean {
                f32::NEG_INFINITY
            } else if a < b {
                a
            } else {
                b
            };
            far[i] = if !clean {
                f32::INFINITY
            } else if a < b {
                b
            } else {
                a
            };
            local[i] = ld;
        }
        (near, far, local)
    }

    /// Per lane the ray parameter of the hit in `(tmin, tmax]` (where the ray enters, or leaves
    /// when it starts inside), or infinity.
    #[inline(always)]
    pub(super) fn hits(&self, o: [f32; 3], d: [f32; 3], tmin: f32, tmax: f32) -> [f32; BOX_LANES] {
        let mut out = [0.0f32; BOX_LANES];
        for (k, slot) in out.iter_mut().enumerate() {
            let (near, far, _) = self.slabs(k, o, d);
            let (tn, tf) = entry_exit(near, far);
            let t = if tn > tmin { tn } else { tf };
            *slot = if tn <= tf && t > tmin && t <= tmax { t } else { f32::INFINITY };
        }
        out
    }

    /// [`BoxGroup::hits`] with each lane's face: `2 · axis + 1` for the `+axis` face, `2 · axis`
    /// for the `−axis` one (the face of the plane that gave the hit: against the direction where
    /// the ray enters, along it where it leaves), found lane-wise with the hits.
    #[inline(always)]
    pub(super) fn hits_and_faces(
        &self,
        o: [f32; 3],
        d: [f32; 3],
        tmin: f32,
        tmax: f32,
    ) -> ([f32; BOX_LANES], [u32; BOX_LANES]) {
        let (mut out, mut faces) = ([0.0f32; BOX_LANES], [0u32; BOX_LANES]);
        for k in 0..BOX_LANES {
            let (near, far, local) = self.slabs(k, o, d);
            let (tn, tf) = entry_exit(near, far);
            let entering = tn > tmin;
            let (planes, t) = if entering { (near, tn) } else { (far, tf) };
            out[k] = if tn <= tf && t > tmin && t <= tmax { t } else { f32::INFINITY };
            let (on_x, on_y) = (planes[0] == t, planes[1] == t);
            let axis = if on_x {
                0
            } else if on_y {
                1
            } else {
                2
            };
            let along = if on_x {
                local[0]
            } else if on_y {
                local[1]
            } else {
                local[2]
            };
            let plus = if entering { along < 0.0 } else { along > 0.0 };
            faces[k] = 2 * axis + u32::from(plus);
        }
        (out, faces)
    }

    /// The lanes that hold a cube (they come first).
    pub(crate) fn used(&self) -> usize {
        self.object.iter().take_while(|&&o| o != u32::MAX).count()
    }

    /// The outward unit normal of lane `k`'s face `face` (as [`BoxGroup::hits_and_faces`] names it).
    #[inline(always)]
    pub(super) fn normal(&self, k: usize, face: u32) -> Vec3 {
        let n = self.normals[k][(face / 2) as usize];
        if face % 2 == 1 { n } else { -n }
    }
}

/// The last entry and the first exit of three slab intervals.
#[inline(always)]
fn entry_exit(near: [f32; 3], far: [f32; 3]) -> (f32, f32) {
    let max = |a: f32, b: f32| if a > b { a } else { b };
    let min = |a: f32, b: f32| if a < b { a } else { b };
    (max(max(near[0], near[1]), near[2]), min(min(far[0], far[1]), far[2]))
}

/// The nearest of the lanes' distances and its lane (the lowest among equals); `None` if all are
/// infinite.
#[inline(always)]
pub(super) fn nearest_lane<const N: usize>(t: &[f32; N]) -> Option<(usize, f32)> {
    let mut nearest = f32::INFINITY;
    for &x in t {
        nearest = nearest.min(x);
    }
    (nearest < f32::INFINITY).then(|| (t.iter().position(|&x| x == nearest).unwrap_or(0), nearest))
}

/// The small-scene intersector: the parallelograms (rectangles) eight at a time, the cubes four
/// at a time, the other shapes one by one.
#[derive(Clone, Debug, Default)]
pub(super) struct Flat {
    pub(super) groups: Vec<QuadGroup>,
    pub(super) boxes: Vec<BoxGroup>,
    pub(super) others: Vec<u32>,
}

impl Flat {
    pub(super) fn new(objects: &[Object]) -> Flat {
        let mut quads = Vec::new();
        let mut cubes = Vec::new();
        let mut others = Vec::new();
        for (k, o) in objects.iter().enumerate() {
            match &o.shape {
                Shape::Rectangle(r) => quads.push((k as u32, r.quad())),
                Shape::Cuboid(c) => cubes.push((k as u32, c)),
                Shape::Sphere(_) | Shape::Implicit(_) | Shape::Mesh(_) => others.push(k as u32),
            }
        }
        let groups = quads
            .chunks(LANES)
            .map(|chunk| {
                let mut g = QuadGroup::EMPTY;
                for (lane, (object, q)) in chunk.iter().enumerate() {
                    for a in 0..3 {
                        g.center[a][lane] = q.center[a];
                        g.normal[a][lane] = q.normal[a];
                        g.f1[a][lane] = q.f1[a];
                        g.f2[a][lane] = q.f2[a];
                    }
                    g.object[lane] = *object;
                }
                g
            })
            .collect();
        let boxes = cubes
            .chunks(BOX_LANES)
            .map(|chunk| {
                let mut g = BoxGroup::EMPTY;
                for (lane, (object, c)) in chunk.iter().enumerate() {
                    let (linear, translation, normals) = c.slab_frame();
                    for i in 0..3 {
                        for (j, &coefficient) in linear[i].iter().enumerate() {
                            g.linear[i][j][lane] = coefficient;
                        }
                        g.translation[i][lane] = translation[i];
                    }
                    g.normals[lane] = normals;
                    g.object[lane] = *object;
                }
                g
            })
            .collect();
        Flat { groups, boxes, others }
    }
}
