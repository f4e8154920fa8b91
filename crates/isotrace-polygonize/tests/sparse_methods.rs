//! The octree and continuation against dense marching cubes on the same grid: the same mesh.

mod common;

use common::{assert_closed_outward, assert_same_mesh};
use isotrace_field::{Blobby, Field, Kernel};
use isotrace_geom::Point3;
use isotrace_polygonize::{Continuation, GridSpec, MeshOptions, Octree, marching_cubes};

#[test]
fn smoke() {
    let mut blobs = Blobby::new(0.5);
    blobs.add_ball(Point3::new(-0.4, 0.1, 0.0), 1.0, 1.0, Kernel::SoftObject);
    blobs.add_ball(Point3::new(0.5, 0.0, 0.2), 0.8, 1.0, Kernel::Metaball);
    blobs.add_ball(Point3::new(2.5, 0.0, 0.2), 0.8, 1.0, Kernel::Metaball);
    let field = Field::from(blobs);
    let grid = GridSpec::cubic(field.bounding_box().expanded(0.1), 40);
    let dense = marching_cubes(&field, &grid, &MeshOptions::default(), None).unwrap();
    assert_closed_outward(&dense, "dense");
    let mut o = Octree::new();
    let oct = o.polygonize(&field, &grid, &MeshOptions::default()).unwrap();
    println!("{:?} dense samples {}", o.stats(), grid.sample_count());
    assert_same_mesh(&oct, &dense, "octree");
    let mut c = Continuation::new();
    let con = c.polygonize(&field, &grid, &MeshOptions::default()).unwrap();
    println!("{:?}", c.stats());
    assert_same_mesh(&con, &dense, "continuation");
}
