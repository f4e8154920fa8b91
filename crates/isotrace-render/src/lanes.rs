//! Eight paths at a time: the path tracer of [`crate::integrator`] on AVX2 lanes, one path a lane,
//! for scenes of diffuse rectangles and cubes lit by rectangles (the Cornell box's kind).
//!
//! A path tracer's rays scatter at the first bounce, so packets of neighbouring rays (Wald et al.
//! 2001) share little; this fills the SIMD lanes the other way, one independent path per lane, and
//! refills a lane with the next sample of the row as soon as its path ends ("path regeneration",
//! Novák, Havran and Dachsbacher 2010), so that the lanes stay busy while paths end at different
//! depths. Each segment of the eight paths is one pass of 8-wide arithmetic: the rays against each
//! rectangle and each cube of the scene, Philox of eight keys, light sampling, the shadow rays,
//! the BSDF and Russian roulette.
//!
//! Each lane runs the scalar integrator's arithmetic in the scalar integrator's order (IEEE
//! operations that round as the scalar ones do, no fused multiply-adds), so a sample's radiance is
//! the one [`crate::integrator::radiance`] gives, bit for bit. A finished sample's radiance waits
//! in a ring until the samples before it in its row are in, and is then added to its pixel's sum
//! in sample order: the image is the scalar renderer's, bit for bit, for any number of threads. The
//! tests check that on scenes of several lights, rectangles and cubes.
//!
//! The lanes are AVX2 registers ([`simd`]), whose values exist only where the
//! [`isotrace_geom::cpu::Avx2`] token does; a [`PathLanes`] is made from the token, and answers
//! `None` for every other kind of scene, which the scalar integrator renders. The lanes' arithmetic
//! sits beside its scalar twins' modules: [`math`] for [`crate::sampling`] and [`crate::rng`],
//! [`shapes`] for the small-scene intersector of [`crate::world`], [`tracer`] for
//! [`crate::integrator`]; the tests compare the images of the two.

#[cfg(target_arch = "x86_64")]
mod math;
#[cfg(target_arch = "x86_64")]
mod shapes;
#[cfg(target_arch = "x86_64")]
mod simd;
#[cfg(target_arch = "x86_64")]
mod tracer;

#[cfg(target_arch = "x86_64")]
pub(crate) use tracer::PathLanes;

/// Where there are no AVX2 lanes the scalar integrator renders everything: there is no value of
/// this type.
#[cfg(not(target_arch = "x86_64"))]
#[derive(Debug)]
pub(crate) enum PathLanes {}

#[cfg(not(target_arch = "x86_64"))]
impl PathLanes {
    /// Never called: there is no token here.
    pub(crate) fn new(
        _: isotrace_geom::cpu::Avx2,
        _: &crate::World,
        _: crate::Integrator,
        _: Option<u32>,
    ) -> Option<Self> {
        None
    }

    /// Never asked: there are none.
    pub(crate) fn traces(&self, _: &crate::RenderSettings) -> bool {
        match *self {}
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests;
