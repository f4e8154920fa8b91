//! Renders with a known answer: a sphere's disc has the radius perspective predicts and is
//! brighter toward the key light; the z-buffer keeps the nearer surface in any drawing order;
//! triangles crossing the near plane are clipped, not lost or mangled.

use crate::{Camera, Lighting, Picture, RasterError, Rasterizer};
use glam::Vec3;
use isotrace_mesh::Mesh;

/// A UV sphere of `radius` around `center` with exact normals: `rings` bands of latitude and
/// `segments` of longitude.
fn sphere(center: Vec3, radius: f32, rings: u32, segments: u32) -> Mesh {
    let mut mesh = Mesh::new();
    let (pi, tau) = (std::f32::consts::PI, std::f32::consts::TAU);
    for ring in 0..=rings {
        let theta = pi * ring as f32 / rings as f32;
        for segment in 0..segments {
            let phi = tau * segment as f32 / segments as f32;
            let n = Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
            mesh.positions.push(center + n * radius);
            mesh.normals.push(n);
        }
    }
    let index = |ring: u32, segment: u32| ring * segments + segment % segments;
    for ring in 0..rings {
        for segment in 0..segments {
            let (a, b) = (index(ring, segment), index(ring, segment + 1));
            let (c, d) = (index(ring + 1, segment), index(ring + 1, segment + 1));
            mesh.triangles.push([a, b, d]);
            mesh.triangles.push([a, d, c]);
        }
    }
    mesh
}

/// Lighting whose intensity is 1 on every surface: the picture is then the coverage.
const FLAT: Lighting = Lighting { albedo: [1.0; 3], ambient: 1.0, key: 0.0, key_direction: Vec3::Z, headlight: 0.0 };

fn camera_on_z(distance: f32, fov: f32) -> Camera {
    Camera::look_at(Vec3::new(0.0, 0.0, distance), Vec3::ZERO, Vec3::Y, fov).unwrap()
}

