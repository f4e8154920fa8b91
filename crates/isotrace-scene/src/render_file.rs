//! The `[render]` section of a scene file: a camera and objects for `isotrace render`, beside the
//! scene's field nodes. Every error names the file, line and column of the value at fault.
//!
//! ```toml
//! [render]
//! camera = { eye = [0, 2, 8], target = [0, 0, 0], up = [0, 1, 0], fov = 40 }  # fov: the smaller side
//!
//! [[render.objects]]
//! shape = "field"            # the field of the root node (or `node = "NAME"`), cast directly
//! material = { type = "diffuse", reflectance = [0.8, 0.3, 0.2] }
//!
//! [[render.objects]]
//! shape = "rectangle"        # [-1, 1]² of z = 0, normal +z, under scale, rotate, translate
//! scale = [6, 6, 1]
//! rotate = [-90, 0, 0]
//! translate = [0, -1.3, 0]
//!
//! [[render.objects]]
//! shape = "rectangle"        # a light: emission is the radiance from its front
//! to_world = [[1, 0, 0, 0], [0, 0, -1, 5], [0, 1, 0, 1]]   # or a row-major 3 × 4 matrix
//! emission = [12, 12, 12]
//! ```
//!
//! Shapes: `rectangle`, `cube` (`[-1, 1]³`), `sphere` (`center`, `radius`), `field`, `mesh`
//! (`file`: .ply, .obj, .stl or .glb, relative to the scene file, under the transform). Materials:
//! `diffuse` (`reflectance`, default 0.8 grey), `mirror` (`reflectance`, default 1), `conductor`
//! (rough metal: `reflectance`, default 0.9, and `roughness`, the GGX α in (0, 1], default 0.2),
//! `dielectric` (`ior`, default 1.5). Transforms apply scale (a number or per axis), then `rotate` (degrees
//! about x, then y, then z), then `translate`, as for nodes.

use crate::SceneError;
use crate::error::Source;
use crate::graph::resolve;
use crate::nodes::NodeDef;
use crate::reader::{Named, TableReader, Value, array, number, table, vec3};
use glam::{Affine3A, EulerRot, Mat3, Quat, Vec3};
use isotrace_render::{Camera, Cuboid, FovAxis, Implicit, Material, Object, Rectangle, Shape, Sphere};
use std::sync::Arc;

/// The camera and objects of a scene's `[render]` section.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSetup {
    /// The camera.
    pub camera: Camera,
    /// The objects, in file order.
    pub objects: Vec<Object>,
}

impl RenderSetup {
    /// The world to render: these objects seen by this camera.
    pub fn world(&self) -> Result<isotrace_render::World, isotrace_render::RenderError> {
        isotrace_render::World::new(self.objects.clone(), self.camera)
    }
}

const OBJECT_KEYS: [&str; 11] =
    ["shape", "material", "emission", "translate", "rotate", "scale", "to_world", "center", "radius", "node", "file"];

