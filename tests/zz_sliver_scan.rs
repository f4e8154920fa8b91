mod common;
use isotrace_field::{Blobby, Field, Kernel, Primitive};
use isotrace_geom::{Point3, Vec3f};
use isotrace_polygonize::{GridSpec, MeshOptions, Method, polygonize};

#[test]
fn scan() {
    let kernels = [Kernel::Blinn { blobbiness: 2.0 }, Kernel::Metaball, Kernel::SoftObject, Kernel::Murakami, Kernel::Cubic];
    let mut worst = (1.0, String::new());
    for (ki, k) in kernels.iter().enumerate() {
        for len in [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, -0.1, -0.3, -0.5, -0.8] {
            for axis in 0..3 {
                let mut d = [0.0; 3];
                d[axis] = len;
                let a = Point3::ZERO;
                let mut blobs = Blobby::new(0.6275);
                blobs.push(Primitive::segment(a, a + Point3::from_array(d), 0.4, 0.6330, *k));
                let support = blobs.support_bounds();
                if support.is_empty() { continue; }
                let grid = GridSpec::cubic(support.expanded(support.size().max_element() / 24.0), 24);
                let field = Field::from(blobs);
                for &m in Method::ALL {
                    let mesh = polygonize(&field, &grid, m, &MeshOptions::default(), None).unwrap();
                    if mesh.is_empty() { continue; }
                    let (agree, _) = common::orientation_agreement(&mesh, &field);
                    let (lo, hi) = mesh.positions.iter().fold((Vec3f::INFINITY, Vec3f::NEG_INFINITY), |(a, b), &p| (a.min(p), b.max(p)));
                    let resolved = (hi - lo).min_element() as f64 >= 4.0 * grid.cell_size().max_element();
                    if resolved && agree < worst.0 {
                        worst = (agree, format!("kernel {ki} d {d:?} {m:?} agree {agree} tris {}", mesh.triangle_count()));
                        println!("{}", worst.1);
                    }
                }
            }
        }
    }
    println!("worst {worst:?}");
}
