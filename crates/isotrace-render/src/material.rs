//! Materials: Lambertian diffuse, perfect mirror and smooth dielectric (glass), with the sampling,
//! evaluation and density each path vertex needs.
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
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> (f32, f32) {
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
        !matches!(self, Material::Diffuse { .. })
    }

    /// The material's color for the preview (its albedo; white for glass).
    pub fn albedo(&self) -> Vec3 {
        match *self {
            Material::Diffuse { reflectance } | Material::Mirror { reflectance } => reflectance,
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
                let wi = (t * local.x + b * local.y + n * local.z).normalize();
                let pdf = FRAC_1_PI * n.dot(wi);
                (pdf > 0.0).then_some(BsdfSample { wi, weight: reflectance, pdf, specular: false, eta: 1.0 })
            }
            Material::Mirror { reflectance } => {
                if cos_o <= 0.0 {
                    return None;
                }
                let wi = (2.0 * cos_o * n - wo).normalize();
                Some(BsdfSample { wi, weight: reflectance, pdf: f32::INFINITY, specular: true, eta: 1.0 })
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
                    Some(BsdfSample { wi, weight: Vec3::splat(1.0 / (eta * eta)), pdf: f32::INFINITY, specular: true, eta })
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
