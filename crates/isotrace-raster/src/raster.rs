//! The rasterizer: near-plane clipping (Sutherland and Hodgman 1974), edge-function scan
//! conversion (Pineda 1988) into a z-buffer of 1/depth (Catmull 1974), perspective-correct normals
//! (Heckbert and Moreton 1991), deferred per-sample shading and a box filter down to pixels.

use crate::{Camera, Lighting, Picture, RasterError};
use glam::{Vec2, Vec3};
use isotrace_mesh::Mesh;
use std::borrow::Cow;

/// The largest picture side, in pixels.
pub const MAX_SIZE: u32 = 8192;
/// The largest supersampling factor (samples along each axis of a pixel).
pub const MAX_SUPERSAMPLING: u32 = 4;

/// A vertex in camera space: position (the camera looks down −z) and normal.
#[derive(Clone, Copy, Debug)]
struct CameraVertex {
    position: Vec3,
    normal: Vec3,
}

/// A vertex on screen: sample coordinates, 1/depth, and normal/depth (both affine on screen).
#[derive(Clone, Copy, Debug)]
struct ScreenVertex {
    at: Vec2,
    inverse_depth: f32,
    normal_over_depth: Vec3,
}

/// Renders meshes into pictures of one size, keeping its sample buffers between renders.
#[derive(Clone, Debug)]
pub struct Rasterizer {
    width: u32,
    height: u32,
    supersampling: u32,
    /// 1/depth of the nearest surface per sample (0: nothing drawn).
    inverse_depth: Vec<f32>,
    /// normal/depth of that surface, interpolated.
    normal_over_depth: Vec<Vec3>,
}

impl Rasterizer {
    /// A rasterizer for pictures of `width` × `height` pixels, each the average of
    /// `supersampling` × `supersampling` samples (1 for none; 2 is a good antialiased preview).
    pub fn new(width: u32, height: u32, supersampling: u32) -> Result<Rasterizer, RasterError> {
        if !(1..=MAX_SIZE).contains(&width) || !(1..=MAX_SIZE).contains(&height) {
            return Err(RasterError::Size { width, height, max: MAX_SIZE });
        }
        if !(1..=MAX_SUPERSAMPLING).contains(&supersampling) {
            return Err(RasterError::Supersampling { got: supersampling, max: MAX_SUPERSAMPLING });
        }
        let samples = (width * supersampling) as usize * (height * supersampling) as usize;
        Ok(Rasterizer {
            width,
            height,
            supersampling,
            inverse_depth: vec![0.0; samples],
            normal_over_depth: vec![Vec3::ZERO; samples],
        })
    }

