//! `MeshAccel` against brute force (every triangle tested with the same watertight test), and the
//! watertightness promise: rays aimed at the shared edges and vertices of a closed mesh never pass
//! through.

mod testbase;

use glam::Vec3;
use isotrace_accel::bvh::Quality;
use isotrace_accel::{Accelerator, MeshAccel, MeshAccelError, MeshHit, Ray, StructureKind, TraversalStats};
use isotrace_geom::{Frustum, Point3, ShearedRay, Triangle, Visibility};
use testbase::{Rng, sphere_mesh};

const QUALITIES: [Quality; 3] = [Quality::Fast, Quality::Medium, Quality::High];

/// Every structure, the BVH at every quality.
fn kinds() -> Vec<StructureKind> {
    let mut kinds: Vec<StructureKind> = QUALITIES.iter().map(|&q| StructureKind::Bvh(q)).collect();
    kinds.extend(StructureKind::NAMES.iter().filter(|&&n| n != "bvh").map(|n| n.parse::<StructureKind>().unwrap()));
    kinds
}

/// The nearest hit over every triangle.
fn brute_force(vertices: &[Vec3], faces: &[[u32; 3]], ray: &Ray) -> Option<MeshHit> {
    let sheared = ShearedRay::new(ray);
    let mut best: Option<MeshHit> = None;
    for (i, f) in faces.iter().enumerate() {
        let tri = Triangle::new(vertices[f[0] as usize], vertices[f[1] as usize], vertices[f[2] as usize]);
        if let Some(h) = tri.intersect(&sheared)
            && best.is_none_or(|b| h.t < b.t)
        {
            best = Some(MeshHit { t: h.t, primitive: i as u32, u: h.u, v: h.v });
        }
    }
    best
}

fn assert_agrees(accel: &MeshAccel, vertices: &[Vec3], faces: &[[u32; 3]], ray: &Ray) {
    let got = accel.intersect(ray);
    let want = brute_force(vertices, faces, ray);
    match (got, want) {
        (None, None) => {}
        (Some(g), Some(w)) => {
            assert!((g.t - w.t).abs() <= 1e-5 * w.t.abs().max(1.0), "{ray:?}: t {} vs {}", g.t, w.t);
            if g.primitive != w.primitive {
                // a tie (an edge or vertex shared by two triangles): the same t
                assert_eq!(g.t, w.t, "{ray:?}: different triangles at different t");
            } else {
                assert_eq!((g.u, g.v), (w.u, w.v));
            }
        }
        _ => panic!("{ray:?}: accel {got:?}, brute force {want:?}"),
    }
    assert_eq!(accel.occluded(ray), want.is_some(), "{ray:?}");
}

#[test]
fn rays_at_shared_edges_and_vertices_of_a_closed_mesh_never_pass_through() {
    let center = Vec3::new(0.3, -0.2, 0.1);
    let (vertices, faces) = sphere_mesh(4, center, 2.0);
    for kind in kinds() {
        let accel = MeshAccel::new(&vertices, &faces, kind).unwrap();
        // the sphere's area is spread evenly: no triangles are worth testing first for any hit
        assert_eq!(accel.occluder_count(), 0);
        let bounds: Vec<_> = faces
            .iter()
            .map(|f| Triangle::new(vertices[f[0] as usize], vertices[f[1] as usize], vertices[f[2] as usize]).bounds())
            .collect();
        accel.structure().validate(&bounds).unwrap();
        let mut targets: Vec<Vec3> = vertices.clone();
        for f in &faces {
            for k in 0..3 {
                let (a, b) = (vertices[f[k] as usize], vertices[f[(k + 1) % 3] as usize]);
                targets.extend([(a + b) / 2.0, a + 0.3 * (b - a), a + 0.71 * (b - a)]);
            }
        }
        for (n, &target) in targets.iter().enumerate() {
            // from the center and from an inside point off it: a closed mesh is always hit
            for origin in [center, center + Vec3::new(0.4, 0.1, -0.3)] {
                let ray = Ray::new(origin, target - origin);
                let hit = accel
                    .intersect(&ray)
                    .unwrap_or_else(|| panic!("{kind:?}: target {n} {target}: the ray passed through"));
                assert!(hit.t > 0.5 && hit.t < 1.5, "target {n}: t {}", hit.t);
                assert!(accel.occluded(&ray));
            }
            // and from outside, through the target: it enters the closed mesh there
            let outside = center + 3.0 * (target - center);
            assert!(
                accel.intersect(&Ray::new(outside, target - outside)).is_some(),
                "{kind:?}: target {n} from outside"
            );
        }
    }
}

