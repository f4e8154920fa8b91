//! Eight lanes of `f32`, `u32` and masks on AVX2 registers, with the arithmetic of Rust's scalar
//! `f32` lane by lane: IEEE add, subtract, multiply, divide and square root (the same bits as the
//! scalar operations, no fused multiply-adds), comparisons that are false on NaN (`!=` true), and
//! `min` / `max` / selects written to give what the scalar code's `f32::min`, `f32::max` and
//! `if a > b { a } else { b }` give.
//!
//! A value of these types proves that the CPU has AVX2 and FMA: the constructors that make one
//! from scalars or memory (`splat`, `load`, `gather`) take the [`Avx2`] token, and every other
//! operation starts from a value that exists already. So each operation may run its intrinsic in
//! an `unsafe` block whose one justification is that token, and the types are safe to use from any
//! code. Every function is `#[inline(always)]`: inlined into a function compiled for AVX2 and FMA
//! (the lanes' `PathLanes::render_row`), the intrinsics inline in turn and each operation is one
//! instruction.

use isotrace_geom::cpu::Avx2;
use std::arch::x86_64::*;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Eight `f32` lanes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct F8(__m256);

/// Eight `u32` lanes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct U8(__m256i);

/// Eight lane masks (all ones: true).
#[derive(Clone, Copy, Debug)]
pub(crate) struct M8(__m256);

impl F8 {
    /// Every lane `x`.
    #[inline(always)]
    pub(crate) fn splat(_: Avx2, x: f32) -> F8 {
        // SAFETY: the token proves that the CPU has AVX2 and FMA.
        unsafe { F8(_mm256_set1_ps(x)) }
    }

    /// Every lane 0 (a value at hand is the proof of AVX2).
    #[inline(always)]
    pub(crate) fn zero(self) -> F8 {
        // SAFETY: `self` exists, so the CPU has AVX2 (see the module page).
        unsafe { F8(_mm256_setzero_ps()) }
    }

    /// The lanes of an array.
    #[inline(always)]
    pub(crate) fn load(_: Avx2, a: &[f32; 8]) -> F8 {
        // SAFETY: the token proves that the CPU has AVX2 and FMA.
        unsafe { F8(_mm256_loadu_ps(a.as_ptr())) }
    }

    /// The lanes as an array.
    #[inline(always)]
    pub(crate) fn store(self, a: &mut [f32; 8]) {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { _mm256_storeu_ps(a.as_mut_ptr(), self.0) }
    }

    /// `table[index]` in each lane (every index must be in the table).
    #[inline(always)]
    pub(crate) fn gather(_: Avx2, table: &[f32], index: U8) -> F8 {
        debug_assert!(index.to_array().iter().all(|&i| (i as usize) < table.len()));
        // SAFETY: the token proves that the CPU has AVX2 and FMA.
        unsafe { F8(_mm256_i32gather_ps::<4>(table.as_ptr(), index.0)) }
    }