/// (covered area in pixels, centroid x, centroid y) of a picture, weighting pixels by intensity.
fn coverage(p: &Picture) -> (f64, f64, f64) {
    let (mut area, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for y in 0..p.height {
        for x in 0..p.width {
            let w = f64::from(p.intensity_at(x, y).unwrap()) / 255.0;
            area += w;
            sx += w * (f64::from(x) + 0.5);
            sy += w * (f64::from(y) + 0.5);
        }
    }
    (area, sx / area, sy / area)
}

#[test]
fn a_sphere_is_a_disc_of_the_predicted_radius() {
    let (radius, distance, fov) = (1.0f32, 6.0f32, 30.0f32);
    let mesh = sphere(Vec3::ZERO, radius, 96, 192);
    let picture = Rasterizer::new(320, 240, 2).unwrap().render(&mesh, &camera_on_z(distance, fov), &FLAT).unwrap();
    // the silhouette is the cone tangent to the sphere: angular radius asin(r / d)
    let focal = 120.0 / (0.5 * f64::from(fov).to_radians()).tan();
    let expected = focal * (f64::from(radius) / f64::from(distance)).asin().tan();
    let (area, cx, cy) = coverage(&picture);
    let measured = (area / std::f64::consts::PI).sqrt();
    assert!((measured - expected).abs() < 0.01 * expected, "radius {measured} px, expected {expected} px");
    assert!((cx - 160.0).abs() < 0.1 && (cy - 120.0).abs() < 0.1, "centroid {cx}, {cy}");
    // every pixel well inside the disc is fully covered, every pixel well outside is empty
    for (x, y) in [(160, 120), (160 + (expected * 0.9) as u32, 120), (160, 120 - (expected * 0.9) as u32)] {
        assert_eq!(picture.intensity_at(x, y), Some(255), "({x}, {y})");
    }
    assert_eq!(picture.intensity_at(160 + (expected * 1.1) as u32, 120), Some(0));
}

#[test]
fn a_sphere_is_brighter_toward_the_light() {
    let mesh = sphere(Vec3::ZERO, 1.0, 48, 96);
    let lighting = Lighting::default();
    let picture = Rasterizer::new(320, 240, 2).unwrap().render(&mesh, &camera_on_z(6.0, 30.0), &lighting).unwrap();
    // the key light is up and to the left (camera space x < 0, y > 0): image x < 160, y < 120
    let (mut toward, mut away) = ((0.0, 0), (0.0, 0));
    let mut brightest = (0, 0, 0u8);
    for y in 0..240 {
        for x in 0..320 {
            let i = picture.intensity_at(x, y).unwrap();
            if i == 0 {
                continue;
            }
            if i > brightest.2 {
                brightest = (x, y, i);
            }
            let quadrant = if x < 160 && y < 120 {
                &mut toward
            } else if x >= 160 && y >= 120 {
                &mut away
            } else {
                continue;
            };
            quadrant.0 += f64::from(i);
            quadrant.1 += 1;
        }
    }
    let (toward, away) = (toward.0 / f64::from(toward.1), away.0 / f64::from(away.1));
    assert!(toward > 1.5 * away, "mean intensity {toward} toward the light, {away} away from it");
    assert!(brightest.0 < 160 && brightest.1 < 120, "the highlight is at {brightest:?}");
    // the darkest lit pixels still get the ambient light
    let ambient = (lighting.ambient * 255.0) as u8;
    let min_inside = (100..220).filter_map(|x| picture.intensity_at(x, 120)).filter(|&i| i > 0).min().unwrap();
    assert!(min_inside >= ambient, "{min_inside} < {ambient}");
}

#[test]
fn rendering_is_deterministic_with_at_most_256_colours() {
    let mesh = sphere(Vec3::new(0.2, -0.1, 0.0), 1.0, 24, 48);
    let mut rasterizer = Rasterizer::new(96, 64, 3).unwrap();
    let camera = camera_on_z(5.0, 40.0);
    let first = rasterizer.render(&mesh, &camera, &Lighting::default()).unwrap();
    // a render in between leaves nothing behind in the reused buffers
    rasterizer.render(&sphere(Vec3::ZERO, 2.0, 8, 16), &camera, &FLAT).unwrap();
    let second = rasterizer.render(&mesh, &camera, &Lighting::default()).unwrap();
    assert_eq!(first, second);
    let mut colours: Vec<&[u8]> = first.rgb.chunks_exact(3).collect();
    colours.sort();
    colours.dedup();
    assert!(colours.len() <= 256 && colours.len() > 20, "{} colours", colours.len());
}

/// A square of side `size` at depth plane z, with every normal `normal`.
fn square(z: f32, size: f32, normal: Vec3) -> Mesh {
    let h = 0.5 * size;
    let positions = vec![Vec3::new(-h, -h, z), Vec3::new(h, -h, z), Vec3::new(h, h, z), Vec3::new(-h, h, z)];
    Mesh { positions, triangles: vec![[0, 1, 2], [0, 2, 3]], normals: vec![normal; 4] }
}

#[test]
fn the_z_buffer_keeps_the_nearer_surface_in_any_order() {
    // lit by the headlight only: the near square faces the eye (255), the far one is tilted (≈ 128)
    let headlight = Lighting { ambient: 0.0, key: 0.0, headlight: 1.0, ..FLAT };
    let near = square(1.0, 1.0, Vec3::Z);
    let far = square(-1.0, 4.0, Vec3::new(0.0, 3f32.sqrt(), 1.0).normalize());
    let camera = camera_on_z(5.0, 40.0);
    let mut rasterizer = Rasterizer::new(64, 64, 1).unwrap();
    for order in [[&near, &far], [&far, &near]] {
        let mut both = order[0].clone();
        both.append(order[1]);
        let p = rasterizer.render(&both, &camera, &headlight).unwrap();
        assert_eq!(p.intensity_at(32, 32), Some(255));
        let edge = p.intensity_at(8, 32).unwrap();
        assert!((110..=140).contains(&edge), "the far square around the near one: {edge}");
    }
}

#[test]
fn triangles_through_the_near_plane_are_clipped() {
    // a floor under the eye that reaches from behind the camera to far in front of it
    let floor = Mesh {
        positions: vec![Vec3::new(-5.0, -1.0, 10.0), Vec3::new(5.0, -1.0, 10.0), Vec3::new(0.0, -1.0, -50.0)],
        triangles: vec![[0, 1, 2]],
        normals: vec![Vec3::Y; 3],
    };
    let camera = Camera::look_at(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), Vec3::Y, 60.0).unwrap();
    let p = Rasterizer::new(64, 48, 1).unwrap().render(&floor, &camera, &FLAT).unwrap();
    // the bottom row (the floor just in front of the eye) is covered, the top half (sky) is not
    assert!((8..56).all(|x| p.intensity_at(x, 47) == Some(255)));
    assert!((0..64).all(|x| (0..23).all(|y| p.intensity_at(x, y) == Some(0))));
}

#[test]
fn meshes_without_normals_get_them_and_bad_input_is_an_error() {
    let mut flat = sphere(Vec3::ZERO, 1.0, 12, 24);
    flat.normals.clear();
    let camera = camera_on_z(5.0, 40.0);
    let p = Rasterizer::new(32, 32, 1).unwrap().render(&flat, &camera, &Lighting::default()).unwrap();
    assert!(p.intensity_at(16, 16).unwrap() > 100);
    assert!(matches!(Rasterizer::new(0, 10, 1), Err(RasterError::Size { .. })));
    assert!(matches!(Rasterizer::new(10, 10, 0), Err(RasterError::Supersampling { .. })));
    let mut broken = flat.clone();
    broken.positions[0].x = f32::NAN;
    assert!(matches!(Rasterizer::new(8, 8, 1).unwrap().render(&broken, &camera, &FLAT), Err(RasterError::Mesh(_))));
    let empty = Rasterizer::new(8, 8, 1).unwrap().render(&Mesh::new(), &camera, &FLAT).unwrap();
    assert!(empty.intensity.iter().all(|&i| i == 0));
}