#[test]
fn random_rays_on_a_triangle_soup_agree_with_brute_force() {
    let mut rng = Rng(11);
    let mut vertices = Vec::new();
    let mut faces = Vec::new();
    for i in 0..600u32 {
        let c = rng.vec_f32(-5.0, 5.0);
        let size = if i % 7 == 0 { 3.0 } else { 0.6 };
        vertices.extend([c + rng.vec_f32(-size, size), c + rng.vec_f32(-size, size), c + rng.vec_f32(-size, size)]);
        faces.push([3 * i, 3 * i + 1, 3 * i + 2]);
    }
    // degenerate triangles: a repeated vertex, three collinear points
    let base = vertices.len() as u32;
    vertices.extend([Vec3::ZERO, Vec3::X, 2.0 * Vec3::X]);
    faces.extend([[base, base, base + 1], [base, base + 1, base + 2]]);
    for kind in kinds() {
        let accel = MeshAccel::new(&vertices, &faces, kind).unwrap();
        let mut rays = Vec::new();
        for _ in 0..3000 {
            rays.push(Ray::new(rng.vec_f32(-8.0, 8.0), rng.vec_f32(-1.0, 1.0)));
        }
        // axis-parallel rays, bounded ranges, and rays along the degenerate triangles' line
        for axis in [Vec3::X, Vec3::Y, Vec3::Z, -Vec3::X, -Vec3::Y, -Vec3::Z] {
            for _ in 0..100 {
                rays.push(Ray::new(rng.vec_f32(-6.0, 6.0), axis));
            }
        }
        for _ in 0..300 {
            let o = rng.vec_f32(-6.0, 6.0);
            rays.push(Ray::with_range(o, rng.vec_f32(-1.0, 1.0), 0.5 * rng.unit_f32(), 2.0 + 4.0 * rng.unit_f32()));
        }
        rays.push(Ray::new(Vec3::new(-1.0, 0.0, 0.0), Vec3::X));
        let mut hits = 0;
        for ray in &rays {
            assert_agrees(&accel, &vertices, &faces, ray);
            hits += accel.intersect(ray).is_some() as usize;
        }
        assert!(hits > rays.len() / 5, "too few hits ({hits}) for a real test");
        // the batch forms give the single answers
        let mut many = vec![None; rays.len()];
        accel.intersect_many(&rays, &mut many);
        let mut occluded = vec![false; rays.len()];
        accel.occluded_many(&rays, &mut occluded);
        for ((ray, m), o) in rays.iter().zip(&many).zip(&occluded) {
            assert_eq!(*m, accel.intersect(ray));
            assert_eq!(*o, accel.occluded(ray));
        }
        // the hierarchy culls: far fewer triangles tested than there are
        let mut stats = TraversalStats::default();
        for ray in &rays[..1000] {
            accel.intersect_with_stats(ray, &mut stats);
        }
        assert!(stats.primitives_tested < 1000 * faces.len() as u64 / 10, "{stats:?}");
    }
}

#[test]
fn invalid_rays_and_empty_meshes_miss_and_bad_input_is_refused() {
    let (vertices, faces) = sphere_mesh(1, Vec3::ZERO, 1.0);
    let accel = MeshAccel::new(&vertices, &faces, Quality::Medium).unwrap();
    let nan = f32::NAN;
    for ray in [
        Ray::new(Vec3::ZERO, Vec3::ZERO),
        Ray::new(Vec3::ZERO, Vec3::new(nan, 0.0, 1.0)),
        Ray::new(Vec3::splat(nan), Vec3::X),
        Ray::with_range(Vec3::ZERO, Vec3::X, 2.0, 1.0),
        Ray::with_range(Vec3::ZERO, Vec3::X, nan, 1.0),
    ] {
        assert!(accel.intersect(&ray).is_none() && !accel.occluded(&ray), "{ray:?}");
    }
    // a range that ends before the surface
    assert!(accel.intersect(&Ray::with_range(Vec3::ZERO, Vec3::X, 0.0, 0.5)).is_none());
    let empty = MeshAccel::new(&[], &[], Quality::Fast).unwrap();
    assert!(empty.is_empty() && empty.intersect(&Ray::new(Vec3::ZERO, Vec3::X)).is_none());
    assert_eq!(
        MeshAccel::new(&vertices, &[[0, 1, 99]], Quality::Fast).unwrap_err(),
        MeshAccelError::VertexOutOfRange { face: 0, vertex: 99, vertices: vertices.len() }
    );
    let mut bad = vertices.clone();
    bad[3].y = f32::INFINITY;
    assert!(matches!(
        MeshAccel::new(&bad, &faces, Quality::Fast),
        Err(MeshAccelError::NonFiniteVertex { vertex: 3, .. })
    ));
    assert!(MeshAccel::new(&bad, &faces, Quality::Fast).unwrap_err().to_string().contains("vertex 3"));
}