    /// The square root.
    #[inline(always)]
    pub(crate) fn sqrt(self) -> F8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { F8(_mm256_sqrt_ps(self.0)) }
    }

    /// The absolute value.
    #[inline(always)]
    pub(crate) fn abs(self) -> F8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { F8(_mm256_andnot_ps(_mm256_set1_ps(-0.0), self.0)) }
    }

    /// `f32::max(self, c)` for a `c` that is not NaN (a NaN lane gives `c`).
    #[inline(always)]
    pub(crate) fn max_const(self, c: f32) -> F8 {
        // (maxps answers its second operand where the first is NaN)
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { F8(_mm256_max_ps(self.0, _mm256_set1_ps(c))) }
    }

    /// `f32::min(self, c)` for a `c` that is not NaN (a NaN lane gives `c`).
    #[inline(always)]
    pub(crate) fn min_const(self, c: f32) -> F8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { F8(_mm256_min_ps(self.0, _mm256_set1_ps(c))) }
    }

    /// `if self > o { self } else { o }` (the scalar code's `max` of slab bounds).
    #[inline(always)]
    pub(crate) fn if_greater(self, o: F8) -> F8 {
        self.gt(o).select(self, o)
    }

    /// `if self < o { self } else { o }`.
    #[inline(always)]
    pub(crate) fn if_less(self, o: F8) -> F8 {
        self.lt(o).select(self, o)
    }

    /// `1.0f32.copysign(self)`.
    #[inline(always)]
    pub(crate) fn sign_one(self) -> F8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe {
            let sign = _mm256_and_ps(self.0, _mm256_set1_ps(-0.0));
            F8(_mm256_or_ps(sign, _mm256_set1_ps(1.0)))
        }
    }

    /// `self < o`.
    #[inline(always)]
    pub(crate) fn lt(self, o: F8) -> M8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { M8(_mm256_cmp_ps::<_CMP_LT_OQ>(self.0, o.0)) }
    }

    /// `self <= o`.
    #[inline(always)]
    pub(crate) fn le(self, o: F8) -> M8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { M8(_mm256_cmp_ps::<_CMP_LE_OQ>(self.0, o.0)) }
    }

    /// `self > o`.
    #[inline(always)]
    pub(crate) fn gt(self, o: F8) -> M8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { M8(_mm256_cmp_ps::<_CMP_GT_OQ>(self.0, o.0)) }
    }

    /// `self >= o`.
    #[inline(always)]
    pub(crate) fn ge(self, o: F8) -> M8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { M8(_mm256_cmp_ps::<_CMP_GE_OQ>(self.0, o.0)) }
    }

    /// `self == o`.
    #[inline(always)]
    pub(crate) fn eq(self, o: F8) -> M8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { M8(_mm256_cmp_ps::<_CMP_EQ_OQ>(self.0, o.0)) }
    }

    /// `self != o` (true where either is NaN).
    #[inline(always)]
    pub(crate) fn ne(self, o: F8) -> M8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { M8(_mm256_cmp_ps::<_CMP_NEQ_UQ>(self.0, o.0)) }
    }

    /// `self.is_nan()`.
    #[inline(always)]
    pub(crate) fn is_nan(self) -> M8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { M8(_mm256_cmp_ps::<_CMP_UNORD_Q>(self.0, self.0)) }
    }

    /// The bits, as `f32::to_bits`.
    #[inline(always)]
    pub(crate) fn to_bits(self) -> U8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { U8(_mm256_castps_si256(self.0)) }
    }

    /// The float of the bits, as `f32::from_bits`.
    #[inline(always)]
    pub(crate) fn from_bits(b: U8) -> F8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { F8(_mm256_castsi256_ps(b.0)) }
    }

    /// `self as i32` for lanes within the range of `i32` (truncated toward zero), as bits.
    #[inline(always)]
    pub(crate) fn to_i32_bits(self) -> U8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { U8(_mm256_cvttps_epi32(self.0)) }
    }
}

impl U8 {
    /// Every lane `x`.
    #[inline(always)]
    pub(crate) fn splat(_: Avx2, x: u32) -> U8 {
        // SAFETY: the token proves that the CPU has AVX2 and FMA.
        unsafe { U8(_mm256_set1_epi32(x as i32)) }
    }

    /// The lanes of an array.
    #[inline(always)]
    pub(crate) fn load(_: Avx2, a: &[u32; 8]) -> U8 {
        // SAFETY: the token proves that the CPU has AVX2 and FMA.
        unsafe { U8(_mm256_loadu_si256(a.as_ptr().cast())) }
    }

    /// The lanes as an array.
    #[inline(always)]
    pub(crate) fn store(self, a: &mut [u32; 8]) {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { _mm256_storeu_si256(a.as_mut_ptr().cast(), self.0) }
    }

    /// The lanes as an array.
    #[inline(always)]
    pub(crate) fn to_array(self) -> [u32; 8] {
        let mut a = [0; 8];
        self.store(&mut a);
        a
    }

    /// The wrapping sum.
    #[inline(always)]
    pub(crate) fn wrapping_add(self, o: U8) -> U8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { U8(_mm256_add_epi32(self.0, o.0)) }
    }

    /// The wrapping difference.
    #[inline(always)]
    pub(crate) fn wrapping_sub(self, o: U8) -> U8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { U8(_mm256_sub_epi32(self.0, o.0)) }
    }

    /// The bitwise exclusive or.
    #[inline(always)]
    pub(crate) fn xor(self, o: U8) -> U8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { U8(_mm256_xor_si256(self.0, o.0)) }
    }

    /// The high and low halves of `self · m` in each lane (the 64-bit product).
    #[inline(always)]
    pub(crate) fn mul_hi_lo(self, m: u32) -> (U8, U8) {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe {
            let m = _mm256_set1_epi32(m as i32);
            // the even lanes' products, then the odd lanes' (each 64 bits wide)
            let even = _mm256_mul_epu32(self.0, m);
            let odd = _mm256_mul_epu32(_mm256_srli_epi64::<32>(self.0), m);
            let hi = _mm256_blend_epi32::<0b1010_1010>(_mm256_srli_epi64::<32>(even), odd);
            let lo = _mm256_blend_epi32::<0b1010_1010>(even, _mm256_slli_epi64::<32>(odd));
            (U8(hi), U8(lo))
        }
    }

    /// `unit_float` of each lane: its top 24 bits over 2²⁴.
    #[inline(always)]
    pub(crate) fn unit_float(self) -> F8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe {
            let top = _mm256_srli_epi32::<8>(self.0);
            F8(_mm256_mul_ps(_mm256_cvtepi32_ps(top), _mm256_set1_ps(1.0 / (1u32 << 24) as f32)))
        }
    }

    /// `self == o`.
    #[inline(always)]
    pub(crate) fn eq(self, o: U8) -> M8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { M8(_mm256_castsi256_ps(_mm256_cmpeq_epi32(self.0, o.0))) }
    }

    /// `self < o` for lanes below 2³¹.
    #[inline(always)]
    pub(crate) fn lt_small(self, o: U8) -> M8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { M8(_mm256_castsi256_ps(_mm256_cmpgt_epi32(o.0, self.0))) }
    }

    /// `self > o` for lanes below 2³¹.
    #[inline(always)]
    pub(crate) fn gt_small(self, o: U8) -> M8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { M8(_mm256_castsi256_ps(_mm256_cmpgt_epi32(self.0, o.0))) }
    }

    /// Lane-wise `if m { a } else { b }`.
    #[inline(always)]
    pub(crate) fn select(m: M8, a: U8, b: U8) -> U8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { U8(_mm256_castps_si256(_mm256_blendv_ps(_mm256_castsi256_ps(b.0), _mm256_castsi256_ps(a.0), m.0))) }
    }
}

