//! The kernel property table: every kernel against its formula (written here independently, in r),
//! continuity, derivative against finite differences, and its slope bounds against numeric maxima.

use super::*;

/// The published formulas, in terms of r and R, strength 1: the reference the kernels are tested against.
fn formula(kernel: Kernel, r: f64, big_r: f64) -> f64 {
    if r >= big_r {
        return 0.0;
    }
    let x = r / big_r;
    match kernel {
        Kernel::Blinn { blobbiness: b } => {
            // a·e^(−b' r²) with b' = b/R², offset by its value at R and rescaled to 1 at r = 0
            let bp = b / (big_r * big_r);
            ((-bp * r * r).exp() - (-b).exp()) / (1.0 - (-b).exp())
        }
        Kernel::Metaball => {
            if r < big_r / 3.0 {
                1.0 - 3.0 * r * r / (big_r * big_r)
            } else {
                1.5 * (1.0 - r / big_r).powi(2)
            }
        }
        Kernel::SoftObject => 1.0 - 4.0 / 9.0 * x.powi(6) + 17.0 / 9.0 * x.powi(4) - 22.0 / 9.0 * x.powi(2),
        Kernel::Murakami => (1.0 - x * x).powi(2),
        Kernel::Cubic => (1.0 - x * x).powi(3),
    }
}

fn kernels() -> Vec<Kernel> {
    let mut k = Kernel::ALL.to_vec();
    k.push(Kernel::Blinn { blobbiness: 2.0 });
    k.push(Kernel::Blinn { blobbiness: 0.3 });
    k
}

const RADII: [f64; 3] = [0.37, 1.0, 4.5];

#[test]
fn matches_formula() {
    for k in kernels() {
        for big_r in RADII {
            for i in 0..=2000 {
                let r = big_r * 1.2 * i as f64 / 2000.0;
                let got = k.value(r * r, big_r);
                let want = formula(k, r, big_r);
                assert!((got - want).abs() < 1e-12, "{k:?} R={big_r} r={r}: {got} vs {want}");
            }
        }
    }
}

#[test]
fn named_values() {
    // Wyvill: ½ at R/2; Nishimura: ⅔ at R/3 from both pieces; all: 1 at the center, 0 at R.
    assert!((Kernel::SoftObject.value(0.25, 1.0) - 0.5).abs() < 1e-15);
    assert!((Kernel::Metaball.value(1.0 / 9.0, 1.0) - 2.0 / 3.0).abs() < 1e-15);
    for k in kernels() {
        assert_eq!(k.value(0.0, 2.0), 1.0, "{k:?}");
        assert_eq!(k.value(4.0, 2.0), 0.0, "{k:?}");
        assert_eq!(Kernel::from_name(k.name()).map(|n| n.name()), Some(k.name()));
    }
}

#[test]
fn continuous_everywhere() {
    // Sampled finely, no jump bigger than the slope bound allows, in particular at R/3 and at R.
    for k in kernels() {
        let big_r = 1.0;
        let lip = k.max_slope(big_r);
        let n = 200_000;
        let h = 1.5 / n as f64;
        let mut prev = k.value(0.0, big_r);
        for i in 1..=n {
            let r = i as f64 * h;
            let v = k.value(r * r, big_r);
            assert!((v - prev).abs() <= lip * h * (1.0 + 1e-9) + 1e-15, "{k:?} jumps at r={r}");
            prev = v;
        }
        // and at the support edge it is zero from both sides
        let below = k.value((1.0 - 1e-9_f64).powi(2), big_r);
        assert!(below.abs() < 1e-6, "{k:?} is {below} just inside R");
    }
}

#[test]
fn derivative_matches_finite_differences() {
    for k in kernels() {
        for big_r in RADII {
            for i in 1..400 {
                let s = (big_r * big_r) * i as f64 / 400.0;
                // skip the metaball's seam at R/3, where dk/ds jumps (dk/dr does not)
                if matches!(k, Kernel::Metaball) && (s / (big_r * big_r) - 1.0 / 9.0).abs() < 1e-3 {
                    continue;
                }
                let h = 1e-6 * big_r * big_r;
                let fd = (k.value(s + h, big_r) - k.value(s - h, big_r)) / (2.0 * h);
                let an = k.derivative(s, big_r);
                assert!((fd - an).abs() <= 1e-5 * (1.0 + an.abs()), "{k:?} R={big_r} s={s}: {fd} vs {an}");
            }
        }
    }
}

