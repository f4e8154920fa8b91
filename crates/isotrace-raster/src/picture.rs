//! What a render is lit by ([`Lighting`]) and what it gives ([`Picture`]).

use glam::Vec3;

/// How surfaces are lit: intensity = ambient + key · max(0, n · l) + headlight · max(0, n · v),
/// clamped to [0, 1], where n is the unit normal (turned toward the viewer), l the direction to
/// the key light and v the direction to the eye; the colour is `albedo` times the intensity.
/// The lights are fixed to the camera, so every view of an object is lit alike.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lighting {
    /// The surface colour, each channel in [0, 1].
    pub albedo: [f32; 3],
    /// The light every surface gets.
    pub ambient: f32,
    /// The strength of the key light (Lambert's cosine law).
    pub key: f32,
    /// The direction toward the key light, in camera space (x right, y up, z toward the viewer).
    pub key_direction: Vec3,
    /// The strength of a light at the eye, so that no surface the camera sees is black.
    pub headlight: f32,
}

impl Default for Lighting {
    /// A warm clay colour, a key light from the upper left in front, a little ambient and headlight.
    fn default() -> Self {
        Lighting {
            albedo: [0.95, 0.72, 0.45],
            ambient: 0.08,
            key: 0.72,
            key_direction: Vec3::new(-0.55, 0.65, 0.52),
            headlight: 0.25,
        }
    }
}

impl Lighting {
    /// The intensity of a surface with unit normal `normal` seen along unit `to_eye`, both in
    /// camera space; the normal is first turned toward the eye (two-sided lighting).
    pub fn intensity(&self, normal: Vec3, to_eye: Vec3) -> f32 {
        let n = if normal.dot(to_eye) < 0.0 { -normal } else { normal };
        let l = self.key_direction.normalize_or_zero();
        (self.ambient + self.key * n.dot(l).max(0.0) + self.headlight * n.dot(to_eye).max(0.0)).clamp(0.0, 1.0)
    }
}

/// A rendered picture: 8-bit intensities (0 where nothing was drawn) and the RGB colours they give.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Picture {
    /// Pixels per row.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Per pixel, row by row from the top: the lit intensity averaged over the pixel's samples
    /// (background counts 0), in 0..=255.
    pub intensity: Vec<u8>,
    /// Per pixel, row by row from the top: R, G, B, the albedo times `intensity / 255`. At most 256
    /// distinct colours, one per intensity.
    pub rgb: Vec<u8>,
}

impl Picture {
    /// A picture of these intensities, coloured by `albedo`.
    pub(crate) fn from_intensity(width: u32, height: u32, intensity: Vec<u8>, albedo: [f32; 3]) -> Picture {
        // one colour per level, so the picture has at most 256 colours
        let ramp: Vec<[u8; 3]> =
            (0..=255u32).map(|level| albedo.map(|c| (c.clamp(0.0, 1.0) * level as f32).round() as u8)).collect();
        let rgb = intensity.iter().flat_map(|&i| ramp[usize::from(i)]).collect();
        Picture { width, height, intensity, rgb }
    }

    /// The RGBA bytes (alpha 255), row by row, as image encoders take them.
    pub fn rgba(&self) -> Vec<u8> {
        self.rgb.chunks_exact(3).flat_map(|c| [c[0], c[1], c[2], 255]).collect()
    }

    /// The intensity of pixel (x, y), from the top-left; `None` outside the picture.
    pub fn intensity_at(&self, x: u32, y: u32) -> Option<u8> {
        (x < self.width && y < self.height).then(|| self.intensity[(y * self.width + x) as usize])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lighting_is_two_sided_and_clamped() {
        let lighting = Lighting::default();
        let facing = lighting.intensity(Vec3::Z, Vec3::Z);
        assert_eq!(facing, lighting.intensity(-Vec3::Z, Vec3::Z));
        let toward_light = lighting.intensity(lighting.key_direction.normalize(), Vec3::Z);
        let away = lighting.intensity(Vec3::new(0.55, -0.65, 0.52).normalize(), Vec3::Z);
        assert!(toward_light > facing && facing > away && away >= lighting.ambient, "{toward_light} {facing} {away}");
        let bright = Lighting { ambient: 2.0, ..lighting };
        assert_eq!(bright.intensity(Vec3::Z, Vec3::Z), 1.0);
    }

    #[test]
    fn pictures_use_one_colour_ramp() {
        let p = Picture::from_intensity(3, 1, vec![0, 128, 255], [1.0, 0.5, 0.0]);
        assert_eq!(p.rgb, [0, 0, 0, 128, 64, 0, 255, 128, 0]);
        assert_eq!(p.rgba()[4..8], [128, 64, 0, 255]);
        assert_eq!((p.intensity_at(2, 0), p.intensity_at(3, 0)), (Some(255), None));
    }
}
