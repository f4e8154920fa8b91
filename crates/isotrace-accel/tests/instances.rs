//! The scene-graph hierarchy against brute force on the flattened scene: every instance's triangles
//! moved to world space and tested one by one with the same watertight test.

mod testbase;

use glam::{Affine3A, Quat, Vec3};
use isotrace_accel::{Group, MeshAccel, Ray, StructureKind, Traceable};
use isotrace_geom::{ShearedRay, Triangle};
use std::sync::Arc;
use testbase::Rng;

/// A random scale, rotation and translation.
fn random_transform(rng: &mut Rng) -> Affine3A {
    let axis = rng.vec_f32(-1.0, 1.0).normalize_or(Vec3::Z);
    let scale = Vec3::new(0.5 + rng.unit_f32(), 0.5 + rng.unit_f32(), 0.5 + rng.unit_f32());
    Affine3A::from_scale_rotation_translation(
        scale,
        Quat::from_axis_angle(axis, 6.0 * rng.unit_f32()),
        rng.vec_f32(-12.0, 12.0),
    )
}

/// A soup of `n` triangles near the origin.
fn soup(rng: &mut Rng, n: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut v = Vec::new();
    let mut f = Vec::new();
    for i in 0..n {
        let c = rng.vec_f32(-2.0, 2.0);
        v.extend([c + rng.vec_f32(-0.7, 0.7), c + rng.vec_f32(-0.7, 0.7), c + rng.vec_f32(-0.7, 0.7)]);
        f.push([3 * i, 3 * i + 1, 3 * i + 2]);
    }
    (v, f)
}

/// The nearest world-space hit over the flattened triangles: (t, instance path, triangle).
fn brute_force(world: &[(Triangle, Vec<u32>, u32)], ray: &Ray) -> Option<(f32, Vec<u32>, u32)> {
    let sheared = ShearedRay::new(ray);
    let mut best: Option<(f32, Vec<u32>, u32)> = None;
    for (tri, path, prim) in world {
        if let Some(h) = tri.intersect(&sheared)
            && best.as_ref().is_none_or(|b| h.t < b.0)
        {
            best = Some((h.t, path.clone(), *prim));
        }
    }
    best
}

