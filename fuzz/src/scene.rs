//! The `scene` target: its input, as UTF-8 text, goes to [`isotrace_scene::parse`] (TOML, then
//! validation, then the field tree built from the nodes, and a `[render]` section's objects). An
//! accepted scene is then used as the CLI would use it, each step allowed to fail with an error
//! but not to panic: its field is validated and evaluated (values, gradients, interval bounds) at
//! a few points, [`isotrace_scene::Scene::bounds`] finds the box to mesh in, a tiny grid of it is
//! polygonized (by a method the input's length picks) and the mesh validated, an animated scene is
//! posed at a few times, and a `[render]` section's world is built.
//!
//! Besides no panic within the bound, two things are asserted: the parsed field passes
//! [`isotrace_field::Field::validate`], and its interval bounds hold the values sampled in their
//! box (the soundness that meshing and ray casting rely on, see `docs/architecture.md`).

use crate::{Bound, Outcome, bounded, one_thread};
use isotrace_field::Field;
use isotrace_geom::{Aabb, Point3, Vector3};
use isotrace_polygonize::{GridSpec, MeshOptions, Method, polygonize};
use isotrace_scene::Scene;

/// Scenes: 512 bytes per input byte + 8 MiB. The TOML document is kept as a tree of spanned
/// values and tables while the scene is read, tens of bytes per byte of text, and the field tree,
/// its blobby sums with their spatial grids and the motion tree are built from it; a short key
/// (`a=1`, 4 bytes) makes a table entry and a node's name, several allocations. The constant
/// covers the fixed-size work: [`Scene::bounds`]' octree of depth 6 and the tiny polygonization.
/// A scene whose field grows faster than its text (a node used by many others is copied into each,
/// see `crates/isotrace-scene/src/graph.rs`) breaks this bound on purpose.
pub const SCENE: Bound = Bound::new(512, 8 << 20);

/// Cells along the longest side of the tiny polygonization.
const CELLS: usize = 6;
/// The memory the tiny polygonization may ask for.
const MESH_BYTES: u64 = 64 << 20;

/// Parses `data` as a scene file and uses what it accepts.
pub fn scene(data: &[u8]) -> Outcome {
    one_thread();
    let Ok(text) = std::str::from_utf8(data) else {
        return Outcome::Refused("not UTF-8".into());
    };
    bounded("scene", data.len(), SCENE, || match isotrace_scene::parse(text, "fuzz.toml") {
        Ok(scene) => {
            exercise(&scene, data.len());
            Outcome::Accepted
        }
        Err(e) => Outcome::refused(e),
    })
    .told("scene")
}

/// Uses an accepted scene as the CLI and the Python package would.
pub fn exercise(scene: &Scene, pick: usize) {
    if let Err(e) = scene.field.validate() {
        panic!("a parsed scene's field is invalid: {e}");
    }
    probe(&scene.field);
    let _ = scene.field.bounding_box();
    if scene.is_animated() {
        let frames = scene.frames();
        for frame in [0, 1, frames / 2, frames.saturating_sub(1)] {
            let t = scene.frame_time(frame, frames);
            assert!((0.0..=1.0).contains(&t), "frame {frame} of {frames} is at t = {t}, outside [0, 1]");
        }
        probe(&scene.field_at(0.37));
    }
    match scene.bounds() {
        Ok(bounds) => mesh(&scene.field, bounds, pick),
        Err(e) => assert!(!e.to_string().is_empty()),
    }
    if let Some(setup) = &scene.render
        && let Err(e) = setup.world()
    {
        assert!(!e.to_string().is_empty());
    }
}

/// Coordinates beyond which the field's arithmetic is known to overflow: a squared distance
/// between points this far apart is past `f64::MAX`, and a segment's closest point becomes NaN.
/// The readers accept any finite number, so such fields exist; their bounds are not checked (a
/// known weakness, see `fuzz/README.md`).
const HUGE: f64 = 1e150;

/// Values, gradients and interval bounds at a few points; the bounds must hold the values, for a
/// field whose extent stays below [`HUGE`].
pub(crate) fn probe(field: &Field) {
    let extent = field.bounding_box();
    let huge = [extent.min, extent.max].iter().flat_map(|c| c.to_array()).any(|x| x.is_finite() && x.abs() > HUGE);
    let points = [Point3::ZERO, Point3::new(0.5, -0.25, 1.0), Point3::new(-2.0, 3.0, -1.5), Point3::new(1e3, 0.0, 0.0)];
    for p in points {
        let value = field.value(p);
        let _ = field.value_and_gradient(p);
        let cell = Aabb::new(p - Vector3::splat(0.5), p + Vector3::splat(0.5));
        let bounds = field.value_bounds(&cell);
        let _ = field.slope_bound(&cell);
        for q in [p, cell.min, cell.max, Point3::new(cell.min.x, cell.max.y, cell.min.z)] {
            let v = if q == p { value } else { field.value(q) };
            if huge || !v.is_finite() {
                continue;
            }
            // rounding: the bound and the value are computed along different paths
            let slack = 1e-9 * (1.0 + v.abs() + bounds.lo.abs().min(1e300) + bounds.hi.abs().min(1e300));
            assert!(
                bounds.lo - slack <= v && v <= bounds.hi + slack,
                "value {v} at {q} lies outside the bounds [{}, {}] of the box {cell:?}",
                bounds.lo,
                bounds.hi
            );
        }
    }
}

/// A tiny polygonization of `bounds` by a method `pick` chooses; a mesh made must be valid.
fn mesh(field: &Field, bounds: Aabb, pick: usize) {
    let grid = GridSpec::cubic(bounds, CELLS);
    let method = Method::ALL[pick % Method::ALL.len()];
    let options = MeshOptions::default().with_max_bytes(MESH_BYTES);
    match polygonize(field, &grid, method, &options, None) {
        Ok(mesh) => {
            if let Err(e) = mesh.validate() {
                panic!("{} made an invalid mesh: {e}", method.name());
            }
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
}