/// A random soup of `n` triangles in `[-5, 5]³`.
fn soup(rng: &mut Rng, n: u32, offset: Vec3) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut vertices = Vec::new();
    let mut faces = Vec::new();
    for i in 0..n {
        let c = rng.vec_f32(-5.0, 5.0) + offset;
        let size = if i % 9 == 0 { 2.0 } else { 0.5 };
        vertices.extend([c + rng.vec_f32(-size, size), c + rng.vec_f32(-size, size), c + rng.vec_f32(-size, size)]);
        faces.push([3 * i, 3 * i + 1, 3 * i + 2]);
    }
    (vertices, faces)
}

#[test]
fn nearest_points_pairs_and_culling_agree_with_brute_force() {
    let mut rng = Rng(23);
    let (vertices, faces) = soup(&mut rng, 400, Vec3::ZERO);
    let (other_vertices, other_faces) = soup(&mut rng, 150, Vec3::new(4.0, 0.0, 0.0));
    let triangles: Vec<Triangle> = faces
        .iter()
        .map(|f| Triangle::new(vertices[f[0] as usize], vertices[f[1] as usize], vertices[f[2] as usize]))
        .collect();
    let others: Vec<Triangle> = other_faces
        .iter()
        .map(|f| {
            Triangle::new(other_vertices[f[0] as usize], other_vertices[f[1] as usize], other_vertices[f[2] as usize])
        })
        .collect();
    for kind in kinds() {
        let accel = MeshAccel::new(&vertices, &faces, kind).unwrap();
        let other = MeshAccel::new(&other_vertices, &other_faces, kind).unwrap();
        // nearest: the smallest exact distance over every triangle
        let points: Vec<Point3> = (0..300).map(|_| rng.vec_f32(-8.0, 8.0).as_dvec3()).collect();
        let mut many = vec![None; points.len()];
        accel.nearest_many(&points, &mut many);
        for (p, got) in points.iter().zip(&many) {
            let want = triangles.iter().map(|t| (t.closest_point(*p).0 - *p).length()).fold(f64::INFINITY, f64::min);
            let got = got.unwrap_or_else(|| panic!("{kind:?}: no nearest point to {p}"));
            assert_eq!(got.distance, want, "{kind:?} at {p}");
            assert!(((got.point - *p).length() - want).abs() < 1e-12);
            assert_eq!(Some(got), accel.nearest(*p));
        }
        assert!(accel.nearest(Point3::splat(f64::NAN)).is_none());
        // pairs within one mesh and between two
        let mut want = Vec::new();
        for a in 0..triangles.len() {
            for b in a + 1..triangles.len() {
                if triangles[a].bounds().overlaps(&triangles[b].bounds()) {
                    want.push((a as u32, b as u32));
                }
            }
        }
        assert_eq!(accel.overlapping_pairs(), want, "{kind:?}");
        let mut want_with = Vec::new();
        for (a, ta) in triangles.iter().enumerate() {
            for (b, tb) in others.iter().enumerate() {
                if ta.bounds().overlaps(&tb.bounds()) {
                    want_with.push((a as u32, b as u32));
                }
            }
        }
        assert!(!want_with.is_empty());
        assert_eq!(accel.overlapping_pairs_with(&other), want_with, "{kind:?}");
        // culling: a triangle with a vertex inside the frustum is kept; one the planes cut off is not
        for _ in 0..20 {
            let eye = rng.vec_f32(-9.0, 9.0).as_dvec3();
            let Some(frustum) =
                Frustum::perspective(eye, -eye, Point3::Y, 1.0, 1.3, 0.1, 8.0 + 10.0 * f64::from(rng.unit_f32()))
            else {
                continue;
            };
            let visible = accel.cull(&frustum);
            for (i, t) in triangles.iter().enumerate() {
                let kept = visible.binary_search(&(i as u32)).is_ok();
                if [t.a, t.b, t.c].iter().any(|v| frustum.contains(v.as_dvec3())) {
                    assert!(kept, "{kind:?}: triangle {i} has a vertex in view but was culled");
                }
                if frustum.classify_aabb(&t.bounds()) == Visibility::Outside {
                    assert!(!kept, "{kind:?}: triangle {i} is outside but was kept");
                }
            }
        }
    }
}

