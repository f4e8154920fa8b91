//! The scene: what a scene file parses into, and the parser's top level (`[scene]`, `[mesh]`,
//! `[nodes]`).

use crate::SceneError;
use crate::error::Source;
use crate::graph::resolve;
use crate::nodes::parse_node;
use crate::reader::{TableReader, array, describe, vec3};
use isotrace_field::Field;
use isotrace_geom::Aabb;
use std::path::Path;
use toml::de::{DeTable, DeValue};

/// The default mesh resolution: cells along the longest axis of the bounds.
pub const DEFAULT_RESOLUTION: u32 = 128;
/// The smallest mesh resolution a scene may ask for.
pub const MIN_RESOLUTION: u32 = 2;
/// The largest mesh resolution a scene may ask for.
pub const MAX_RESOLUTION: u32 = 2048;

/// Depth of the octree refinement [`Scene::bounds`] uses to find a tight box around the surface.
const BOUNDS_DEPTH: u32 = 6;
/// The fraction of the longest side [`Scene::bounds`] pads the surface's box by.
const BOUNDS_PADDING: f64 = 0.05;

/// A parsed scene: an implicit surface and the defaults for meshing it.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// `[scene] name`; defaults to the file's stem (`scenes/part.toml` → `part`).
    pub name: String,
    /// `[scene] description` (empty when not given).
    pub description: String,
    /// The surface: the field of the root node, negative inside.
    pub field: Field,
    /// `[mesh]`: the defaults for `isotrace mesh`.
    pub mesh: MeshSettings,
}

/// The `[mesh]` section: defaults for meshing the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshSettings {
    /// Grid cells along the longest axis of the bounds, in
    /// [`MIN_RESOLUTION`]`..=`[`MAX_RESOLUTION`]; default [`DEFAULT_RESOLUTION`].
    pub resolution: u32,
    /// The box to mesh in, when the scene gives one; else [`Scene::bounds`] computes one.
    pub bounds: Option<Aabb>,
}

impl Default for MeshSettings {
    fn default() -> Self {
        Self { resolution: DEFAULT_RESOLUTION, bounds: None }
    }
}

impl Scene {
    /// The box to mesh or frame the surface in: `[mesh] bounds` when given, else a tight box around
    /// the surface (from [`Field::surface_bounds`]) padded on every side by 5% of its longest side,
    /// and by at least two grid cells at `mesh.resolution`, so that the surface never touches the
    /// border. Errors (without a position; `file` is the scene's name) when the surface is
    /// unbounded (a plane that nothing bounds: add `[mesh] bounds`) or provably empty.
    pub fn bounds(&self) -> Result<Aabb, SceneError> {
        if let Some(b) = self.mesh.bounds {
            return Ok(b);
        }
        let Some(tight) = self.field.surface_bounds(BOUNDS_DEPTH) else {
            let message = if self.field.bounding_box().is_finite() {
                "the surface is empty (no point of space is inside it), so it has no bounds to mesh in".to_owned()
            } else {
                "the surface is unbounded (it contains a plane or another half-space that nothing intersects away); \
                 add bounds = [[xmin, ymin, zmin], [xmax, ymax, zmax]] to [mesh]"
                    .to_owned()
            };
            return Err(SceneError::unpositioned(self.name.clone(), message));
        };
        let longest = tight.size().max_element().max(1e-9);
        let cells = f64::from(self.mesh.resolution);
        // padding p ≥ 2 cells of the padded box: p ≥ 2 (L + 2p) / n  ⇔  p ≥ 2L / (n − 4)
        let two_cells = if cells > 8.0 { 2.0 * longest / (cells - 4.0) } else { longest };
        Ok(tight.expanded((BOUNDS_PADDING * longest).max(two_cells)))
    }
}

/// Parses a scene from TOML text; `file` names it in errors (and gives the default name).
///
/// Every error carries the line and column of the offending key or value (see [`SceneError`]).
pub fn parse(source: &str, file: &str) -> Result<Scene, SceneError> {
    let src = Source::new(file, source);
    let doc = DeTable::parse(source).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        let mut message = format!("TOML syntax error: {}", e.message().trim());
        let text = src.slice(span.clone());
        if message.ends_with("duplicate key") && !text.is_empty() {
            message.push_str(&format!(" \"{text}\" (each key may appear once per table)"));
        }
        src.error(span, message)
    })?;
    let top = TableReader::new(&src, doc.get_ref(), 0..0, "the top level", &["scene", "mesh", "nodes"])?;

    let default_name = Path::new(file).file_stem().and_then(|s| s.to_str()).unwrap_or("scene").to_owned();
    let (mut name, mut description, mut root) = (default_name, String::new(), None);
    if let Some(s) = top.optional_table("scene", "[scene]", &["name", "description", "root"])? {
        if let Some((n, _)) = s.optional_str("name")? {
            name = n.to_owned();
        }
        if let Some((d, _)) = s.optional_str("description")? {
            description = d.to_owned();
        }
        root = s.optional_str("root")?;
    }

    let mut mesh = MeshSettings::default();
    if let Some(m) = top.optional_table("mesh", "[mesh]", &["resolution", "bounds"])? {
        if let Some(n) = m.optional_i64("resolution")? {
            mesh.resolution = u32::try_from(n)
                .ok()
                .filter(|n| (MIN_RESOLUTION..=MAX_RESOLUTION).contains(n))
                .ok_or_else(|| {
                    m.error_at(
                        "resolution",
                        format!("resolution must be between {MIN_RESOLUTION} and {MAX_RESOLUTION} (cells along the longest axis), got {n}"),
                    )
                })?;
        }
        if let Some(v) = m.get("bounds") {
            mesh.bounds = Some(bounds(&src, v)?);
        }
    }

    let Some(nodes_value) = top.get("nodes") else {
        return Err(src.error(
            0..0,
            "the scene has no nodes; add at least one [nodes.NAME] table with a type (see docs/scene-format.md)",
        ));
    };
    let DeValue::Table(nodes_table) = nodes_value.get_ref() else {
        return Err(src.error(
            nodes_value.span(),
            format!("nodes must be a table of named nodes ([nodes.NAME]), got {}", describe(nodes_value.get_ref())),
        ));
    };
    if nodes_table.is_empty() {
        return Err(
            src.error(nodes_value.span(), "the scene has no nodes; add at least one [nodes.NAME] table with a type")
        );
    }
    let mut entries: Vec<_> = nodes_table.iter().collect();
    entries.sort_by_key(|(k, _)| k.span().start);
    let nodes =
        entries.into_iter().map(|(k, v)| parse_node(&src, k.get_ref(), k.span(), v)).collect::<Result<Vec<_>, _>>()?;
    let field = resolve(&src, &nodes, root)?;
    Ok(Scene { name, description, field, mesh })
}

