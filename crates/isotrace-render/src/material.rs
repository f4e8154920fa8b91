//! Materials: Lambertian diffuse, perfect mirror, rough conductor and smooth dielectric (glass),
//! with the sampling, evaluation and density each path vertex needs.
//!
//! The rough conductor is the GGX microfacet model (Walter, Marschner, Li and Torrance 2007) with
//! the separable Smith shadowing-masking term and Schlick's Fresnel approximation tinted by the
//! reflectance (the color at normal incidence); its directions are drawn from the distribution of
//! visible normals (Heitz 2018, "Sampling the GGX distribution of visible normals"), for which the
//! sample weight is `F · G1(wi)`.
//!
//! Directions are world-space unit vectors pointing away from the surface: `wo` toward where the
//! path came from, `wi` toward where it goes next; `n` is the unit geometric normal. As in Mitsuba
//! 3, the diffuse and mirror materials are one-sided: seen from behind their normal they are black
//! (a path ends there), which is what Mitsuba's Cornell box assumes. The dielectric is two-sided:
//! from the normal's side a ray enters a medium of index `ior`, from behind it leaves it, reflected
//! or refracted in proportion to the exact Fresnel reflectance of unpolarized light. Refraction
//! scales radiance by `(η_i / η_t)²` (Veach 1997, §5.2), which cancels over a path that enters and
//! leaves.

use crate::sampling::{basis, cosine_hemisphere};
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

/// A surface's material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Material {
    /// Lambertian reflection of this albedo (each channel in `[0, 1]`).
    Diffuse {
        /// The reflectance.
        reflectance: Vec3,
    },
    /// Perfect specular reflection, tinted.
    Mirror {
        /// The reflectance.
        reflectance: Vec3,
    },
    /// A rough metal: GGX microfacets of roughness `alpha` (the distribution's α, in `[0.001, 1]`;
    /// about the square of an artist's "roughness"), Schlick's Fresnel from `reflectance` at
    /// normal incidence.
    RoughConductor {
        /// The reflectance at normal incidence (the metal's color).
        reflectance: Vec3,
        /// The GGX α.
        alpha: f32,
    },
    /// A smooth dielectric interface (glass: 1.5).
    Dielectric {
        /// The index of refraction inside (behind the normal) over outside.
        ior: f32,
    },
}

/// A direction drawn from a material at a surface point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSample {
    /// The new direction (unit, away from the surface).
    pub wi: Vec3,
    /// BSDF × |cos θ_i| / density: what the path's throughput is multiplied by.
    pub weight: Vec3,
    /// The density of `wi` per solid angle (infinite for a specular direction).
    pub pdf: f32,
    /// Whether the direction is a specular (delta) one, which light sampling cannot find.
    pub specular: bool,
    /// The ratio of indices across the interface crossed (1 for reflection).
    pub eta: f32,
}