/// The batch answer of each ray against its single answer: the same `t` bit for bit, and the same
/// triangle and barycentrics unless another triangle is hit at exactly that `t` (a shared edge).
fn assert_batch_matches_single(accel: &MeshAccel, rays: &[Ray], what: &str) {
    let mut many = vec![None; rays.len()];
    accel.intersect_many(rays, &mut many);
    let mut occluded = vec![false; rays.len()];
    accel.occluded_many(rays, &mut occluded);
    for (i, ray) in rays.iter().enumerate() {
        let single = accel.intersect(ray);
        match (many[i], single) {
            (None, None) => {}
            (Some(m), Some(s)) => {
                assert_eq!(m.t.to_bits(), s.t.to_bits(), "{what}: ray {i} {ray:?}");
                if m.primitive == s.primitive {
                    assert_eq!((m.u, m.v), (s.u, s.v), "{what}: ray {i}");
                }
            }
            _ => panic!("{what}: ray {i} {ray:?}: batch {:?}, single {single:?}", many[i]),
        }
        assert_eq!(occluded[i], single.is_some(), "{what}: ray {i} {ray:?}");
    }
}

#[test]
fn coherent_batches_give_each_ray_its_own_hit() {
    // Rays eight at a time that share an octant and run within a few degrees of one another go
    // through the BVH as packets; every ray must still get exactly the hit it gets alone.
    let center = Vec3::new(0.3, -0.2, 0.1);
    let (vertices, faces) = sphere_mesh(4, center, 2.0);
    let accel = MeshAccel::new(&vertices, &faces, Quality::Medium).unwrap();
    for origin in [center, center + Vec3::new(0.4, 0.1, -0.3)] {
        let mut rays = Vec::new();
        // eight rays at eight points of the middle tenth of every shared edge
        for f in &faces {
            for k in 0..3 {
                let (a, b) = (vertices[f[k] as usize], vertices[f[(k + 1) % 3] as usize]);
                rays.extend((0..8).map(|j| Ray::new(origin, a + (0.45 + 0.1 * j as f32 / 7.0) * (b - a) - origin)));
            }
        }
        // eight rays at every vertex and just beside it
        for &v in &vertices {
            let side = (v - origin).any_orthonormal_vector();
            rays.extend((0..8).map(|j| Ray::new(origin, v + 1e-4 * j as f32 * side - origin)));
        }
        assert_batch_matches_single(&accel, &rays, "sphere from inside");
        for (i, ray) in rays.iter().enumerate() {
            assert!(accel.intersect(ray).is_some(), "ray {i} passed through");
        }
    }
    // a pinhole camera over a soup with degenerate triangles, with odd lanes: invalid rays, a
    // negative tmin, bounded ranges, a direction along an axis, and groups whose dominant axis varies
    let mut rng = Rng(29);
    let (mut vertices, mut faces) = (Vec::new(), Vec::new());
    for i in 0..800u32 {
        let c = rng.vec_f32(-4.0, 4.0);
        vertices.extend([c + rng.vec_f32(-1.2, 1.2), c + rng.vec_f32(-1.2, 1.2), c + rng.vec_f32(-1.2, 1.2)]);
        faces.push([3 * i, 3 * i + 1, 3 * i + 2]);
    }
    let base = vertices.len() as u32;
    vertices.extend([Vec3::ZERO, Vec3::X, 2.0 * Vec3::X]);
    faces.extend([[base, base, base + 1], [base, base + 1, base + 2]]);
    for kind in [Quality::Fast, Quality::Medium, Quality::High] {
        let accel = MeshAccel::new(&vertices, &faces, kind).unwrap();
        let eye = Vec3::new(0.5, 0.3, 20.0);
        let mut rays = Vec::new();
        // a 96-pixel image 0.5 wide at distance 1: eight neighbours span about 2 degrees
        for y in 0..96 {
            for x in 0..96 {
                let d = Vec3::new(((x as f32 + 0.5) / 48.0 - 1.0) * 0.25, ((y as f32 + 0.5) / 48.0 - 1.0) * 0.25, -1.0);
                let ray = match (x + 7 * y) % 41 {
                    0 => Ray::new(Vec3::splat(f32::NAN), d),
                    1 => Ray::new(eye, Vec3::ZERO),
                    2 => Ray::with_range(eye, d, -3.0, f32::INFINITY),
                    3 => Ray::with_range(eye, d, 2.0, 19.5),
                    4 => Ray::new(eye, -Vec3::Z),
                    _ => Ray::new(eye, d),
                };
                rays.push(ray);
            }
        }
        assert_batch_matches_single(&accel, &rays, "camera over a soup");
        let hits = rays.iter().filter(|r| accel.intersect(r).is_some()).count();
        assert!(hits > rays.len() / 4, "too few hits ({hits})");
        // x-dominant and z-dominant rays side by side in one octant, within a packet's cone
        let mixed: Vec<Ray> = (0..4000)
            .map(|i| {
                Ray::new(Vec3::new(-9.0, 0.3, 9.0), Vec3::new(1.0 + 0.02 * ((i * 37) % 11) as f32 - 0.1, 0.1, -1.0))
            })
            .collect();
        assert_batch_matches_single(&accel, &mixed, "axes mixed in an octant");
    }
}