#[test]
fn two_levels_of_instances_agree_with_the_flattened_scene() {
    let mut rng = Rng(5);
    let meshes: Vec<(Vec<Vec3>, Vec<[u32; 3]>)> = (0..3).map(|k| soup(&mut rng, 40 + 30 * k)).collect();
    let accels: Vec<Arc<MeshAccel>> =
        meshes.iter().map(|(v, f)| Arc::new(MeshAccel::new(v, f, StructureKind::default()).unwrap())).collect();
    // level 1: groups of 4 instances of random meshes; level 2: 5 instances of those groups
    let mut world = Vec::new();
    let mut groups = Vec::new();
    let mut inner_transforms = Vec::new();
    for _ in 0..2 {
        let members: Vec<(usize, Affine3A)> =
            (0..4).map(|_| ((rng.unit_f32() * 3.0) as usize % 3, random_transform(&mut rng))).collect();
        groups.push(Arc::new(Group::new(members.iter().map(|&(m, t)| (accels[m].clone(), t)).collect()).unwrap()));
        inner_transforms.push(members);
    }
    let top: Vec<(usize, Affine3A)> =
        (0..5).map(|_| ((rng.unit_f32() * 2.0) as usize % 2, random_transform(&mut rng))).collect();
    let scene = Group::new(top.iter().map(|&(g, t)| (groups[g].clone(), t)).collect()).unwrap();
    for (i, &(g, outer)) in top.iter().enumerate() {
        for (j, &(m, inner)) in inner_transforms[g].iter().enumerate() {
            let to_world = outer * inner;
            let (v, f) = &meshes[m];
            for (p, face) in f.iter().enumerate() {
                let [a, b, c] = face.map(|k| to_world.transform_point3(v[k as usize]));
                world.push((Triangle::new(a, b, c), vec![i as u32, j as u32], p as u32));
            }
        }
    }
    let mut hits = 0;
    for k in 0..3000 {
        let ray = if k % 2 == 0 {
            Ray::new(rng.vec_f32(-20.0, 20.0), rng.vec_f32(-1.0, 1.0))
        } else {
            // aimed at a random triangle's centroid: mostly hits
            let (tri, _, _) = &world[(rng.unit_f32() * world.len() as f32) as usize % world.len()];
            let o = rng.vec_f32(-20.0, 20.0);
            Ray::new(o, (tri.a + tri.b + tri.c) / 3.0 - o)
        };
        let got = scene.intersect(&ray);
        let want = brute_force(&world, &ray);
        match (&got, &want) {
            (None, None) => {}
            (Some((t, hit)), Some((wt, path, prim))) => {
                hits += 1;
                // transforming the ray instead of the triangles rounds differently: t agrees to
                // f32 precision of the scene's size, and the hit is the same triangle unless two
                // hits are that close
                assert!((t - wt).abs() <= 1e-4 * wt.abs().max(1.0), "ray {k}: {t} vs {wt}");
                let same = (hit.instance, hit.inner.instance, hit.inner.inner.primitive) == (path[0], path[1], *prim);
                if !same {
                    let close = world
                        .iter()
                        .filter(|(_, p, q)| {
                            (p[0], p[1], *q) == (hit.instance, hit.inner.instance, hit.inner.inner.primitive)
                        })
                        .any(|(tri, _, _)| {
                            tri.intersect(&ShearedRay::new(&ray))
                                .is_some_and(|h| (h.t - wt).abs() <= 1e-4 * wt.abs().max(1.0))
                        });
                    assert!(close, "ray {k}: hit {hit:?} at {t}, brute force {path:?}/{prim} at {wt}");
                }
                assert!(scene.occluded(&ray));
                // short of the hit, occlusion only where brute force also finds something
                let short = Ray::with_range(ray.origin, ray.direction, 0.0, wt * 0.999 - 1e-4);
                assert!(
                    !scene.occluded(&short) || brute_force(&world, &Ray { tmax: wt * 0.999, ..short }).is_some(),
                    "ray {k}"
                );
            }
            _ => panic!("ray {k} {ray:?}: structure {got:?}, brute force {want:?}"),
        }
    }
    assert!(hits > 1000, "{hits} hits: not a real test");
    // batches equal singles
    let rays: Vec<Ray> = (0..500).map(|_| Ray::new(rng.vec_f32(-20.0, 20.0), rng.vec_f32(-1.0, 1.0))).collect();
    let mut out = vec![None; rays.len()];
    scene.intersect_many(&rays, &mut out);
    for (r, o) in rays.iter().zip(&out) {
        assert_eq!(*o, scene.intersect(r));
    }
}

#[test]
fn moving_an_instance_and_refitting_moves_its_hits() {
    let mut rng = Rng(9);
    let (v, f) = soup(&mut rng, 50);
    let mesh = Arc::new(MeshAccel::new(&v, &f, StructureKind::default()).unwrap());
    let mut group = Group::new(vec![
        (mesh.clone(), Affine3A::IDENTITY),
        (mesh, Affine3A::from_translation(Vec3::new(30.0, 0.0, 0.0))),
    ])
    .unwrap();
    let ray = Ray::new(Vec3::new(0.0, 0.0, 50.0), -Vec3::Z);
    let before = group.intersect(&ray).map(|(t, h)| (t, h.instance));
    assert_eq!(before.map(|b| b.1), Some(0));
    group.set_transform(0, Affine3A::from_translation(Vec3::new(-30.0, 0.0, 0.0))).unwrap();
    group.set_transform(1, Affine3A::IDENTITY).unwrap();
    group.refit().unwrap();
    let after = group.intersect(&ray).map(|(t, h)| (t, h.instance));
    assert_eq!(after.map(|a| a.1), Some(1));
    assert_eq!(before.map(|b| b.0), after.map(|a| a.0));
    assert!(group.world_bounds()[0].max.x < -20.0);
}