/// The Fresnel reflectance of unpolarized light at a smooth dielectric interface for the cosine
/// `cos_i > 0` on the incident side and the relative index `eta = η_t / η_i`, with the cosine of
/// the refracted direction (0 for total internal reflection).
pub(crate) fn fresnel_dielectric(cos_i: f32, eta: f32) -> (f32, f32) {
    let sin2_t = (1.0 - cos_i * cos_i).max(0.0) / (eta * eta);
    if sin2_t >= 1.0 {
        return (1.0, 0.0);
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    let rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    (0.5 * (rs * rs + rp * rp), cos_t)
}

impl Material {
    /// Whether the material scatters only into discrete (delta) directions.
    pub fn is_specular(&self) -> bool {
        matches!(self, Material::Mirror { .. } | Material::Dielectric { .. })
    }

    /// The material's color for the preview (its albedo; white for glass).
    pub fn albedo(&self) -> Vec3 {
        match *self {
            Material::Diffuse { reflectance }
            | Material::Mirror { reflectance }
            | Material::RoughConductor { reflectance, .. } => reflectance,
            Material::Dielectric { .. } => Vec3::ONE,
        }
    }

    /// BSDF × cos θ_i for the pair of directions (0 for specular materials, whose BSDF is a delta).
    #[inline(always)]
    pub fn eval(&self, wo: Vec3, wi: Vec3, n: Vec3) -> Vec3 {
        match *self {
            Material::Diffuse { reflectance } => {
                let (co, ci) = (n.dot(wo), n.dot(wi));
                if co > 0.0 && ci > 0.0 { reflectance * (FRAC_1_PI * ci) } else { Vec3::ZERO }
            }
            Material::RoughConductor { reflectance, alpha } => {
                let (co, ci) = (n.dot(wo), n.dot(wi));
                if co <= 0.0 || ci <= 0.0 {
                    return Vec3::ZERO;
                }
                let h = (wo + wi).normalize();
                let ggx = Ggx(alpha);
                // D G F / (4 cos θo cos θi) · cos θi
                schlick(reflectance, wo.dot(h)) * (ggx.d(n.dot(h)) * ggx.g1(co) * ggx.g1(ci) / (4.0 * co))
            }
            _ => Vec3::ZERO,
        }
    }

    /// The density per solid angle with which [`Material::sample`] draws `wi` (0 for specular).
    #[inline(always)]
    pub fn pdf(&self, wo: Vec3, wi: Vec3, n: Vec3) -> f32 {
        match *self {
            Material::Diffuse { .. } => {
                let (co, ci) = (n.dot(wo), n.dot(wi));
                if co > 0.0 && ci > 0.0 { FRAC_1_PI * ci } else { 0.0 }
            }
            Material::RoughConductor { alpha, .. } => {
                let (co, ci) = (n.dot(wo), n.dot(wi));
                if co <= 0.0 || ci <= 0.0 {
                    return 0.0;
                }
                let h = (wo + wi).normalize();
                let ggx = Ggx(alpha);
                // the visible-normal density D_v(h) = G1(wo) max(0, wo·h) D(h) / cos θo, times the
                // Jacobian 1 / (4 wo·h) of reflection
                ggx.g1(co) * ggx.d(n.dot(h)) / (4.0 * co)
            }
            _ => 0.0,
        }
    }

    /// Draws a direction from `u` in `[0, 1)²` and `pick` in `[0, 1)`; `None` where the path ends
    /// (a one-sided material seen from behind).
    #[inline(always)]
    pub fn sample(&self, wo: Vec3, n: Vec3, u: Vec2, pick: f32) -> Option<BsdfSample> {
        let cos_o = n.dot(wo);
        match *self {
            Material::Diffuse { reflectance } => {
                if cos_o <= 0.0 {
                    return None;
                }
                let local = cosine_hemisphere(u);
                let (t, b) = basis(n);
                // (unit to within rounding: an orthonormal basis and a unit local direction)
                let wi = t * local.x + b * local.y + n * local.z;
                let pdf = FRAC_1_PI * local.z;
                (pdf > 0.0).then_some(BsdfSample { wi, weight: reflectance, pdf, specular: false, eta: 1.0 })
            }
            Material::Mirror { reflectance } => {
                if cos_o <= 0.0 {
                    return None;
                }
                let wi = (2.0 * cos_o * n - wo).normalize();
                Some(BsdfSample { wi, weight: reflectance, pdf: f32::INFINITY, specular: true, eta: 1.0 })
            }
            Material::RoughConductor { reflectance, alpha } => {
                if cos_o <= 0.0 {
                    return None;
                }
                let (t, b) = basis(n);
                let local = Vec3::new(wo.dot(t), wo.dot(b), cos_o);
                let ggx = Ggx(alpha);
                let m = ggx.sample_visible(local, u);
                let h = t * m.x + b * m.y + n * m.z;
                let wi = (2.0 * wo.dot(h) * h - wo).normalize();
                let ci = n.dot(wi);
                if ci <= 0.0 {
                    return None;
                }
                let pdf = self.pdf(wo, wi, n);
                if !(pdf > 0.0 && pdf.is_finite()) {
                    return None;
                }
                Some(BsdfSample {
                    wi,
                    weight: schlick(reflectance, wo.dot(h)) * ggx.g1(ci),
                    pdf,
                    specular: false,
                    eta: 1.0,
                })
            }
            Material::Dielectric { ior } => {
                // the side the path is on: entering from the normal's side
                let (n, cos_i, eta) = if cos_o >= 0.0 { (n, cos_o, ior) } else { (-n, -cos_o, 1.0 / ior) };
                let (f, cos_t) = fresnel_dielectric(cos_i, eta);
                if pick < f {
                    let wi = (2.0 * cos_i * n - wo).normalize();
                    Some(BsdfSample { wi, weight: Vec3::ONE, pdf: f32::INFINITY, specular: true, eta: 1.0 })
                } else {
                    // refraction: wi = -wo/η + (cos_i/η - cos_t) n
                    let wi = (-wo / eta + (cos_i / eta - cos_t) * n).normalize();
                    Some(BsdfSample {
                        wi,
                        weight: Vec3::splat(1.0 / (eta * eta)),
                        pdf: f32::INFINITY,
                        specular: true,
                        eta,
                    })
                }
            }
        }
    }
}

/// Schlick's Fresnel approximation with reflectance `f0` at normal incidence, at the cosine
/// `cos_d` between the direction and the microfacet normal.
#[inline(always)]
fn schlick(f0: Vec3, cos_d: f32) -> Vec3 {
    let x = (1.0 - cos_d.clamp(0.0, 1.0)).powi(5);
    f0 + (Vec3::ONE - f0) * x
}

/// The GGX (Trowbridge–Reitz) microfacet distribution of roughness α, in the frame of the normal.
#[derive(Clone, Copy, Debug)]
struct Ggx(f32);

impl Ggx {
    /// The smallest α used (a smaller one would make `d` overflow).
    const MIN_ALPHA: f32 = 1e-3;

    fn alpha(self) -> f32 {
        self.0.max(Self::MIN_ALPHA)
    }

    /// D(h) for `cos_h = n·h`.
    #[inline(always)]
    fn d(self, cos_h: f32) -> f32 {
        if cos_h <= 0.0 {
            return 0.0;
        }
        let a2 = self.alpha() * self.alpha();
        let x = cos_h * cos_h * (a2 - 1.0) + 1.0;
        a2 / (std::f32::consts::PI * x * x)
    }

    /// Smith's G1 for a direction of cosine `cos` with the normal.
    #[inline(always)]
    fn g1(self, cos: f32) -> f32 {
        let a2 = self.alpha() * self.alpha();
        2.0 * cos / (cos + (a2 + (1.0 - a2) * cos * cos).sqrt())
    }

    /// A microfacet normal (local frame, `z` the normal) drawn from the normals visible from `wo`
    /// (Heitz 2018): the view stretched to the unit-roughness configuration, a point of the
    /// projected hemisphere, unstretched.
    #[inline(always)]
    fn sample_visible(self, wo: Vec3, u: Vec2) -> Vec3 {
        let a = self.alpha();
        let vh = Vec3::new(a * wo.x, a * wo.y, wo.z).normalize();
        let lensq = vh.x * vh.x + vh.y * vh.y;
        let t1 = if lensq > 0.0 { Vec3::new(-vh.y, vh.x, 0.0) / lensq.sqrt() } else { Vec3::X };
        let t2 = vh.cross(t1);
        let r = u.x.sqrt();
        let phi = 2.0 * std::f32::consts::PI * u.y;
        let p1 = r * phi.cos();
        let s = 0.5 * (1.0 + vh.z);
        let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * (r * phi.sin());
        let nh = p1 * t1 + p2 * t2 + (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt() * vh;
        Vec3::new(a * nh.x, a * nh.y, nh.z.max(0.0)).normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rough_conductor_sampling_matches_its_density_and_integral() {
        let n = Vec3::new(0.2, 0.3, 0.9).normalize();
        let (t, b) = basis(n);
        for &alpha in &[0.05f32, 0.3, 0.8] {
            let metal = Material::RoughConductor { reflectance: Vec3::new(0.9, 0.6, 0.3), alpha };
            for &theta in &[0.1f32, 0.8, 1.3] {
                let wo = (n * theta.cos() + t * theta.sin()).normalize();
                // the mean sample weight is the directional albedo, as is the integral of eval
                // over the hemisphere by uniform directions
                let (mut by_sampling, mut samples) = (Vec3::ZERO, 0);
                let k = 300;
                for i in 0..k {
                    for j in 0..k {
                        let u = Vec2::new((i as f32 + 0.5) / k as f32, (j as f32 + 0.5) / k as f32);
                        samples += 1;
                        if let Some(s) = metal.sample(wo, n, u, 0.0) {
                            assert!((s.pdf - metal.pdf(wo, s.wi, n)).abs() <= 1e-3 * s.pdf, "pdf");
                            let ratio = metal.eval(wo, s.wi, n) / s.pdf;
                            assert!((ratio - s.weight).length() <= 1e-3 * s.weight.length().max(1e-3), "weight");
                            by_sampling += s.weight;
                        }
                    }
                }
                let by_sampling = by_sampling / samples as f32;
                let mut by_uniform = Vec3::ZERO;
                let m = 600;
                for i in 0..m {
                    for j in 0..m {
                        // uniform over the hemisphere: z = u, density 1 / 2π
                        let z = (i as f32 + 0.5) / m as f32;
                        let phi = 2.0 * std::f32::consts::PI * (j as f32 + 0.5) / m as f32;
                        let r = (1.0 - z * z).sqrt();
                        let wi = t * (r * phi.cos()) + b * (r * phi.sin()) + n * z;
                        by_uniform += metal.eval(wo, wi, n) * (2.0 * std::f32::consts::PI);
                    }
                }
                let by_uniform = by_uniform / (m * m) as f32;
                // narrow lobes are coarse on a uniform grid: looser for α = 0.05
                let tolerance = if alpha < 0.1 { 0.06 } else { 0.01 };
                assert!(
                    (by_sampling - by_uniform).abs().max_element() < tolerance,
                    "α {alpha} θ {theta}: {by_sampling} vs {by_uniform}"
                );
                // energy: never above the reflectance at grazing-free incidence... at most 1
                assert!(by_sampling.max_element() <= 1.0 + 1e-3);
            }
        }
        // a white smooth-ish metal at normal incidence reflects nearly everything
        let white = Material::RoughConductor { reflectance: Vec3::ONE, alpha: 0.05 };
        let mut sum = Vec3::ZERO;
        for i in 0..100 {
            for j in 0..100 {
                if let Some(s) = white.sample(n, n, Vec2::new((i as f32 + 0.5) / 100.0, (j as f32 + 0.5) / 100.0), 0.0)
                {
                    sum += s.weight;
                }
            }
        }
        assert!((sum.x / 1e4 - 1.0).abs() < 0.01, "{}", sum.x / 1e4);
    }

    #[test]
    fn fresnel_has_its_textbook_values() {
        // normal incidence on glass: ((1.5 - 1) / (1.5 + 1))² = 0.04
        assert!((fresnel_dielectric(1.0, 1.5).0 - 0.04).abs() < 1e-6);
        // total internal reflection beyond the critical angle from inside
        assert_eq!(fresnel_dielectric(0.2, 1.0 / 1.5), (1.0, 0.0));
        // grazing: everything reflects
        assert!(fresnel_dielectric(1e-4, 1.5).0 > 0.99);
    }

    #[test]
    fn refraction_follows_snell() {
        let glass = Material::Dielectric { ior: 1.5 };
        let wo = Vec3::new(0.6, 0.8, 0.0);
        let s = glass.sample(wo, Vec3::Y, Vec2::ZERO, 0.999).unwrap();
        assert!(s.wi.y < 0.0);
        // sin θ_t = sin θ_i / 1.5
        assert!((s.wi.x.abs() - 0.6 / 1.5).abs() < 1e-5, "{}", s.wi);
        assert!((s.weight - Vec3::splat(1.0 / 2.25)).length() < 1e-6);
        // the reverse path, from inside along the refracted direction, leaves where the first came from
        let back = glass.sample(s.wi, Vec3::Y, Vec2::ZERO, 0.999).unwrap();
        assert!((back.wi - wo).length() < 1e-5, "{}", back.wi);
        assert!((back.weight - Vec3::splat(2.25)).length() < 1e-5);
    }

    #[test]
    fn diffuse_sampling_matches_its_density_and_is_one_sided() {
        let white = Material::Diffuse { reflectance: Vec3::ONE };
        let n = Vec3::new(0.3, -0.2, 0.9).normalize();
        let wo = n;
        for i in 0..50 {
            let u = Vec2::new((i as f32 + 0.5) / 50.0, 0.37);
            let s = white.sample(wo, n, u, 0.0).unwrap();
            assert!((s.pdf - white.pdf(wo, s.wi, n)).abs() < 1e-5);
            // weight = eval / pdf
            let ratio = white.eval(wo, s.wi, n) / s.pdf;
            assert!((ratio - s.weight).length() < 1e-4);
        }
        assert!(white.sample(-n, n, Vec2::splat(0.5), 0.0).is_none());
        assert_eq!(white.eval(-n, n, n), Vec3::ZERO);
    }
}