impl M8 {
    /// Every lane `x`.
    #[inline(always)]
    pub(crate) fn splat(_: Avx2, x: bool) -> M8 {
        // SAFETY: the token proves that the CPU has AVX2 and FMA.
        unsafe { M8(_mm256_castsi256_ps(_mm256_set1_epi32(-i32::from(x)))) }
    }

    /// The lanes of an array.
    #[inline(always)]
    pub(crate) fn load(_: Avx2, a: &[bool; 8]) -> M8 {
        let bits = a.map(|b| -i32::from(b));
        // SAFETY: the token proves that the CPU has AVX2 and FMA.
        unsafe { M8(_mm256_castsi256_ps(_mm256_loadu_si256(bits.as_ptr().cast()))) }
    }

    /// The lanes as a bit mask, lane `k` in bit `k`.
    #[inline(always)]
    pub(crate) fn bits(self) -> u32 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { _mm256_movemask_ps(self.0) as u32 }
    }

    /// The lanes as an array.
    #[inline(always)]
    pub(crate) fn to_array(self) -> [bool; 8] {
        let bits = self.bits();
        std::array::from_fn(|k| bits >> k & 1 == 1)
    }

    /// Whether any lane is true.
    #[inline(always)]
    pub(crate) fn any(self) -> bool {
        self.bits() != 0
    }

    /// 1 where true, 0 where false.
    #[inline(always)]
    pub(crate) fn ones(self) -> U8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { U8(_mm256_srli_epi32::<31>(_mm256_castps_si256(self.0))) }
    }

    /// Lane-wise `if self { a } else { b }`.
    #[inline(always)]
    pub(crate) fn select(self, a: F8, b: F8) -> F8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { F8(_mm256_blendv_ps(b.0, a.0, self.0)) }
    }

    /// `!self && o`.
    #[inline(always)]
    pub(crate) fn not_then(self, o: M8) -> M8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { M8(_mm256_andnot_ps(self.0, o.0)) }
    }

    /// `self && !o`.
    #[inline(always)]
    pub(crate) fn and_not(self, o: M8) -> M8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { M8(_mm256_andnot_ps(o.0, self.0)) }
    }
}

macro_rules! float_ops {
    ($($trait:ident $method:ident $intrinsic:ident),*) => {$(
        impl $trait for F8 {
            type Output = F8;
            #[inline(always)]
            fn $method(self, o: F8) -> F8 {
                // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
                unsafe { F8($intrinsic(self.0, o.0)) }
            }
        }
        impl $trait<f32> for F8 {
            type Output = F8;
            #[inline(always)]
            fn $method(self, o: f32) -> F8 {
                // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
                unsafe { F8($intrinsic(self.0, _mm256_set1_ps(o))) }
            }
        }
        impl $trait<F8> for f32 {
            type Output = F8;
            #[inline(always)]
            fn $method(self, o: F8) -> F8 {
                // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
                unsafe { F8($intrinsic(_mm256_set1_ps(self), o.0)) }
            }
        }
    )*};
}

float_ops!(Add add _mm256_add_ps, Sub sub _mm256_sub_ps, Mul mul _mm256_mul_ps, Div div _mm256_div_ps);

impl Neg for F8 {
    type Output = F8;
    #[inline(always)]
    fn neg(self) -> F8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { F8(_mm256_xor_ps(self.0, _mm256_set1_ps(-0.0))) }
    }
}