/// `[[xmin, ymin, zmin], [xmax, ymax, zmax]]` with min < max on every axis.
fn bounds(src: &Source<'_>, value: &crate::reader::Value<'_>) -> Result<Aabb, SceneError> {
    let shape_hint = "bounds must be [[xmin, ymin, zmin], [xmax, ymax, zmax]]";
    let corners = array(src, "bounds", value)?;
    if corners.len() != 2 {
        let plural = if corners.len() == 1 { "" } else { "s" };
        return Err(src.error(value.span(), format!("{shape_hint}, got {} element{plural}", corners.len())));
    }
    let lo = vec3(src, "bounds[0]", &corners[0])?;
    let hi = vec3(src, "bounds[1]", &corners[1])?;
    for (axis, (l, h)) in ["x", "y", "z"].into_iter().zip(lo.to_array().into_iter().zip(hi.to_array())) {
        if l >= h {
            return Err(src.error(
                value.span(),
                format!(
                    "bounds: the lower corner must be below the upper corner on every axis, but on {axis} {l} ≥ {h}"
                ),
            ));
        }
    }
    Ok(Aabb::new(lo, hi))
}

/// Reads and parses a scene file. A file that cannot be read gives an error without a position
/// whose message says why.
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| SceneError::unpositioned(file.clone(), format!("could not read the scene file: {e}")))?;
    parse(&text, &file)
}

#[cfg(test)]
mod tests {
    use super::*;
    use isotrace_geom::Point3;

    const BALL: &str = "[nodes.b]\ntype = \"sphere\"\nradius = 1\n";

    #[test]
    fn defaults() {
        let s = parse(BALL, "dir/ball.toml").unwrap();
        assert_eq!(s.name, "ball");
        assert_eq!(s.description, "");
        assert_eq!(s.mesh, MeshSettings { resolution: 128, bounds: None });
    }

    #[test]
    fn computed_bounds_contain_the_surface_with_room() {
        let s = parse(BALL, "ball.toml").unwrap();
        let b = s.bounds().unwrap();
        assert!(b.min.max_element() < -1.05 && b.max.min_element() > 1.05, "{b:?}");
        assert!(b.max.max_element() < 1.5, "{b:?}");
        // at a coarse resolution the padding is at least two cells
        let mut coarse = s.clone();
        coarse.mesh.resolution = 16;
        let b = coarse.bounds().unwrap();
        let cell = b.size().max_element() / 16.0;
        assert!(b.max.x - 1.0 >= 2.0 * cell - 1e-9, "{b:?}");
    }

    #[test]
    fn given_bounds_win() {
        let s =
            parse(&format!("[mesh]\nresolution = 64\nbounds = [[-2, -2, -2], [2, 2, 3.5]]\n{BALL}"), "b.toml").unwrap();
        assert_eq!(s.mesh.resolution, 64);
        assert_eq!(s.bounds().unwrap(), Aabb::new(Point3::splat(-2.0), Point3::new(2.0, 2.0, 3.5)));
    }

    #[test]
    fn an_unbounded_surface_needs_bounds() {
        let s = parse("[nodes.p]\ntype = \"plane\"\nnormal = [0, 1, 0]\n", "p.toml").unwrap();
        let e = s.bounds().unwrap_err();
        assert_eq!(e.line, 0);
        assert!(e.message.contains("add bounds"), "{}", e.message);
        assert!(e.to_string().starts_with("p: the surface is unbounded"), "{e}");
    }

    #[test]
    fn inline_and_dotted_nodes() {
        let s = parse("[nodes]\nball = { type = \"sphere\", radius = 1 }\n", "i.toml").unwrap();
        assert!(s.field.value(Point3::ZERO) < 0.0);
        let s = parse("nodes.ball.type = \"sphere\"\nnodes.ball.radius = 2\n", "d.toml").unwrap();
        assert!(s.field.value(Point3::new(1.5, 0.0, 0.0)) < 0.0);
        let e = parse("[nodes]\nball = { type = \"sphere\" }\n", "i.toml").unwrap_err();
        assert_eq!((e.line, e.column, e.message.as_str()), (2, 8, "node \"ball\" (sphere) is missing the required key \"radius\""));
    }

    #[test]
    fn load_reports_io_errors() {
        let e = load(Path::new("/no/such/scene.toml")).unwrap_err();
        assert_eq!((e.line, e.column), (0, 0));
        assert!(e.message.starts_with("could not read the scene file: "), "{}", e.message);
    }
}