    /// The picture's width and height in pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Renders `mesh` seen by `camera`, lit by `lighting`. Uses the mesh's per-vertex normals, or
    /// area-weighted ones computed here when it has none. Errors for a mesh that fails
    /// [`Mesh::validate`] or a bad camera.
    pub fn render(&mut self, mesh: &Mesh, camera: &Camera, lighting: &Lighting) -> Result<Picture, RasterError> {
        mesh.validate()?;
        let [right, up, back] = camera.basis()?;
        let mesh: Cow<'_, Mesh> = if mesh.has_normals() || mesh.is_empty() {
            Cow::Borrowed(mesh)
        } else {
            let mut with_normals = mesh.clone();
            with_normals.compute_normals();
            Cow::Owned(with_normals)
        };
        let to_camera = |p: Vec3| {
            let q = p - camera.eye;
            Vec3::new(q.dot(right), q.dot(up), q.dot(back))
        };
        let vertices: Vec<CameraVertex> = mesh
            .positions
            .iter()
            .enumerate()
            .map(|(i, &p)| {
                let n = mesh.normals.get(i).copied().unwrap_or(Vec3::ZERO);
                CameraVertex { position: to_camera(p), normal: Vec3::new(n.dot(right), n.dot(up), n.dot(back)) }
            })
            .collect();
        self.inverse_depth.fill(0.0);
        self.normal_over_depth.fill(Vec3::ZERO);
        let (sample_width, sample_height) = (self.width * self.supersampling, self.height * self.supersampling);
        let focal = camera.focal_length(sample_height as f32);
        let center = Vec2::new(0.5 * sample_width as f32, 0.5 * sample_height as f32);
        let project = |v: &CameraVertex| {
            let inverse_depth = 1.0 / -v.position.z;
            ScreenVertex {
                at: center + Vec2::new(v.position.x, -v.position.y) * (focal * inverse_depth),
                inverse_depth,
                normal_over_depth: v.normal * inverse_depth,
            }
        };
        let mut polygon = Vec::with_capacity(4);
        for triangle in &mesh.triangles {
            let corners = triangle.map(|i| vertices[i as usize]);
            clip_near(&corners, camera.near, &mut polygon);
            if polygon.len() < 3 {
                continue;
            }
            let first = project(&polygon[0]);
            for pair in polygon[1..].windows(2) {
                self.fill(first, project(&pair[0]), project(&pair[1]));
            }
        }
        Ok(self.resolve(focal, center, lighting))
    }

    /// Scan-converts one triangle into the z-buffer (either winding: triangles are two-sided).
    fn fill(&mut self, a: ScreenVertex, b: ScreenVertex, c: ScreenVertex) {
        let (a, b, c) = if edge(a.at, b.at, c.at) < 0.0 { (a, c, b) } else { (a, b, c) };
        let area = edge(a.at, b.at, c.at);
        if !(area > 0.0 && area.is_finite()) {
            return;
        }
        let width = self.width * self.supersampling;
        let height = self.height * self.supersampling;
        let low = a.at.min(b.at).min(c.at);
        let high = a.at.max(b.at).max(c.at);
        // samples at pixel centers (i + ½, j + ½) inside the triangle's box and the picture
        let x0 = (low.x - 0.5).ceil().max(0.0) as u32;
        let y0 = (low.y - 0.5).ceil().max(0.0) as u32;
        let x1 = ((high.x - 0.5).floor() as i64).min(i64::from(width) - 1);
        let y1 = ((high.y - 0.5).floor() as i64).min(i64::from(height) - 1);
        if x1 < 0 || y1 < 0 {
            return;
        }
        let inverse_area = 1.0 / area;
        for y in y0..=y1 as u32 {
            let row = (y * width) as usize;
            for x in x0..=x1 as u32 {
                let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                // barycentric weights; samples on an edge belong to both sides (the z-buffer keeps one)
                let (wa, wb, wc) = (edge(b.at, c.at, p), edge(c.at, a.at, p), edge(a.at, b.at, p));
                if wa < 0.0 || wb < 0.0 || wc < 0.0 {
                    continue;
                }
                let (wa, wb, wc) = (wa * inverse_area, wb * inverse_area, wc * inverse_area);
                let inverse_depth = wa * a.inverse_depth + wb * b.inverse_depth + wc * c.inverse_depth;
                let i = row + x as usize;
                if inverse_depth > self.inverse_depth[i] {
                    self.inverse_depth[i] = inverse_depth;
                    self.normal_over_depth[i] =
                        a.normal_over_depth * wa + b.normal_over_depth * wb + c.normal_over_depth * wc;
                }
            }
        }
    }

    /// Shades every drawn sample and averages the samples of each pixel.
    fn resolve(&self, focal: f32, center: Vec2, lighting: &Lighting) -> Picture {
        let s = self.supersampling;
        let sample_width = self.width * s;
        let mut intensity = Vec::with_capacity((self.width * self.height) as usize);
        let per_pixel = (s * s) as f32;
        for y in 0..self.height {
            for x in 0..self.width {
                let mut sum = 0.0;
                for sy in y * s..(y + 1) * s {
                    for sx in x * s..(x + 1) * s {
                        let i = (sy * sample_width + sx) as usize;
                        let inverse_depth = self.inverse_depth[i];
                        if inverse_depth <= 0.0 {
                            continue;
                        }
                        let normal = (self.normal_over_depth[i] / inverse_depth).normalize_or_zero();
                        // the sample's ray, from the eye through (sx + ½, sy + ½); the eye is opposite it
                        let ray = Vec3::new(sx as f32 + 0.5 - center.x, center.y - (sy as f32 + 0.5), -focal);
                        sum += lighting.intensity(normal, -ray.normalize());
                    }
                }
                intensity.push((sum / per_pixel * 255.0).round().clamp(0.0, 255.0) as u8);
            }
        }
        Picture::from_intensity(self.width, self.height, intensity, lighting.albedo)
    }
}

/// Twice the signed area of (a, b, p): positive when p is to the left of a → b in a y-down frame
/// seen as y-up, i.e. the same sign for every point inside a consistently wound triangle.
#[inline]
fn edge(a: Vec2, b: Vec2, p: Vec2) -> f32 {
    (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)
}

/// Sutherland–Hodgman against the near plane: the part of the triangle at depth ≥ `near`
/// (−z ≥ near), as a convex polygon of 0, 3 or 4 vertices in `out`.
fn clip_near(triangle: &[CameraVertex; 3], near: f32, out: &mut Vec<CameraVertex>) {
    out.clear();
    let inside = |v: &CameraVertex| -v.position.z >= near;
    for i in 0..3 {
        let (current, next) = (triangle[i], triangle[(i + 1) % 3]);
        if inside(&current) {
            out.push(current);
        }
        if inside(&current) != inside(&next) {
            // where the edge crosses depth = near
            let t = (near + current.position.z) / (current.position.z - next.position.z);
            out.push(CameraVertex {
                position: current.position.lerp(next.position, t),
                normal: current.normal.lerp(next.normal, t),
            });
        }
    }
}
