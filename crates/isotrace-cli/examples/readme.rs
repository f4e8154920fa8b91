//! The README's Rust quick start, as it stands there (a test checks they agree): `cargo clippy
//! --all-targets` compiles it, so the README cannot drift from the API; `cargo run -p isotrace-cli
//! --example readme` runs it.
use isotrace_accel::{MeshAccel, Ray, StructureKind};
use isotrace_field::{Blobby, Field, Kernel};
use isotrace_geom::{Point3, Vec3f};
use isotrace_polygonize::{GridSpec, MeshOptions, Method, polygonize};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut blobs = Blobby::new(0.5); // threshold τ: the solid is F ≥ 0.5
    blobs.add_ball(Point3::new(-0.3, 0.0, 0.0), 1.0, 1.0, Kernel::SoftObject);
    blobs.add_ball(Point3::new(0.3, 0.0, 0.0), 1.0, 1.0, Kernel::SoftObject);
    let grid = GridSpec::cubic(blobs.support_bounds().expanded(0.1), 64);
    let mesh = polygonize(&Field::from(blobs), &grid, Method::Octree, &MeshOptions::default(), None)?;
    assert!(mesh.is_watertight() && mesh.volume() > 0.0);
    mesh.save("blobs.ply")?;

    let accel = MeshAccel::new(&mesh.positions, &mesh.triangles, StructureKind::default())?;
    let hit = accel.intersect(&Ray::new(Vec3f::new(0.0, 0.0, 5.0), Vec3f::NEG_Z)).expect("the ray hits the blobs");
    println!("hit triangle {} at t = {}", hit.primitive, hit.t);
    Ok(())
}