/// Parses `[render]` (the reader of its table); `nodes` are the scene's nodes, for field objects.
pub(crate) fn parse_render(
    src: &Source<'_>,
    r: &TableReader<'_, '_>,
    nodes: &[NodeDef<'_>],
) -> Result<RenderSetup, SceneError> {
    let camera = r.required("camera", |v| camera(src, v))?;
    let Some(items) = r.optional_array("objects")? else {
        return Err(r.error("[render] has no objects; add [[render.objects]] tables with a shape"));
    };
    if items.is_empty() {
        return Err(r.error("[render] has no objects; add [[render.objects]] tables with a shape"));
    }
    let objects = items.iter().enumerate().map(|(k, item)| object(src, k, item, nodes)).collect::<Result<_, _>>()?;
    Ok(RenderSetup { camera, objects })
}

fn camera(src: &Source<'_>, value: &Value<'_>) -> Result<Camera, SceneError> {
    let c = TableReader::new(
        src,
        table(src, "camera", value)?,
        value.span(),
        "the camera",
        &["eye", "target", "up", "fov"],
    )?;
    let (eye, target) = (c.required_vec3("eye")?.as_vec3(), c.required_vec3("target")?.as_vec3());
    let up = c.get("up").map(|v| vec3(src, "up", v)).transpose()?.map_or(Vec3::Y, |u| u.as_vec3());
    let fov = c.optional_f64("fov")?.unwrap_or(40.0) as f32;
    Camera::look_at(eye, target, up, fov, FovAxis::Smaller).map_err(|e| c.error(e.to_string()))
}

fn color(src: &Source<'_>, key: &str, value: &Value<'_>, upper: Option<f32>) -> Result<Vec3, SceneError> {
    let c = vec3(src, key, value)?.as_vec3();
    let fine = c.is_finite() && c.min_element() >= 0.0 && upper.is_none_or(|u| c.max_element() <= u);
    if !fine {
        let range = if upper.is_some() { "in [0, 1]" } else { "finite and >= 0" };
        return Err(src.error(value.span(), format!("{key} must be {range} in each channel, got {c}")));
    }
    Ok(c)
}

fn material(src: &Source<'_>, value: &Value<'_>) -> Result<Material, SceneError> {
    let m = TableReader::new(
        src,
        table(src, "material", value)?,
        value.span(),
        "the material",
        &["type", "reflectance", "ior", "roughness"],
    )?;
    let (kind, span) = m.required_str("type")?;
    let reflectance = |default: f32| -> Result<Vec3, SceneError> {
        m.get("reflectance")
            .map(|v| color(src, "reflectance", v, Some(1.0)))
            .transpose()
            .map(|c| c.unwrap_or(Vec3::splat(default)))
    };
    let refuse = |key: &str| -> Result<(), SceneError> {
        match m.get(key) {
            Some(v) => Err(src.error(v.span(), format!("a {kind} material has no {key}"))),
            None => Ok(()),
        }
    };
    match kind {
        "diffuse" => {
            refuse("ior")?;
            refuse("roughness")?;
            Ok(Material::Diffuse { reflectance: reflectance(0.8)? })
        }
        "mirror" => {
            refuse("ior")?;
            refuse("roughness")?;
            Ok(Material::Mirror { reflectance: reflectance(1.0)? })
        }
        "conductor" => {
            refuse("ior")?;
            let alpha = m.optional_f64("roughness")?.unwrap_or(0.2);
            if !(alpha > 0.0 && alpha <= 1.0) {
                return Err(m.error_at("roughness", format!("roughness (GGX α) must be in (0, 1], got {alpha}")));
            }
            Ok(Material::RoughConductor { reflectance: reflectance(0.9)?, alpha: alpha as f32 })
        }
        "dielectric" => {
            refuse("reflectance")?;
            refuse("roughness")?;
            let ior = m.optional_f64("ior")?.unwrap_or(1.5);
            if !(ior > 0.0 && ior.is_finite()) {
                return Err(m.error_at("ior", format!("ior must be a positive number, got {ior}")));
            }
            Ok(Material::Dielectric { ior: ior as f32 })
        }
        other => Err(src.error(
            span,
            format!(
                "unknown material type \"{other}\"{}; expected one of: diffuse, mirror, conductor, dielectric",
                crate::reader::did_you_mean(other, ["diffuse", "mirror", "conductor", "dielectric"])
            ),
        )),
    }
}

/// `to_world` (a row-major 3 × 4 matrix) or scale, rotate and translate.
fn placement(src: &Source<'_>, o: &TableReader<'_, '_>) -> Result<Affine3A, SceneError> {
    if let Some(v) = o.get("to_world") {
        for key in ["translate", "rotate", "scale"] {
            if o.get(key).is_some() {
                return Err(
                    o.error_at(key, format!("give either to_world or {key} (and the other transform keys), not both"))
                );
            }
        }
        let rows = array(src, "to_world", v)?;
        let hint = "to_world must be a row-major 3 × 4 matrix [[a, b, c, x], [d, e, f, y], [g, h, i, z]]";
        if rows.len() != 3 {
            return Err(src.error(v.span(), format!("{hint}, got {} rows", rows.len())));
        }
        let mut m = [[0f32; 4]; 3];
        for (r, row) in rows.iter().enumerate() {
            let cells = array(src, "a row of to_world", row)?;
            if cells.len() != 4 {
                return Err(src.error(row.span(), format!("{hint}, got a row of {}", cells.len())));
            }
            for (c, cell) in cells.iter().enumerate() {
                m[r][c] = number(src, "an element of to_world", cell)? as f32;
            }
        }
        return Ok(isotrace_render::affine_from_rows(m));
    }
    let translate =
        o.get("translate").map(|v| vec3(src, "translate", v)).transpose()?.map_or(Vec3::ZERO, |t| t.as_vec3());
    let rotate = o.get("rotate").map(|v| vec3(src, "rotate", v)).transpose()?.map_or(Vec3::ZERO, |r| r.as_vec3());
    let scale = match o.get("scale") {
        None => Vec3::ONE,
        Some(v) if matches!(v.get_ref(), toml::de::DeValue::Array(_)) => vec3(src, "scale", v)?.as_vec3(),
        Some(v) => Vec3::splat(number(src, "scale", v)? as f32),
    };
    let radians = rotate * (std::f32::consts::PI / 180.0);
    // R = R_z · R_y · R_x, as for nodes
    let rotation = Quat::from_euler(EulerRot::ZYX, radians.z, radians.y, radians.x);
    Ok(Affine3A::from_mat3_translation(Mat3::from_quat(rotation) * Mat3::from_diagonal(scale), translate))
}

fn object(src: &Source<'_>, k: usize, item: &Value<'_>, nodes: &[NodeDef<'_>]) -> Result<Object, SceneError> {
    let what = format!("render object {}", k + 1);
    let o = TableReader::new(src, table(src, "each render object", item)?, item.span(), what.clone(), &OBJECT_KEYS)?;
    let (kind, kind_span) = o.required_str("shape")?;
    let allowed: &[&str] = match kind {
        "rectangle" | "cube" => &["to_world", "translate", "rotate", "scale"],
        "sphere" => &["center", "radius"],
        "field" => &["node"],
        "mesh" => &["file", "to_world", "translate", "rotate", "scale"],
        other => {
            return Err(src.error(
                kind_span,
                format!(
                    "unknown shape \"{other}\"{} in {what}; expected one of: rectangle, cube, sphere, field, mesh",
                    crate::reader::did_you_mean(other, ["rectangle", "cube", "sphere", "field", "mesh"])
                ),
            ));
        }
    };
    for key in ["to_world", "translate", "rotate", "scale", "center", "radius", "node", "file"] {
        if !allowed.contains(&key) && o.get(key).is_some() {
            return Err(o.error_at(key, format!("a {kind} has no {key} (it takes: {})", allowed.join(", "))));
        }
    }
    let shape_error = |e: isotrace_render::RenderError| src.error(item.span(), format!("{what}: {e}"));
    let shape = match kind {
        "rectangle" => Shape::Rectangle(Rectangle::new(placement(src, &o)?).map_err(shape_error)?),
        "cube" => Shape::Cuboid(Cuboid::new(placement(src, &o)?).map_err(shape_error)?),
        "sphere" => {
            let center = o.required_vec3("center")?.as_vec3();
            let radius = o.required_f64("radius")? as f32;
            Shape::Sphere(Sphere::new(center, radius).map_err(|e| o.error_at("radius", format!("{what}: {e}")))?)
        }
        "mesh" => {
            let (name, span) = o.required_str("file")?;
            // relative to the scene file's folder (to the working folder for text not from a file)
            let base =
                std::path::Path::new(src.file).parent().filter(|p| src.file != "<string>" && !p.as_os_str().is_empty());
            let path = base.map_or_else(|| std::path::PathBuf::from(name), |b| b.join(name));
            let mesh = isotrace_mesh::Mesh::load(&path).map_err(|e| src.error(span.clone(), format!("{what}: {e}")))?;
            let to_world = placement(src, &o)?;
            let vertices: Vec<Vec3> = mesh.positions.iter().map(|&p| to_world.transform_point3(p)).collect();
            let triangles = isotrace_render::TriangleMesh::new(&vertices, &mesh.triangles)
                .map_err(|e| src.error(span, format!("{what} ({}): {e}", path.display())))?;
            Shape::Mesh(Arc::new(triangles))
        }
        _ => {
            let node: Option<Named<'_>> = o.optional_str("node")?;
            let (field, _) = resolve(src, nodes, node)?;
            Shape::Implicit(Arc::new(Implicit::new(field).map_err(shape_error)?))
        }
    };
    let material = o
        .get("material")
        .map(|v| material(src, v))
        .transpose()?
        .unwrap_or(Material::Diffuse { reflectance: Vec3::splat(0.8) });
    let emission = o.get("emission").map(|v| color(src, "emission", v, None)).transpose()?;
    if emission.is_some() && shape.area().is_none() {
        return Err(o.error_at(
            "emission",
            format!("{what}: an implicit surface cannot be an area light (it cannot be sampled by area)"),
        ));
    }
    Ok(Object { shape, material, emission })
}

#[cfg(test)]
mod tests {
    use crate::parse;
    use glam::Vec3;
    use isotrace_render::{Material, Shape};

    const BASE: &str =
        "[nodes.ball]\ntype = \"sphere\"\nradius = 1\n\n[render]\ncamera = { eye = [0, 0, 5], target = [0, 0, 0] }\n";

    fn with(objects: &str) -> String {
        format!("{BASE}{objects}")
    }

    fn error(text: &str) -> String {
        parse(text, "s.toml").unwrap_err().to_string()
    }

    #[test]
    fn objects_materials_and_transforms_are_read() {
        let scene = parse(
            &with(
                "[[render.objects]]\nshape = \"field\"\nmaterial = { type = \"mirror\", reflectance = [0.9, 0.9, 0.9] }\n\
                 [[render.objects]]\nshape = \"rectangle\"\nscale = [2, 3, 1]\nrotate = [90, 0, 0]\ntranslate = [0, 1, 0]\nemission = [5, 5, 5]\n\
                 [[render.objects]]\nshape = \"cube\"\nto_world = [[0.5, 0, 0, 1], [0, 0.5, 0, 0], [0, 0, 0.5, 0]]\nmaterial = { type = \"dielectric\", ior = 1.33 }\n\
                 [[render.objects]]\nshape = \"sphere\"\ncenter = [1, 2, 3]\nradius = 0.5\n\
                 [[render.objects]]\nshape = \"sphere\"\ncenter = [1, 2, 3]\nradius = 0.5\nmaterial = { type = \"conductor\", roughness = 0.3 }\n",
            ),
            "s.toml",
        )
        .unwrap();
        let setup = scene.render.unwrap();
        assert_eq!(setup.objects.len(), 5);
        assert_eq!(setup.objects[4].material, Material::RoughConductor { reflectance: Vec3::splat(0.9), alpha: 0.3 });
        assert!(matches!(setup.objects[0].shape, Shape::Implicit(_)));
        assert_eq!(setup.objects[0].material, Material::Mirror { reflectance: Vec3::splat(0.9) });
        let Shape::Rectangle(r) = &setup.objects[1].shape else { panic!() };
        // rotated 90° about x: +z turns to −y
        assert!((r.normal() - -Vec3::Y).length() < 1e-6, "{}", r.normal());
        assert!((setup.objects[1].shape.area().unwrap() - 4.0 * 2.0 * 3.0).abs() < 1e-4);
        assert_eq!(setup.objects[1].emission, Some(Vec3::splat(5.0)));
        assert_eq!(setup.objects[2].material, Material::Dielectric { ior: 1.33 });
        assert!((setup.objects[2].shape.area().unwrap() - 6.0).abs() < 1e-5);
        // default material: diffuse 0.8
        assert_eq!(setup.objects[3].material, Material::Diffuse { reflectance: Vec3::splat(0.8) });
        assert!(setup.world().is_ok());
        // a scene without [render] has none
        assert!(parse(BASE.split("[render]").next().unwrap(), "s.toml").unwrap().render.is_none());
    }

    #[test]
    fn a_mesh_file_is_read_relative_to_the_scene_file_and_placed() {
        let dir = std::env::temp_dir().join(format!("isotrace-render-mesh-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut tetra = isotrace_mesh::Mesh::new();
        tetra.positions = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        tetra.triangles = vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        tetra.save(dir.join("tetra.ply")).unwrap();
        let text =
            with("[[render.objects]]\nshape = \"mesh\"\nfile = \"tetra.ply\"\ntranslate = [0, 0, 2]\nscale = 2\n");
        let path = dir.join("s.toml");
        std::fs::write(&path, &text).unwrap();
        let scene = crate::load(&path).unwrap();
        let Shape::Mesh(m) = &scene.render.as_ref().unwrap().objects[0].shape else { panic!() };
        assert_eq!(m.len(), 4);
        let b = m.bounds();
        assert!((b.min.z - 2.0).abs() < 1e-6 && (b.max.x - 2.0).abs() < 1e-6, "{b:?}");
        // a missing file is refused at the file key
        let missing = text.replace("tetra.ply", "nothing.ply");
        std::fs::write(&path, &missing).unwrap();
        let e = crate::load(&path).unwrap_err().to_string();
        assert!(e.contains("s.toml:9:") && e.contains("nothing.ply"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn mistakes_are_refused_at_their_line() {
        for (objects, line, needle) in [
            ("[[render.objects]]\nshape = \"feild\"\n", 8, "did you mean \"field\""),
            ("[[render.objects]]\nshape = \"sphere\"\ncenter = [0, 0, 0]\nradius = 0\n", 10, "radius"),
            ("[[render.objects]]\nshape = \"field\"\nemission = [1, 1, 1]\n", 9, "area light"),
            (
                "[[render.objects]]\nshape = \"field\"\nmaterial = { type = \"diffuse\", reflectance = [1.5, 0, 0] }\n",
                9,
                "in [0, 1]",
            ),
            ("[[render.objects]]\nshape = \"field\"\nmaterial = { type = \"plastic\" }\n", 9, "unknown material type"),
            ("[[render.objects]]\nshape = \"cube\"\nto_world = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n", 9, "3 × 4"),
            (
                "[[render.objects]]\nshape = \"cube\"\nto_world = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]\ntranslate = [1, 0, 0]\n",
                10,
                "not both",
            ),
            ("[[render.objects]]\nshape = \"cube\"\nscale = [1, 0, 1]\n", 7, "invertible"),
            ("[[render.objects]]\nshape = \"sphere\"\nnode = \"ball\"\n", 9, "has no node"),
            ("[[render.objects]]\nshape = \"field\"\nnode = \"nothing\"\n", 9, "nothing"),
            ("[[render.objects]]\nshape = \"field\"\ncolour = [1, 1, 1]\n", 9, "unknown key"),
            (
                "[[render.objects]]\nshape = \"field\"\nmaterial = { type = \"conductor\", roughness = 2 }\n",
                9,
                "roughness",
            ),
        ] {
            let e = error(&with(objects));
            assert!(e.contains(&format!("s.toml:{line}:")) && e.contains(needle), "{objects:?}: {e}");
        }
        let no_objects = error(BASE);
        assert!(no_objects.contains("no objects"), "{no_objects}");
        let no_camera =
            error("[nodes.ball]\ntype = \"sphere\"\nradius = 1\n[render]\n[[render.objects]]\nshape = \"field\"\n");
        assert!(no_camera.contains("camera"), "{no_camera}");
    }
}