/// max |dk/dr| over [r0, r1] by dense sampling.
fn numeric_max_slope(k: Kernel, r0: f64, r1: f64, big_r: f64) -> f64 {
    let n = 20_000;
    (0..=n)
        .map(|i| {
            let r = r0 + (r1 - r0) * i as f64 / n as f64;
            let h = 1e-7 * big_r;
            let (a, b) = ((r - h).max(0.0), r + h);
            ((k.value(b * b, big_r) - k.value(a * a, big_r)) / (b - a)).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn slope_bound_holds_and_is_tight() {
    let published =
        [(Kernel::Metaball, 2.0), (Kernel::Murakami, 1.5396), (Kernel::SoftObject, 1.5834), (Kernel::Cubic, 1.7173)];
    for (k, value) in published {
        assert!((k.max_slope(1.0) - value).abs() < 1e-4, "{k:?}: {}", k.max_slope(1.0));
    }
    for k in kernels() {
        for big_r in RADII {
            let bound = k.max_slope(big_r);
            let numeric = numeric_max_slope(k, 0.0, big_r, big_r);
            assert!(numeric <= bound * (1.0 + 1e-6), "{k:?} R={big_r}: numeric {numeric} > bound {bound}");
            assert!(numeric >= bound * (1.0 - 1e-3), "{k:?} R={big_r}: bound {bound} loose vs {numeric}");
            // ranges
            for (a, b) in [(0.0, 0.1), (0.1, 0.3), (0.3, 0.6), (0.55, 0.9), (0.8, 1.3), (1.0, 2.0)] {
                let (r0, r1) = (a * big_r, b * big_r);
                let bound = k.max_slope_between(r0, r1, big_r);
                let numeric = numeric_max_slope(k, r0, r1.min(big_r), big_r);
                // finite differences of step 1e-7 R carry an error of order 1e-7 R · max k''
                assert!(numeric <= bound * (1.0 + 1e-6) + 1e-6 / big_r, "{k:?} [{r0},{r1}]: {numeric} > {bound}");
                let (lo, hi) = k.value_range(r0, r1, big_r);
                for i in 0..=100 {
                    let r = r0 + (r1 - r0) * i as f64 / 100.0;
                    let v = k.value(r * r, big_r);
                    assert!(v >= lo - 1e-15 && v <= hi + 1e-15, "{k:?} value range at r={r}");
                }
            }
        }
    }
}

#[test]
fn iso_distance_inverts_the_kernel() {
    // Wyvill with R = 1 and τ = ½ has its iso-surface at r = ½.
    let r = Kernel::SoftObject.iso_distance(1.0, 0.5, 1.0).unwrap();
    assert!((r - 0.5).abs() < 1e-12);
    for k in kernels() {
        let r = k.iso_distance(2.0, 0.7, 1.3).unwrap();
        assert!((2.0 * k.value(r * r, 1.3) - 0.7).abs() < 1e-9);
        assert!(k.iso_distance(1.0, 1.5, 1.0).is_none());
        assert!(k.iso_distance(-1.0, 0.5, 1.0).is_none());
    }
}

/// The gradient's Lipschitz bound holds: |∇k(x) − ∇k(y)| ≤ L |x − y| for pairs of points along
/// rays and across the support's edge, k(|x|², R) of a ball at the origin, by sampling.
#[test]
fn gradient_lipschitz_bound_holds() {
    for k in kernels() {
        let Some(l) = k.gradient_lipschitz_normalized() else {
            assert!(matches!(k, Kernel::Blinn { .. }));
            continue;
        };
        for big_r in RADII {
            let bound = l / (big_r * big_r);
            let grad = |x: [f64; 3]| {
                let s = x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
                let d = if s < big_r * big_r { k.derivative(s, big_r) } else { 0.0 };
                x.map(|c| 2.0 * d * c)
            };
            let mut worst: f64 = 0.0;
            for i in 0..4000 {
                let t = i as f64 / 4000.0 * 1.2 * big_r;
                let a = [t, 0.3 * t, -0.2 * t];
                for step in [1e-4, 1e-3, 1e-2] {
                    let h = step * big_r;
                    for b in [[a[0] + h, a[1], a[2]], [a[0], a[1] + h, a[2]], [a[0] - 0.6 * h, a[1] + 0.8 * h, a[2]]] {
                        let (ga, gb) = (grad(a), grad(b));
                        let dg = ((ga[0] - gb[0]).powi(2) + (ga[1] - gb[1]).powi(2) + (ga[2] - gb[2]).powi(2)).sqrt();
                        let dx = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
                        worst = worst.max(dg / dx);
                    }
                }
            }
            assert!(worst <= bound * (1.0 + 1e-9), "{k:?} R={big_r}: {worst} > {bound}");
            assert!(worst >= 0.3 * bound, "{k:?} R={big_r}: bound {bound} loose vs {worst}");
        }
    }
}

/// Found by the `animation` fuzz target (fuzz/): a range of distances that arithmetic overflow
/// made inverted or NaN panicked in `f64::clamp`; the bound over it is the kernel's global one.
#[test]
fn an_inverted_or_nan_range_gets_the_global_slope_bound() {
    for k in Kernel::ALL {
        let global = k.max_slope(3.0);
        assert_eq!(k.max_slope_between(2.0, 1.0, 3.0), global, "{}", k.name());
        assert_eq!(k.max_slope_between(f64::NAN, 1.0, 3.0), global, "{}", k.name());
        assert_eq!(k.max_slope_between(0.5, f64::NAN, 3.0), global, "{}", k.name());
        assert_eq!(k.max_slope_between(4.0, 1.0, 3.0), 0.0, "{}: past the support", k.name());
    }
}