/// A closed box of twelve large triangles around a dense sphere, with long slanted slivers between
/// them: the BVH at medium and high quality splits the large triangles' references (checked), and
/// still agrees with brute force on random rays, never lets a ray through the box's shared edges
/// and vertices, traces packets as single rays, and answers nearest points and the box queries
/// (through its tree without splits) exactly.
#[test]
fn spatial_splits_cut_large_triangles_and_every_query_still_agrees() {
    let (mut vertices, mut faces) = sphere_mesh(3, Vec3::ZERO, 1.0);
    let corner = |i: u32| {
        Vec3::new(
            if i & 1 != 0 { 3.0 } else { -3.0 },
            if i & 2 != 0 { 3.0 } else { -3.0 },
            if i & 4 != 0 { 3.0 } else { -3.0 },
        )
    };
    let base = vertices.len() as u32;
    vertices.extend((0..8).map(corner));
    // two triangles a face, outward
    for [a, b, c, d] in [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]] {
        faces.extend([[base + a, base + b, base + c], [base + a, base + c, base + d]]);
    }
    let box_faces = faces.len() - 12..faces.len();
    // two large slanted triangles across the inside (the largest of all: tested first by any-hit
    // queries, whose boxes a ray can enter well before it would reach the triangle)
    let k = vertices.len() as u32;
    vertices.extend([
        Vec3::new(-2.9, -2.9, -2.9),
        Vec3::new(2.9, -2.9, 2.9),
        Vec3::new(-2.9, 2.9, 2.9),
        Vec3::new(2.9, 2.9, -2.9),
    ]);
    faces.extend([[k, k + 1, k + 2], [k + 3, k + 2, k + 1]]);
    let mut rng = Rng(41);
    for _ in 0..12 {
        let (p, q) = (rng.vec_f32(-2.8, 2.8), rng.vec_f32(-2.8, 2.8));
        let k = vertices.len() as u32;
        vertices.extend([p, q, p + rng.vec_f32(-0.05, 0.05)]);
        faces.push([k, k + 1, k + 2]);
    }
    let triangles: Vec<Triangle> = faces
        .iter()
        .map(|f| Triangle::new(vertices[f[0] as usize], vertices[f[1] as usize], vertices[f[2] as usize]))
        .collect();
    let bounds: Vec<_> = triangles.iter().map(Triangle::bounds).collect();
    for quality in [Quality::Medium, Quality::High] {
        let accel = MeshAccel::new(&vertices, &faces, quality).unwrap();
        let isotrace_accel::AnyStructure::Bvh(wide) = accel.structure() else { panic!("not the wide BVH") };
        assert!(wide.is_split() && wide.reference_count() > faces.len(), "{quality:?}: no reference was split");
        assert_eq!(wide.primitive_count(), faces.len());
        accel.structure().validate(&bounds).unwrap();
        // the box's faces hold most of the area: any-hit queries test them first
        assert!((1..=16).contains(&accel.occluder_count()), "{} occluders", accel.occluder_count());
        // random rays from inside and outside the box
        let mut rays: Vec<Ray> = (0..3000).map(|_| Ray::new(rng.vec_f32(-5.0, 5.0), rng.vec_f32(-1.0, 1.0))).collect();
        rays.extend(
            (0..300).map(|_| {
                Ray::with_range(rng.vec_f32(-2.9, 2.9), rng.vec_f32(-1.0, 1.0), 0.1, 1.0 + 3.0 * rng.unit_f32())
            }),
        );
        for ray in &rays {
            assert_agrees(&accel, &vertices, &faces, ray);
        }
        assert_batch_matches_single(&accel, &rays, "random rays");
        // the box's shared edges and vertices, from points between the sphere and the box
        let mut targets: Vec<Vec3> = (0..8).map(corner).collect();
        for f in &faces[box_faces.clone()] {
            for k in 0..3 {
                let (a, b) = (vertices[f[k] as usize], vertices[f[(k + 1) % 3] as usize]);
                targets.extend([(a + b) / 2.0, a + 0.3 * (b - a), a + 0.71 * (b - a)]);
            }
        }
        for origin in [Vec3::new(2.0, 0.1, -1.7), Vec3::new(-1.5, 2.2, 1.9), Vec3::new(0.2, -2.5, 0.3)] {
            let aimed: Vec<Ray> = targets.iter().map(|&t| Ray::new(origin, t - origin)).collect();
            for ray in &aimed {
                assert!(accel.intersect(ray).is_some(), "{quality:?}: {ray:?} passed through the box");
                assert_agrees(&accel, &vertices, &faces, ray);
            }
            assert_batch_matches_single(&accel, &aimed, "aimed at the box's edges");
        }
        // nearest points, pairs and culling against brute force
        for _ in 0..200 {
            let p = rng.vec_f32(-5.0, 5.0).as_dvec3();
            let want = triangles.iter().map(|t| (t.closest_point(p).0 - p).length()).fold(f64::INFINITY, f64::min);
            assert_eq!(accel.nearest(p).unwrap().distance, want, "{quality:?} at {p}");
        }
        let mut pairs = Vec::new();
        for a in 0..bounds.len() {
            for b in a + 1..bounds.len() {
                if bounds[a].overlaps(&bounds[b]) {
                    pairs.push((a as u32, b as u32));
                }
            }
        }
        assert_eq!(accel.overlapping_pairs(), pairs, "{quality:?}");
        // between two meshes, the split one on either side: every overlapping pair, a == b included
        let plain = MeshAccel::new(&vertices, &faces, Quality::Fast).unwrap();
        let mut with: Vec<(u32, u32)> =
            pairs.iter().flat_map(|&(a, b)| [(a, b), (b, a)]).chain((0..bounds.len() as u32).map(|a| (a, a))).collect();
        with.sort_unstable();
        assert_eq!(accel.overlapping_pairs_with(&plain), with, "{quality:?}");
        assert_eq!(plain.overlapping_pairs_with(&accel), with, "{quality:?}");
        for _ in 0..20 {
            let eye = rng.vec_f32(-9.0, 9.0).as_dvec3();
            let Some(frustum) =
                Frustum::perspective(eye, -eye, Point3::Y, 0.6, 1.3, 0.1, 4.0 + 10.0 * f64::from(rng.unit_f32()))
            else {
                continue;
            };
            let hull = frustum.bounding_box();
            let want: Vec<u32> = (0..bounds.len() as u32)
                .filter(|&i| isotrace_accel::may_be_visible(&frustum, hull.as_ref(), &bounds[i as usize]))
                .collect();
            assert_eq!(accel.cull(&frustum), want, "{quality:?}");
        }
    }
}
