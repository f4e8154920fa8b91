//! The BSP auto-partition over triangle meshes against brute force (every triangle tested with the
//! same watertight test), and the watertightness promise: rays aimed at the shared edges and vertices
//! of closed meshes never pass through.

use glam::{DVec3, Vec3};
use isotrace_accel::bsp::{BspOptions, BspTree};
use isotrace_accel::{Accelerator, Ray};
use isotrace_geom::{ShearedRay, Triangle};
mod testbase;

use std::collections::HashMap;
use testbase::{Rng, sphere_mesh};

/// An indexed mesh: shared vertices are shared indices.
struct Mesh {
    vertices: Vec<Vec3>,
    faces: Vec<[u32; 3]>,
}

impl Mesh {
    fn append(&mut self, other: Mesh) {
        let base = self.vertices.len() as u32;
        self.vertices.extend(other.vertices);
        self.faces.extend(other.faces.into_iter().map(|f| f.map(|i| i + base)));
    }

    fn triangles(&self) -> Vec<Triangle> {
        self.faces
            .iter()
            .map(|f| {
                Triangle::new(self.vertices[f[0] as usize], self.vertices[f[1] as usize], self.vertices[f[2] as usize])
            })
            .collect()
    }

    /// Every edge shared by two faces, once.
    fn shared_edges(&self) -> Vec<(u32, u32)> {
        let mut count: HashMap<(u32, u32), u32> = HashMap::new();
        for f in &self.faces {
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                *count.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        let mut edges: Vec<_> = count.into_iter().filter(|&(_, c)| c == 2).map(|(e, _)| e).collect();
        edges.sort_unstable();
        edges
    }
}

/// A closed sphere (the test base's), as a [`Mesh`].
fn sphere(levels: u32, center: Vec3, radius: f32) -> Mesh {
    let (vertices, faces) = sphere_mesh(levels, center, radius);
    Mesh { vertices, faces }
}

/// A closed cube `[min, min + size]³`, each face cut into `n × n` squares of two triangles, vertices
/// shared along the cube's edges.
fn cube(n: u32, min: Vec3, size: f32) -> Mesh {
    let mut index: HashMap<[u32; 3], u32> = HashMap::new();
    let mut vertices = Vec::new();
    let mut vertex = |g: [u32; 3], vertices: &mut Vec<Vec3>| {
        *index.entry(g).or_insert_with(|| {
            vertices.push(min + Vec3::new(g[0] as f32, g[1] as f32, g[2] as f32) * (size / n as f32));
            vertices.len() as u32 - 1
        })
    };
    let mut faces = Vec::new();
    for axis in 0..3 {
        for side in [0, n] {
            for i in 0..n {
                for j in 0..n {
                    let at = |di: u32, dj: u32| {
                        let mut g = [0; 3];
                        g[axis] = side;
                        g[(axis + 1) % 3] = i + di;
                        g[(axis + 2) % 3] = j + dj;
                        g
                    };
                    let (a, b, c, d) = (at(0, 0), at(1, 0), at(1, 1), at(0, 1));
                    let [a, b, c, d] = [a, b, c, d].map(|g| vertex(g, &mut vertices));
                    faces.push([a, b, c]);
                    faces.push([a, c, d]);
                }
            }
        }
    }
    Mesh { vertices, faces }
}

/// Several closed meshes apart from each other, so the planes partition something.
fn scene() -> Mesh {
    let mut mesh = sphere(3, Vec3::new(0.0, 0.0, 0.0), 1.0);
    mesh.append(cube(4, Vec3::new(2.0, -1.0, -1.0), 2.0));
    mesh.append(sphere(2, Vec3::new(-3.0, 1.5, 0.5), 0.8));
    mesh.append(cube(3, Vec3::new(-1.0, -4.0, 1.0), 1.5));
    mesh.append(sphere(2, Vec3::new(1.0, 3.0, -2.0), 1.2));
    mesh
}

fn build(triangles: &[Triangle]) -> (Vec<[DVec3; 3]>, BspTree) {
    let wide: Vec<[DVec3; 3]> = triangles.iter().map(|t| [t.a.as_dvec3(), t.b.as_dvec3(), t.c.as_dvec3()]).collect();
    let bsp = BspTree::build_for_triangles(&wide, BspOptions::default()).unwrap();
    bsp.validate_triangles(&wide).unwrap();
    (wide, bsp)
}

fn closest(bsp: &BspTree, triangles: &[Triangle], ray: &Ray) -> Option<(u32, f32)> {
    let mut sheared = ShearedRay::new(ray);
    bsp.closest_hit(ray, |p, shrunk| {
        sheared.tmax = shrunk.tmax;
        triangles[p as usize].intersect(&sheared).map(|h| h.t)
    })
    .map(|h| (h.primitive, h.t))
}

fn brute(triangles: &[Triangle], ray: &Ray) -> Option<(u32, f32)> {
    let sheared = ShearedRay::new(ray);
    let mut best: Option<(u32, f32)> = None;
    for (i, t) in triangles.iter().enumerate() {
        if let Some(h) = t.intersect(&sheared)
            && best.is_none_or(|b| h.t < b.1)
        {
            best = Some((i as u32, h.t));
        }
    }
    best
}

/// Same hit or miss as brute force, `t` within 1e-5 relative, and the same occlusion answer.
fn check(bsp: &BspTree, triangles: &[Triangle], ray: &Ray) -> Option<(u32, f32)> {
    let got = closest(bsp, triangles, ray);
    let want = brute(triangles, ray);
    match (got, want) {
        (None, None) => {}
        (Some(g), Some(w)) => {
            assert!((g.1 - w.1).abs() <= 1e-5 * w.1.abs().max(1.0), "{ray:?}: bsp {g:?}, brute force {w:?}")
        }
        _ => panic!("{ray:?}: bsp {got:?}, brute force {want:?}"),
    }
    let sheared = ShearedRay::new(ray);
    let any = bsp.any_hit(ray, |p, _| triangles[p as usize].intersect(&sheared).map(|h| h.t));
    assert_eq!(any.is_some(), want.is_some(), "{ray:?}: any hit {any:?}");
    got
}

#[test]
fn the_tree_partitions_and_validates() {
    let mesh = scene();
    let triangles = mesh.triangles();
    let (wide, bsp) = build(&triangles);
    let stats = bsp.stats();
    assert!(stats.depth > 4 && stats.leaves > 16, "{stats:?}");
    assert!(bsp.nodes().iter().any(|n| !n.is_leaf() && n.count > 1), "cube faces are coplanar sets");
    // a triangle moved elsewhere breaks validation
    let mut moved = wide.clone();
    moved[10] = moved[10].map(|v| v + DVec3::new(0.0, 0.0, 7.0));
    assert!(bsp.validate_triangles(&moved).is_err());
}

#[test]
fn random_rays_agree_with_brute_force() {
    let mesh = scene();
    let triangles = mesh.triangles();
    let (_, bsp) = build(&triangles);
    let mut rng = Rng(5);
    let mut hits = 0;
    for k in 0..4000 {
        let origin = rng.vec_f32(-6.0, 6.0);
        let direction = match k % 4 {
            // towards a random vertex, so most rays hit
            0 | 1 => (mesh.vertices[(rng.unit_f32() * mesh.vertices.len() as f32) as usize % mesh.vertices.len()]
                + rng.vec_f32(-0.3, 0.3)
                - origin)
                .normalize_or(Vec3::X),
            2 => rng.direction_f32(),
            // axis-parallel
            _ => [Vec3::X, -Vec3::Y, Vec3::Z][k % 3],
        };
        let (tmin, tmax) =
            if k % 7 == 0 { (rng.unit_f32() * 3.0, 3.0 + rng.unit_f32() * 4.0) } else { (0.0, f32::INFINITY) };
        let ray = Ray::with_range(origin, direction, tmin, tmax);
        hits += usize::from(check(&bsp, &triangles, &ray).is_some());
    }
    assert!(hits > 1500, "only {hits} rays hit");
}

#[test]
fn rays_at_shared_edges_and_vertices_never_pass_through() {
    let mesh = scene();
    let triangles = mesh.triangles();
    let (_, bsp) = build(&triangles);
    let mut rng = Rng(17);
    let centers = [
        Vec3::ZERO,
        Vec3::new(3.0, 0.0, 0.0),
        Vec3::new(-3.0, 1.5, 0.5),
        Vec3::new(-0.25, -3.25, 1.75),
        Vec3::new(1.0, 3.0, -2.0),
    ];
    let mut targets: Vec<Vec3> = mesh.vertices.clone();
    for (a, b) in mesh.shared_edges() {
        let (a, b) = (mesh.vertices[a as usize], mesh.vertices[b as usize]);
        targets.push((a + b) * 0.5);
        targets.push(a + (b - a) * 0.25);
    }
    for (k, &target) in targets.iter().enumerate() {
        // from the center of the mesh the target is on (inside: must hit), and from far outside
        let inside = *centers.iter().min_by(|a, b| a.distance(target).total_cmp(&b.distance(target))).unwrap();
        let outside = target + rng.direction_f32() * 9.0;
        for origin in [inside, outside] {
            let ray = Ray::new(origin, target - origin);
            let got = check(&bsp, &triangles, &ray);
            if origin == inside {
                assert!(got.is_some(), "target {k} {target:?}: the ray from inside left the closed mesh");
            }
        }
        // axis-parallel through the target, and in the plane of an axis (along cube faces)
        let axis = [Vec3::X, Vec3::Y, Vec3::Z][k % 3];
        check(&bsp, &triangles, &Ray::new(target - axis * 10.0, axis));
        let in_plane = Vec3::new(axis.y, axis.z, axis.x) + Vec3::new(axis.z, axis.x, axis.y) * 0.5;
        check(&bsp, &triangles, &Ray::new(target - in_plane * 10.0, in_plane));
    }
}

#[test]
fn random_soups_with_degenerate_triangles_agree_with_brute_force() {
    for seed in 0..6u64 {
        let mut rng = Rng(seed);
        let mut triangles = Vec::new();
        for i in 0..400 {
            let a = rng.vec_f32(-5.0, 5.0);
            let t = match i % 10 {
                // zero area: a repeated vertex, a point, three collinear vertices
                0 => Triangle::new(a, a, a + rng.vec_f32(-1.0, 1.0)),
                1 => Triangle::new(a, a, a),
                2 => {
                    let d = rng.vec_f32(-1.0, 1.0);
                    Triangle::new(a, a + d, a + d * 2.0)
                }
                // axis-aligned (many share planes exactly)
                3 => Triangle::new(
                    Vec3::new(a.x, a.y, 1.0),
                    Vec3::new(a.x + 1.0, a.y, 1.0),
                    Vec3::new(a.x, a.y + 1.0, 1.0),
                ),
                _ => Triangle::new(a, a + rng.vec_f32(-1.5, 1.5), a + rng.vec_f32(-1.5, 1.5)),
            };
            triangles.push(t);
        }
        let (_, bsp) = build(&triangles);
        for k in 0..600 {
            let origin = rng.vec_f32(-7.0, 7.0);
            let direction = if k % 5 == 0 { Vec3::new(0.3, -0.2, 0.0).normalize() } else { rng.direction_f32() };
            let origin = if k % 5 == 0 { Vec3::new(origin.x, origin.y, 1.0) } else { origin };
            check(&bsp, &triangles, &Ray::new(origin, direction));
        }
    }
}

#[test]
fn empty_and_invalid_inputs() {
    let bsp = BspTree::build_for_triangles(&[], BspOptions::default()).unwrap();
    assert!(bsp.closest_hit(&Ray::new(Vec3::ZERO, Vec3::X), |_, _| Some(1.0)).is_none());
    bsp.validate_triangles(&[]).unwrap();
    let bad = [[DVec3::ZERO, DVec3::X, DVec3::new(f64::NAN, 0.0, 0.0)]];
    assert!(BspTree::build_for_triangles(&bad, BspOptions::default()).is_err());
    assert!(
        BspTree::build_for_triangles(&[[DVec3::ZERO, DVec3::X, DVec3::Y]], BspOptions::default().with_leaf_size(0))
            .is_err()
    );
    // a tree over one triangle; NaN and zero rays miss
    let one = BspTree::build_for_triangles(&[[DVec3::ZERO, DVec3::X, DVec3::Y]], BspOptions::default()).unwrap();
    for ray in [Ray::new(Vec3::splat(f32::NAN), Vec3::Z), Ray::new(Vec3::ZERO, Vec3::ZERO)] {
        assert!(one.closest_hit(&ray, |_, _| Some(0.0)).is_none());
    }
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    /// Lattice coordinates often (shared planes, edges and vertices), any value otherwise.
    fn coordinate() -> impl Strategy<Value = f32> {
        prop_oneof![(-4i32..=4).prop_map(|i| i as f32 * 0.5), -2.0f32..2.0]
    }

    fn point() -> impl Strategy<Value = Vec3> {
        (coordinate(), coordinate(), coordinate()).prop_map(|(x, y, z)| Vec3::new(x, y, z))
    }

    fn ray() -> impl Strategy<Value = Ray> {
        let component = prop_oneof![(-1i32..=1).prop_map(|i| i as f32), -1.0f32..1.0];
        (point(), (component.clone(), component.clone(), component))
            .prop_map(|(o, (x, y, z))| Ray::new(o * 2.0, Vec3::new(x, y, z)))
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

        #[test]
        fn soups_agree_with_brute_force(
            corners in prop::collection::vec((point(), point(), point()), 0..80),
            rays in prop::collection::vec(ray(), 1..40),
            leaf_size in 1usize..4,
        ) {
            let triangles: Vec<Triangle> = corners.iter().map(|&(a, b, c)| Triangle::new(a, b, c)).collect();
            let wide: Vec<[DVec3; 3]> = triangles.iter().map(|t| [t.a.as_dvec3(), t.b.as_dvec3(), t.c.as_dvec3()]).collect();
            let bsp = BspTree::build_for_triangles(&wide, BspOptions::default().with_leaf_size(leaf_size)).unwrap();
            prop_assert!(bsp.validate_triangles(&wide).is_ok());
            for ray in &rays {
                let got = closest(&bsp, &triangles, ray);
                let want = brute(&triangles, ray);
                match (got, want) {
                    (None, None) => {}
                    (Some(g), Some(w)) => prop_assert!((g.1 - w.1).abs() <= 1e-5 * w.1.abs().max(1.0), "{:?}: {:?} vs {:?}", ray, g, w),
                    _ => prop_assert!(false, "{:?}: bsp {:?}, brute force {:?}", ray, got, want),
                }
            }
        }
    }
}