impl BitAnd for M8 {
    type Output = M8;
    #[inline(always)]
    fn bitand(self, o: M8) -> M8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { M8(_mm256_and_ps(self.0, o.0)) }
    }
}

impl BitOr for M8 {
    type Output = M8;
    #[inline(always)]
    fn bitor(self, o: M8) -> M8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { M8(_mm256_or_ps(self.0, o.0)) }
    }
}

impl Not for M8 {
    type Output = M8;
    #[inline(always)]
    fn not(self) -> M8 {
        // SAFETY: a lane value exists only where the CPU has AVX2 and FMA (see the module page).
        unsafe { M8(_mm256_xor_ps(self.0, _mm256_castsi256_ps(_mm256_set1_epi32(-1)))) }
    }
}

/// Three coordinates of eight lanes, with glam's `Vec3` arithmetic lane by lane (the same order
/// of operations: `dot` is `(x·x' + y·y') + z·z'`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct V8 {
    pub(crate) x: F8,
    pub(crate) y: F8,
    pub(crate) z: F8,
}

impl V8 {
    /// Every lane `v`.
    #[inline(always)]
    pub(crate) fn splat(avx: Avx2, v: glam::Vec3) -> V8 {
        V8 { x: F8::splat(avx, v.x), y: F8::splat(avx, v.y), z: F8::splat(avx, v.z) }
    }

    /// Every lane the `j`-th entries of three arrays (a structure of arrays' element `j`).
    #[inline(always)]
    pub(crate) fn splat_lane<const N: usize>(avx: Avx2, a: &[[f32; N]; 3], j: usize) -> V8 {
        V8 { x: F8::splat(avx, a[0][j]), y: F8::splat(avx, a[1][j]), z: F8::splat(avx, a[2][j]) }
    }

    /// `table[i][index]` in each lane for `i` in 0..3.
    #[inline(always)]
    pub(crate) fn gather(avx: Avx2, table: &[Vec<f32>; 3], index: U8) -> V8 {
        V8 {
            x: F8::gather(avx, &table[0], index),
            y: F8::gather(avx, &table[1], index),
            z: F8::gather(avx, &table[2], index),
        }
    }

    /// The lanes of three arrays.
    #[inline(always)]
    pub(crate) fn load(avx: Avx2, a: &[[f32; 8]; 3]) -> V8 {
        V8 { x: F8::load(avx, &a[0]), y: F8::load(avx, &a[1]), z: F8::load(avx, &a[2]) }
    }

    /// The lanes into three arrays.
    #[inline(always)]
    pub(crate) fn store(self, a: &mut [[f32; 8]; 3]) {
        self.x.store(&mut a[0]);
        self.y.store(&mut a[1]);
        self.z.store(&mut a[2]);
    }

    /// The dot product.
    #[inline(always)]
    pub(crate) fn dot(self, o: V8) -> F8 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    /// Each coordinate times `s`.
    #[inline(always)]
    pub(crate) fn scale(self, s: F8) -> V8 {
        V8 { x: self.x * s, y: self.y * s, z: self.z * s }
    }

    /// Each coordinate over `s`.
    #[inline(always)]
    pub(crate) fn over(self, s: F8) -> V8 {
        V8 { x: self.x / s, y: self.y / s, z: self.z / s }
    }

    /// Lane-wise `if m { a } else { b }`.
    #[inline(always)]
    pub(crate) fn select(m: M8, a: V8, b: V8) -> V8 {
        V8 { x: m.select(a.x, b.x), y: m.select(a.y, b.y), z: m.select(a.z, b.z) }
    }

    /// Where any coordinate is not 0 (`!= Vec3::ZERO`).
    #[inline(always)]
    pub(crate) fn non_zero(self) -> M8 {
        let zero = self.x.zero();
        self.x.ne(zero) | self.y.ne(zero) | self.z.ne(zero)
    }

    /// glam's `max_element`: `max(x, max(y, z))` with `max(a, b) = if a > b { a } else { b }`.
    #[inline(always)]
    pub(crate) fn max_element(self) -> F8 {
        self.x.if_greater(self.y.if_greater(self.z))
    }
}

macro_rules! vector_ops {
    ($($trait:ident $method:ident),*) => {$(
        impl $trait for V8 {
            type Output = V8;
            #[inline(always)]
            fn $method(self, o: V8) -> V8 {
                V8 { x: self.x.$method(o.x), y: self.y.$method(o.y), z: self.z.$method(o.z) }
            }
        }
    )*};
}

vector_ops!(Add add, Sub sub, Mul mul);

impl Neg for V8 {
    type Output = V8;
    #[inline(always)]
    fn neg(self) -> V8 {
        V8 { x: -self.x, y: -self.y, z: -self.z }
    }
}
