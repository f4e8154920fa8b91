//! Force functions ("kernels"): how a primitive's field falls off with distance.
//!
//! Every kernel is written as a function of the squared distance s = r² (no square root on the
//! hot path) and of the support radius R, with unit strength; a primitive multiplies by its strength.
//! All kernels are 1 at r = 0, decrease monotonically, and are 0 from r = R on. Each one knows:
//! - its value and its derivative dk/ds, so that ∇F = Σ a · 2 k'(s) (p − c);
//! - a global bound on |dk/dr| (its Lipschitz constant, used for safe ray-marching steps);
//! - exact bounds of its value and of |dk/dr| over a range of distances [r₀, r₁] (used for
//!   interval bounds of the field over a box and for local Lipschitz bounds).
//!
//! | kernel | formula (x = r/R, q = x²) | max \|dk/dr\| · R |
//! |---|---|---|
//! | [`Kernel::Blinn`] | (e^(−bq) − e^(−b)) / (1 − e^(−b)) (Blinn 1982) | √(2b) e^(−½) / (1 − e^(−b)) |
//! | [`Kernel::Metaball`] | 1 − 3q (x < ⅓), 3/2 (1 − x)² (Nishimura et al. 1985) | 2 |
//! | [`Kernel::SoftObject`] | 1 − 4/9 q³ + 17/9 q² − 22/9 q (Wyvill et al. 1986) | 1.5834 |
//! | [`Kernel::Murakami`] | (1 − q)² (Murakami and Ichihara 1986) | 1.5396 |
//! | [`Kernel::Cubic`] | (1 − q)³ | 1.7173 |
//!
//! ```
//! use isotrace_field::Kernel;
//! // Wyvill's soft object is ½ at half its radius.
//! assert!((Kernel::SoftObject.value(0.25, 1.0) - 0.5).abs() < 1e-12);
//! assert!((Kernel::Metaball.max_slope(1.0) - 2.0).abs() < 1e-12);
//! ```

mod blinn;
mod cubic;
mod metaball;
mod murakami;
mod soft;

use std::fmt;

/// The default blobbiness b of [`Kernel::Blinn`]: e^(−8) < 0.04% of the peak is cut at the support edge.
pub const DEFAULT_BLOBBINESS: f64 = 8.0;

/// A force function of squared distance, with unit strength and support radius R given per call.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Kernel {
    /// Blinn's Gaussian blob e^(−b r²/R²), truncated at R and offset to stay continuous.
    Blinn {
        /// The blobbiness b (> 0): larger is more sharply peaked.
        blobbiness: f64,
    },
    /// Nishimura's piecewise-quadratic metaball.
    Metaball,
    /// Wyvill's soft object (sixth-degree polynomial): the default.
    #[default]
    SoftObject,
    /// Murakami's (1 − r²/R²)².
    Murakami,
    /// The cubic (1 − r²/R²)³.
    Cubic,
}

impl fmt::Display for Kernel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl Kernel {
    /// Every kernel, Blinn's with the default blobbiness: Blinn, metaball, soft object, Murakami,
    /// cubic.
    pub const ALL: [Kernel; 5] = [
        Kernel::Blinn { blobbiness: DEFAULT_BLOBBINESS },
        Kernel::Metaball,
        Kernel::SoftObject,
        Kernel::Murakami,
        Kernel::Cubic,
    ];

    /// The names [`Kernel::from_name`] accepts.
    pub const NAMES: [&'static str; 5] = ["blinn", "metaball", "soft", "murakami", "cubic"];

    /// The kernel's short name, as used in scene files and Python: `blinn`, `metaball`, `soft`,
    /// `murakami` or `cubic`.
    pub fn name(&self) -> &'static str {
        match self {
            Kernel::Blinn { .. } => "blinn",
            Kernel::Metaball => "metaball",
            Kernel::SoftObject => "soft",
            Kernel::Murakami => "murakami",
            Kernel::Cubic => "cubic",
        }
    }

