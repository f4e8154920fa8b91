//! The scene: what a scene file parses into, and the parser's top level (`[scene]`, `[mesh]`,
//! `[animation]`, `[nodes]`); for animated scenes, the field at any time of the animation.

use crate::SceneError;
use crate::error::Source;
use crate::graph::resolve;
use crate::motion::Motion;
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
/// Evenly spaced times (besides every key's time) at which [`Scene::bounds`] looks at the surface
/// of an animated scene.
const BOUNDS_TIME_STEPS: u32 = 64;

/// The default number of frames of an animation.
pub const DEFAULT_FRAMES: u32 = 60;
/// The most frames an animation may ask for.
pub const MAX_FRAMES: u32 = 100_000;
/// The default frame rate of an animation, in frames per second.
pub const DEFAULT_FPS: f64 = 30.0;
/// The highest frame rate an animation may ask for.
pub const MAX_FPS: f64 = 1000.0;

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
    /// `[animation]`: the defaults for `isotrace animate`.
    pub animation: AnimationSettings,
    /// `[render]`: the camera and objects for `isotrace render` (see [`RenderSetup`](crate::RenderSetup)).
    pub render: Option<crate::render_file::RenderSetup>,
    /// What moves (still for a scene without keys or orbits).
    motion: Motion,
}

/// The `[animation]` section: defaults for animating the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnimationSettings {
    /// The number of frames, 1 to [`MAX_FRAMES`]; default [`DEFAULT_FRAMES`].
    pub frames: u32,
    /// Frames per second, for players of the animation (0 < fps ≤ [`MAX_FPS`]); default [`DEFAULT_FPS`].
    pub fps: f64,
}

impl Default for AnimationSettings {
    fn default() -> Self {
        Self { frames: DEFAULT_FRAMES, fps: DEFAULT_FPS }
    }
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
    /// True when something in the scene moves (it has keys or an orbit). `field` is then the scene at
    /// time 0, and [`Scene::field_at`] gives it at any time.
    pub fn is_animated(&self) -> bool {
        !self.motion.is_still()
    }

    /// The default number of frames of the animation (`[animation] frames`): 1 for a still scene.
    pub fn frames(&self) -> u32 {
        if self.is_animated() { self.animation.frames } else { 1 }
    }

    /// True when the scene at time 1 is the scene at time 0 (every orbit makes whole turns, every
    /// keyed value ends where it started), so that the animation can repeat without a jump.
    /// A still scene loops.
    pub fn loops(&self) -> bool {
        self.motion.loops_and_key_times(&mut Vec::new())
    }

    /// The time in [0, 1] of frame `frame` of `frames`: `frame / frames` for an animation that
    /// [loops](Scene::loops) (the last frame leads into the first), else `frame / (frames − 1)`
    /// (from the first pose to the last). A single frame is at time 0.
    pub fn frame_time(&self, frame: u32, frames: u32) -> f64 {
        let (k, n) = (f64::from(frame), f64::from(frames));
        if frames <= 1 {
            0.0
        } else if self.loops() {
            k / n
        } else {
            k / (n - 1.0)
        }
    }

    /// The field at time `t` (clamped to [0, 1]): `field` posed by the scene's keys and orbits; a
    /// copy of `field` for a still scene.
    pub fn field_at(&self, t: f64) -> Field {
        let mut field = self.field.clone();
        self.update_field(t, &mut field);
        field
    }

    /// Poses `field`, a field of this scene (from [`Scene::field_at`], or a copy of `field`), at
    /// time `t` (clamped to [0, 1]), in place: only what moves is changed, so still parts keep the
    /// spatial indices they have built. Any other field is replaced by the scene at time `t`.
    pub fn update_field(&self, t: f64, field: &mut Field) {
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        if !self.motion.apply(t, field) {
            *field = self.field.clone();
            // the scene's own field has the motion's shape by construction
            let posed = self.motion.apply(t, field);
            debug_assert!(posed, "the scene's field has the shape of its motion");
        }
    }