    /// A longer descriptive name, for legends.
    pub fn title(&self) -> &'static str {
        match self {
            Kernel::Blinn { .. } => "Blinn blobby (Gaussian)",
            Kernel::Metaball => "Nishimura metaball",
            Kernel::SoftObject => "Wyvill soft object",
            Kernel::Murakami => "Murakami (1 - r²/R²)²",
            Kernel::Cubic => "cubic (1 - r²/R²)³",
        }
    }

    /// The kernel with this short name (Blinn's with the default blobbiness), or `None`.
    pub fn from_name(name: &str) -> Option<Kernel> {
        Some(match name {
            "blinn" => Kernel::Blinn { blobbiness: DEFAULT_BLOBBINESS },
            "metaball" => Kernel::Metaball,
            "soft" => Kernel::SoftObject,
            "murakami" => Kernel::Murakami,
            "cubic" => Kernel::Cubic,
            _ => return None,
        })
    }

    /// The value at normalized squared distance q = r²/R².
    #[inline]
    pub fn value_normalized(&self, q: f64) -> f64 {
        match *self {
            Kernel::Blinn { blobbiness } => blinn::value(q, blobbiness),
            Kernel::Metaball => metaball::value(q),
            Kernel::SoftObject => soft::value(q),
            Kernel::Murakami => murakami::value(q),
            Kernel::Cubic => cubic::value(q),
        }
    }

    /// dk/dq at normalized squared distance q = r²/R².
    #[inline]
    pub fn derivative_normalized(&self, q: f64) -> f64 {
        match *self {
            Kernel::Blinn { blobbiness } => blinn::derivative(q, blobbiness),
            Kernel::Metaball => metaball::derivative(q),
            Kernel::SoftObject => soft::derivative(q),
            Kernel::Murakami => murakami::derivative(q),
            Kernel::Cubic => cubic::derivative(q),
        }
    }

    /// The value at squared distance `s` from a primitive of support radius `radius`, unit strength.
    #[inline]
    pub fn value(&self, s: f64, radius: f64) -> f64 {
        self.value_normalized(s / (radius * radius))
    }

    /// dk/ds at squared distance `s` (so the gradient of the field is 2 dk/ds (p − c)).
    #[inline]
    pub fn derivative(&self, s: f64, radius: f64) -> f64 {
        let inv = 1.0 / (radius * radius);
        self.derivative_normalized(s * inv) * inv
    }

    /// The distance beyond which the kernel is exactly zero: R for every kernel here.
    pub fn support_radius(&self, radius: f64) -> f64 {
        radius
    }

    /// x = r/R at which |dk/dr| is largest; |dk/dr| rises up to it and falls after it (the
    /// GPU's slope bounds split a segment there, as [`Kernel::max_slope_between`] does).
    pub fn peak_slope_x(&self) -> f64 {
        match *self {
            Kernel::Blinn { blobbiness } => blinn::peak_slope_x(blobbiness),
            Kernel::Metaball => metaball::PEAK_SLOPE_X,
            Kernel::SoftObject => soft::peak_slope_x(),
            Kernel::Murakami => murakami::peak_slope_x(),
            Kernel::Cubic => cubic::peak_slope_x(),
        }
    }

    /// |dk/dr| at distance r (unit strength); at and beyond R, the limit from inside (nonzero for
    /// Blinn's kernel, which is only continuous there), so that slope bounds stay sound at the edge.
    pub fn slope(&self, r: f64, radius: f64) -> f64 {
        let r = r.min(radius * (1.0 - 1e-12));
        // dk/dr = dk/ds · 2r
        (self.derivative(r * r, radius) * 2.0 * r).abs()
    }

    /// The global bound max |dk/dr| over all r (unit strength): the kernel's Lipschitz constant.
    pub fn max_slope(&self, radius: f64) -> f64 {
        self.slope(self.peak_slope_x() * radius, radius)
    }

    /// max |dk/dr| for r in [r0, r1] (unit strength), exact: |dk/dr| is unimodal in r.
    pub fn max_slope_between(&self, r0: f64, r1: f64, radius: f64) -> f64 {
        if r0 > radius {
            return 0.0;
        }
        // an inverted or NaN range, from arithmetic that overflowed: the global bound is sound
        if r0.is_nan() || r1.is_nan() || r0 > r1 {
            return self.max_slope(radius);
        }
        let peak = self.peak_slope_x() * radius;
        self.slope(peak.clamp(r0, r1.min(radius)), radius)
    }

    /// A Lipschitz constant of the gradient of x ↦ k(|x − c|², R) (unit strength) over all of
    /// space, divided by 1/R²: a bound on 2|K'(q)| + 4q|K''(q)| over q ∈ [0, 1], K the kernel as a
    /// function of q = r²/R² (the Hessian is 2k'(s) I + 4k''(s) d dᵀ, d = x − c, s = |d|², and
    /// the same bound holds with the squared distance to a segment, whose own Hessian has norm at
    /// most 2). So ∇F is `lipschitz · strength / R²`-Lipschitz and a first-order Taylor bound over
    /// a box holds. `None` for Blinn's kernel: truncated at R, its gradient jumps there.
    ///
    /// Bounds (sums of the two suprema, rounded up): soft object 44/9 + 4 · 289/216 < 10.25;
    /// Murakami 4 + 8 = 12; cubic 6 + 6 = 12; Nishimura's metaball 6 + 9 = 15 (K'' = ¾ q^(−3/2)
    /// past q = 1/9, where q K'' ≤ 9/4).
    pub fn gradient_lipschitz_normalized(&self) -> Option<f64> {
        match *self {
            Kernel::Blinn { .. } => None,
            Kernel::Metaball => Some(15.0),
            Kernel::SoftObject => Some(10.25),
            Kernel::Murakami => Some(12.0),
            Kernel::Cubic => Some(12.0),
        }
    }

    /// The (min, max) of the kernel (unit strength) for r in [r0, r1]: (k(r1), k(r0)), since every
    /// kernel decreases monotonically.
    pub fn value_range(&self, r0: f64, r1: f64, radius: f64) -> (f64, f64) {
        (self.value(r1 * r1, radius), self.value(r0 * r0, radius))
    }

    /// The (min, max) of the kernel for squared distances s in [s0, s1] (unit strength).
    #[inline]
    pub fn value_range_squared(&self, s0: f64, s1: f64, radius: f64) -> (f64, f64) {
        (self.value(s1, radius), self.value(s0, radius))
    }

    /// The distance at which the kernel of strength `strength` equals `level`, or `None` when it
    /// never does (|level| ≥ |strength| or opposite signs). Found by bisection on the monotone kernel.
    pub fn iso_distance(&self, strength: f64, level: f64, radius: f64) -> Option<f64> {
        let target = level / strength;
        if !(target > 0.0 && target < 1.0) {
            return None;
        }
        let (mut lo, mut hi) = (0.0, radius);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if self.value(mid * mid, radius) > target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(0.5 * (lo + hi))
    }
}

#[cfg(test)]
mod tests;