    /// The times [`Scene::bounds`] samples an animated scene at: 65 evenly spaced ones and those
    /// of every key, sorted.
    fn sample_times(&self) -> Vec<f64> {
        let steps = f64::from(BOUNDS_TIME_STEPS);
        let mut times: Vec<f64> = (0..=BOUNDS_TIME_STEPS).map(|i| f64::from(i) / steps).collect();
        self.motion.loops_and_key_times(&mut times);
        times.sort_by(f64::total_cmp);
        times.dedup();
        times
    }

    /// The box to mesh or frame the surface in: `[mesh] bounds` when given, else a tight box around
    /// the surface (from [`Field::surface_bounds`]) padded on every side by 5% of its longest side,
    /// and by at least two grid cells at `mesh.resolution`, so that the surface never touches the
    /// border. For an animated scene the tight box is the union of the surface's boxes at 65 evenly
    /// spaced times and at the time of every key, so one box holds every frame (up to motion
    /// between those times that the padding does not cover). Errors (without a position; `file`
    /// is the scene's name) when the surface is unbounded (a plane that nothing bounds: add
    /// `[mesh] bounds`) or provably empty (at every sampled time).
    pub fn bounds(&self) -> Result<Aabb, SceneError> {
        if let Some(b) = self.mesh.bounds {
            return Ok(b);
        }
        let tight = if self.is_animated() {
            let mut field = self.field.clone();
            let mut union: Option<Aabb> = None;
            for t in self.sample_times() {
                self.update_field(t, &mut field);
                match field.surface_bounds(BOUNDS_DEPTH) {
                    Some(b) => union = Some(union.map_or(b, |u| u.union(&b))),
                    None if !field.bounding_box().is_finite() => {
                        union = None;
                        break;
                    }
                    None => {}
                }
            }
            union
        } else {
            self.field.surface_bounds(BOUNDS_DEPTH)
        };
        let Some(tight) = tight else {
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
    let top = TableReader::new(
        &src,
        doc.get_ref(),
        0..0,
        "the top level",
        &["scene", "mesh", "animation", "nodes", "render"],
    )?;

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

    let animation_table = top.optional_table("animation", "[animation]", &["frames", "fps"])?;
    let mut animation = AnimationSettings::default();
    if let Some(a) = &animation_table {
        if let Some(n) = a.optional_i64("frames")? {
            animation.frames = u32::try_from(n)
                .ok()
                .filter(|n| (1..=MAX_FRAMES).contains(n))
                .ok_or_else(|| a.error_at("frames", format!("frames must be between 1 and {MAX_FRAMES}, got {n}")))?;
        }
        if let Some(fps) = a.optional_f64("fps")? {
            if !(fps > 0.0 && fps <= MAX_FPS) {
                let message = format!("fps must be a number of frames per second in (0, {MAX_FPS}], got {fps}");
                return Err(a.error_at("fps", message));
            }
            animation.fps = fps;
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
    let (field, motion) = resolve(&src, &nodes, root)?;
    if let Some(a) = animation_table
        && motion.is_still()
    {
        return Err(a.error(format!(
            "[animation] is given, but nothing in the scene moves; give keys or an orbit to {} \
             (see docs/scene-format.md#animation), or remove [animation]",
            crate::reader::ANIMATABLE
        )));
    }
    let render = match top.optional_table("render", "[render]", &["camera", "objects"])? {
        Some(r) => Some(crate::render_file::parse_render(&src, &r, &nodes)?),
        None => None,
    };
    Ok(Scene { name, description, field, mesh, animation, render, motion })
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
        assert_eq!(
            (e.line, e.column, e.message.as_str()),
            (2, 8, "node \"ball\" (sphere) is missing the required key \"radius\"")
        );
    }

    const MOVING: &str = "[animation]\nframes = 11\nfps = 24\n\
                          [nodes.b]\ntype = \"sphere\"\nradius = 1\n\
                          translate = { keys = [[0.2, [0, 0, 0]], [0.8, [3, 0, 0]]] }\n";

    #[test]
    fn an_animated_scene_poses_its_field_at_any_time() {
        let s = parse(MOVING, "m.toml").unwrap();
        assert!(s.is_animated() && !s.loops());
        assert_eq!((s.frames(), s.animation.fps), (11, 24.0));
        // held before the first key, after the last, linear between
        let center_x = |t: f64| {
            let f = s.field_at(t);
            (0..=400)
                .map(|i| f64::from(i) / 100.0 - 0.5)
                .min_by(|a, b| f.value(Point3::new(*a, 0.0, 0.0)).total_cmp(&f.value(Point3::new(*b, 0.0, 0.0))))
        };
        assert_eq!(center_x(0.0), Some(0.0));
        assert_eq!(center_x(0.5), Some(1.5));
        assert_eq!(center_x(1.0), Some(3.0));
        assert_eq!(s.field_at(0.0), s.field);
        // frames run from the first pose to the last: it does not loop
        assert_eq!((s.frame_time(0, 11), s.frame_time(10, 11), s.frame_time(0, 1)), (0.0, 1.0, 0.0));
        // one box holds every pose
        let b = s.bounds().unwrap();
        assert!(b.min.x < -1.0 && b.max.x > 4.0 && b.max.x < 4.5, "{b:?}");
    }

    #[test]
    fn update_field_poses_in_place_and_repairs_foreign_fields() {
        let text = "[nodes.blobs]\ntype = \"blobby\"\nballs = [{ center = [0, 0, 0], radius = 1 }]\n\
                    [nodes.spun]\ntype = \"instance\"\nof = \"blobs\"\n\
                    rotate = { keys = [[0, [0, 0, 0]], [1, [0, 0, 90]]] }\ntranslate = [1, 0, 0]\n\
                    [nodes.both]\ntype = \"union\"\nof = [\"blobs\", \"spun\"]\n";
        let s = parse(text, "u.toml").unwrap();
        let mut field = s.field_at(0.0);
        s.update_field(1.0, &mut field);
        assert_eq!(field, s.field_at(1.0));
        // the instance turned about z by 90° around its own origin, which sits at x = 1
        let Field::Csg { b, .. } = &field else { panic!("{field:?}") };
        let Field::Transformed { transform, .. } = &**b else { panic!("{b:?}") };
        assert!((transform.to_world(Point3::X) - Point3::new(1.0, 1.0, 0.0)).length() < 1e-12);
        let mut foreign = Field::shape(isotrace_field::Shape::Sphere { radius: 1.0 });
        s.update_field(0.5, &mut foreign);
        assert_eq!(foreign, s.field_at(0.5));
        // times outside [0, 1] are clamped
        assert_eq!(s.field_at(7.0), s.field_at(1.0));
    }

    #[test]
    fn animation_settings_are_checked() {
        let e = parse(&MOVING.replace("fps = 24", "fps = 0"), "m.toml").unwrap_err();
        assert_eq!((e.line, e.column), (3, 7));
        assert!(e.message.starts_with("fps must be a number of frames per second"), "{}", e.message);
        let e = parse(&MOVING.replace("frames = 11", "frames = 2.5"), "m.toml").unwrap_err();
        assert_eq!(e.message, "frames must be an integer, got the float 2.5");
        let s = parse(&MOVING.replace("[animation]\nframes = 11\nfps = 24\n", ""), "m.toml").unwrap();
        assert_eq!(s.animation, AnimationSettings::default());
    }

    #[test]
    fn load_reports_io_errors() {
        let e = load(Path::new("/no/such/scene.toml")).unwrap_err();
        assert_eq!((e.line, e.column), (0, 0));
        assert!(e.message.starts_with("could not read the scene file: "), "{}", e.message);
    }
}
