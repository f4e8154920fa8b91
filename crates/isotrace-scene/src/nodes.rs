//! The `[nodes.NAME]` tables: one node each, a leaf (a blobby sum or a signed-distance shape) or a
//! Boolean of other nodes named by reference, each optionally placed by a transform.

use crate::SceneError;
use crate::animation::{Track, TrackRules, track};
use crate::error::Source;
use crate::motion::{Motion, PrimitiveTrack, SkeletonTrack, TransformTrack};
use crate::reader::{Named, TableReader, Value, describe, did_you_mean, table};
use glam::DVec3;
use isotrace_field::{Blobby, CsgOp, Field, Kernel, Shape};
use std::ops::Range;
use toml::de::DeValue;

/// The default threshold τ of a blobby node.
pub const DEFAULT_THRESHOLD: f64 = 0.5;

/// The keys every node may have to place it.
const TRANSFORM_KEYS: [&str; 3] = ["translate", "rotate", "scale"];

/// Node types and their own keys (besides `type` and the transform keys).
const NODE_TYPES: [(&str, &[&str]); 12] = [
    ("blobby", &["threshold", "kernel", "blobbiness", "balls", "segments"]),
    ("sphere", &["radius"]),
    ("box", &["size"]),
    ("round_box", &["size", "rounding"]),
    ("torus", &["major_radius", "minor_radius"]),
    ("cylinder", &["radius", "height"]),
    ("capsule", &["start", "end", "radius"]),
    ("plane", &["normal", "offset"]),
    ("union", &["of", "smooth"]),
    ("intersection", &["of", "smooth"]),
    ("difference", &["of", "smooth"]),
    ("instance", &["of"]),
];

const BALL_KEYS: [&str; 5] = ["center", "radius", "strength", "kernel", "blobbiness"];
const SEGMENT_KEYS: [&str; 6] = ["start", "end", "radius", "strength", "kernel", "blobbiness"];

/// The names of the node types, for messages and documentation.
pub(crate) fn type_names() -> impl Iterator<Item = &'static str> {
    NODE_TYPES.iter().map(|(name, _)| *name)
}

/// A node as written: a finished leaf, or a Boolean whose operands are still names.
#[derive(Debug)]
pub(crate) struct NodeDef<'a> {
    /// The node's name (its key under `[nodes]`).
    pub(crate) name: &'a str,
    /// Its header (or key) in the text.
    pub(crate) span: Range<usize>,
    /// What it is.
    pub(crate) kind: NodeKind<'a>,
    /// Where it is placed, possibly over time (`None`: as written).
    pub(crate) transform: Option<TransformTrack>,
}

/// What a node is.
#[derive(Debug)]
pub(crate) enum NodeKind<'a> {
    /// A blobby sum or a shape: its field at time 0, and how it moves.
    Leaf(Field, Motion),
    /// A Boolean of the named nodes, folded from the left: at least two, or exactly one for an
    /// `instance` (a copy of another node, placed by its own transform).
    Csg {
        /// The operation.
        op: CsgOp,
        /// The operands' names and the spans of those names.
        of: Vec<Named<'a>>,
        /// The blend radius.
        smooth: f64,
    },
}

/// Reads the node `name` (whose key is at `key_span`) from its value.
pub(crate) fn parse_node<'a>(
    src: &'a Source<'a>,
    name: &'a str,
    key_span: Range<usize>,
    value: &'a Value<'a>,
) -> Result<NodeDef<'a>, SceneError> {
    let what = format!("node \"{name}\"");
    let t = match value.get_ref() {
        DeValue::Table(t) => t,
        other => {
            return Err(src.error(
                value.span(),
                format!("{what} must be a table ([nodes.{name}] with a type = \"...\" key), got {}", describe(other)),
            ));
        }
    };
    let span = if value.span().is_empty() { key_span } else { value.span() };
    let all_types = || type_names().collect::<Vec<_>>().join(", ");
    let Some(type_value) = t.get("type") else {
        return Err(
            src.error(span, format!("{what} is missing the required key \"type\"; expected one of: {}", all_types()))
        );
    };
    let DeValue::String(ty) = type_value.get_ref() else {
        return Err(src.error(
            type_value.span(),
            format!("type must be a string, got {}; expected one of: {}", describe(type_value.get_ref()), all_types()),
        ));
    };
    let ty: &str = ty;
    let Some(&(_, own_keys)) = NODE_TYPES.iter().find(|(n, _)| *n == ty) else {
        return Err(src.error(
            type_value.span(),
            format!(
                "unknown node type \"{ty}\"{} in {what}; expected one of: {}",
                did_you_mean(ty, type_names()),
                all_types()
            ),
        ));
    };
    let allowed: Vec<&str> = ["type"].into_iter().chain(own_keys.iter().copied()).chain(TRANSFORM_KEYS).collect();
    let r = TableReader::new(src, t, span.clone(), format!("{what} ({ty})"), &allowed)?;
    let kind = match ty {
        "blobby" => blobby(&r, name)?,
        "union" => csg(&r, CsgOp::Union)?,
        "intersection" => csg(&r, CsgOp::Intersection)?,
        "difference" => csg(&r, CsgOp::Difference)?,
        "instance" => instance(&r)?,
        _ => NodeKind::Leaf(Field::shape(shape(&r, ty)?), Motion::Still),
    };
    Ok(NodeDef { name, span, kind, transform: transform(&r)? })
}

/// An error for a `validate()` message, placed at the key the message starts with.
fn placed(r: &TableReader<'_, '_>, keys: &[&str], message: String) -> SceneError {
    match keys.iter().filter(|k| message.starts_with(**k)).max_by_key(|k| k.len()) {
        Some(key) => r.error_at(key, message),
        None => r.error(message),
    }
}

/// A vector of positive sizes (full edge lengths, or a height), checked here rather than by
/// [`Shape::validate`], which would report the halves it stores.
fn positive_sizes(r: &TableReader<'_, '_>, key: &str, v: DVec3) -> Result<DVec3, SceneError> {
    if v.min_element() > 0.0 {
        Ok(v)
    } else {
        Err(r.error_at(
            key,
            format!("{key} must be three positive numbers (full edge lengths), got [{}, {}, {}]", v.x, v.y, v.z),
        ))
    }
}

fn shape(r: &TableReader<'_, '_>, ty: &str) -> Result<Shape, SceneError> {
    let shape = match ty {
        "sphere" => Shape::Sphere { radius: r.required_f64("radius")? },
        "box" => Shape::Box { half_extents: positive_sizes(r, "size", r.required_vec3("size")?)? * 0.5 },
        "round_box" => {
            let size = positive_sizes(r, "size", r.required_vec3("size")?)?;
            Shape::RoundBox { half_extents: size * 0.5, rounding: r.required_f64("rounding")? }
        }
        "torus" => Shape::Torus { major: r.required_f64("major_radius")?, minor: r.required_f64("minor_radius")? },
        "cylinder" => {
            let radius = r.required_f64("radius")?;
            let height = r.required_f64("height")?;
            if height <= 0.0 {
                return Err(
                    r.error_at("height", format!("height must be a positive number (the full height), got {height}"))
                );
            }
            Shape::Cylinder { radius, half_height: 0.5 * height }
        }
        "capsule" => Shape::Capsule {
            start: r.required_vec3("start")?,
            end: r.required_vec3("end")?,
            radius: r.required_f64("radius")?,
        },
        "plane" => {
            let normal = r.required_vec3("normal")?;
            let length = normal.length();
            if !(length > 1e-12 && length.is_finite()) {
                return Err(r.error_at(
                    "normal",
                    "normal must be a nonzero vector (it is normalized; the solid lies opposite it)",
                ));
            }
            Shape::Plane { normal: normal / length, offset: r.optional_f64("offset")?.unwrap_or(0.0) }
        }
        _ => unreachable!("node type {ty} is not a shape"),
    };
    let keys =
        ["radius", "size", "rounding", "major_radius", "minor_radius", "height", "start", "end", "normal", "offset"];
    shape.validate().map_err(|m| placed(r, &keys, m))?;
    Ok(shape)
}

/// The optional `kernel` key (by name), with `blobbiness` applied for Blinn's.
fn kernel(r: &TableReader<'_, '_>, default: Kernel, whose: &str) -> Result<Kernel, SceneError> {
    let kernel = match r.optional_str("kernel")? {
        None => default,
        Some((name, span)) => match Kernel::from_name(name) {
            // a primitive naming blinn inherits its node's blobbiness
            Some(Kernel::Blinn { .. }) if matches!(default, Kernel::Blinn { .. }) => default,
            Some(k) => k,
            None => {
                return Err(r.source().error(
                    span,
                    format!(
                        "unknown kernel \"{name}\"{}; expected one of: {}",
                        did_you_mean(name, Kernel::NAMES),
                        Kernel::NAMES.join(", ")
                    ),
                ));
            }
        },
    };
    match (r.optional_f64("blobbiness")?, kernel) {
        (None, k) => Ok(k),
        (Some(b), Kernel::Blinn { .. }) => Ok(Kernel::Blinn { blobbiness: b }),
        (Some(_), k) => Err(r.error_at(
            "blobbiness",
            format!("blobbiness only applies to the blinn kernel, but {whose} kernel is {k}; remove it or set kernel = \"blinn\""),
        )),
    }
}

fn blobby<'a>(r: &TableReader<'_, '_>, name: &str) -> Result<NodeKind<'a>, SceneError> {
    let src = r.source();
    let threshold = r.optional_f64("threshold")?.unwrap_or(DEFAULT_THRESHOLD);
    Blobby::new(threshold).validate().map_err(|m| r.error_at("threshold", m))?;
    let node_kernel = kernel(r, Kernel::SoftObject, "this node's")?;
    let mut primitives = Vec::new();
    let lists = [("balls", "ball", &BALL_KEYS[..]), ("segments", "segment", &SEGMENT_KEYS[..])];
    let position = TrackRules::<3>::any(true);
    let positive_radius = |v: [f64; 1]| {
        if v[0] > 0.0 { Ok(()) } else { Err(format!("radius must be a positive finite number, got {}", v[0])) }
    };
    let radius_rules = TrackRules { orbit: false, check: &positive_radius };
    let any_number = TrackRules::<1>::any(false);
    for (key, singular, keys) in lists {
        for (i, item) in r.optional_array(key)?.unwrap_or_default().iter().enumerate() {
            let what = format!("{singular} {} of node \"{name}\"", i + 1);
            let t = table(src, &format!("each element of {key}"), item)?;
            let p = TableReader::new(src, t, item.span(), what, keys)?;
            let radius = p.required("radius", |v| track(src, "radius", v, &radius_rules))?;
            let strength = match p.get("strength") {
                Some(v) => track(src, "strength", v, &any_number)?,
                None => Track::Still([1.0]),
            };
            let kernel = kernel(&p, node_kernel, "its")?;
            let skeleton = if key == "balls" {
                SkeletonTrack::Ball(p.required("center", |v| track(src, "center", v, &position))?)
            } else {
                SkeletonTrack::Segment(
                    p.required("start", |v| track(src, "start", v, &position))?,
                    p.required("end", |v| track(src, "end", v, &position))?,
                )
            };
            let primitive = PrimitiveTrack { skeleton, radius, strength, kernel };
            primitive.at(0.0).validate().map_err(|m| placed(&p, keys, m))?;
            primitives.push(primitive);
        }
    }
    if primitives.is_empty() {
        return Err(r.error(format!(
            "blobby node \"{name}\" has no primitives; add balls = [{{ center = [0, 0, 0], radius = 1 }}] \
             or segments = [{{ start = [0, 0, 0], end = [1, 0, 0], radius = 0.5 }}]"
        )));
    }
    if !primitives.iter().any(|p| p.strength.max(0) > 0.0) {
        return Err(r.error(format!(
            "blobby node \"{name}\" has no primitive of positive strength, so its field never reaches the threshold and its surface is empty"
        )));
    }
    let field = Field::from(Blobby::from_primitives(threshold, primitives.iter().map(|p| p.at(0.0)).collect()));
    let still = primitives.iter().all(PrimitiveTrack::is_still);
    let motion = if still { Motion::Still } else { Motion::Blobby(primitives) };
    Ok(NodeKind::Leaf(field, motion))
}

fn csg<'a>(r: &TableReader<'a, '_>, op: CsgOp) -> Result<NodeKind<'a>, SceneError> {
    let (of, span) = r.required_str_list("of")?;
    if of.len() < 2 {
        let hint = if op == CsgOp::Difference { " (the first minus all the others)" } else { "" };
        return Err(r.source().error(span, format!("of must name at least 2 nodes{hint}, got {}", of.len())));
    }
    let smooth = r.optional_f64("smooth")?.unwrap_or(0.0);
    if smooth < 0.0 {
        return Err(
            r.error_at("smooth", format!("smooth must be a blend radius ≥ 0 (0 for a sharp edge), got {smooth}"))
        );
    }
    Ok(NodeKind::Csg { op, of, smooth })
}

/// `of = "NAME"`: one node, copied (a union of one operand).
fn instance<'a>(r: &TableReader<'a, '_>) -> Result<NodeKind<'a>, SceneError> {
    if let Some(v) = r.get("of")
        && matches!(v.get_ref(), DeValue::Array(_))
    {
        return Err(
            r.error_at("of", "of must be the name of one node (a string); to combine several nodes use a union")
        );
    }
    let (name, span) = r.required_str("of")?;
    Ok(NodeKind::Csg { op: CsgOp::Union, of: vec![(name, span)], smooth: 0.0 })
}

/// The optional `translate`, `rotate` (degrees about x, then y, then z) and `scale` (uniform),
/// each possibly animated.
fn transform(r: &TableReader<'_, '_>) -> Result<Option<TransformTrack>, SceneError> {
    let src = r.source();
    if let Some(v) = r.get("scale")
        && matches!(v.get_ref(), DeValue::Array(_))
    {
        return Err(r.error_at(
            "scale",
            "scale must be a single number: a non-uniform scale [x, y, z] would stretch distances unevenly and \
             break the distance and slope bounds that meshing and ray tracing rely on; change the node's own sizes instead",
        ));
    }
    let position = TrackRules::<3>::any(true);
    let angles = TrackRules::<3>::any(false);
    let positive = |v: [f64; 1]| {
        if v[0] > 0.0 { Ok(()) } else { Err(format!("scale must be a positive number, got {}", v[0])) }
    };
    let scale_rules = TrackRules { orbit: false, check: &positive };
    let translate = r.get("translate").map(|v| track(src, "translate", v, &position)).transpose()?;
    let rotate = r.get("rotate").map(|v| track(src, "rotate", v, &angles)).transpose()?;
    let scale = r.get("scale").map(|v| track(src, "scale", v, &scale_rules)).transpose()?;
    if translate.is_none() && rotate.is_none() && scale.is_none() {
        return Ok(None);
    }
    Ok(Some(TransformTrack {
        translate: translate.unwrap_or(Track::Still([0.0; 3])),
        rotate: rotate.unwrap_or(Track::Still([0.0; 3])),
        scale: scale.unwrap_or(Track::Still([1.0])),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use isotrace_field::kernel::DEFAULT_BLOBBINESS;
    use toml::de::DeTable;

    fn node(text: &str) -> Result<NodeDef<'static>, SceneError> {
        let text: &'static str = Box::leak(text.to_owned().into_boxed_str());
        let src: &'static Source<'static> = Box::leak(Box::new(Source::new("n.toml", text)));
        let doc: &'static DeTable<'static> = Box::leak(Box::new(DeTable::parse(text).unwrap().into_inner()));
        let (k, v) = doc.iter().next().unwrap();
        parse_node(src, k.get_ref(), k.span(), v)
    }

    #[test]
    fn box_takes_full_sizes() {
        let n = node("[a]\ntype = \"box\"\nsize = [2, 4, 6]").unwrap();
        let NodeKind::Leaf(Field::Shape(Shape::Box { half_extents }), _) = n.kind else { panic!() };
        assert_eq!(half_extents, DVec3::new(1.0, 2.0, 3.0));
    }

    #[test]
    fn rotation_order_is_x_then_y_then_z() {
        let n = node("[a]\ntype = \"sphere\"\nradius = 1\nrotate = [90, 90, 0]").unwrap();
        let t = n.transform.unwrap().at(0.0);
        // x then y: +y goes to +z (about x), then +z goes to +x (about y)
        assert!((t.rotation * DVec3::Y - DVec3::X).length() < 1e-12);
    }

    #[test]
    fn plane_normal_is_normalized() {
        let n = node("[a]\ntype = \"plane\"\nnormal = [0, 2, 0]\noffset = 1").unwrap();
        let NodeKind::Leaf(Field::Shape(Shape::Plane { normal, offset }), _) = n.kind else { panic!() };
        assert_eq!((normal, offset), (DVec3::Y, 1.0));
    }

    #[test]
    fn primitive_kernels_override_the_node_kernel() {
        let n = node(
            "[a]\ntype = \"blobby\"\nkernel = \"blinn\"\nblobbiness = 4\n\
             balls = [{ center = [0, 0, 0], radius = 1 }, { center = [1, 0, 0], radius = 1, kernel = \"cubic\" },\
             { center = [2, 0, 0], radius = 1, kernel = \"blinn\" }, { center = [3, 0, 0], radius = 1, blobbiness = 2 }]",
        )
        .unwrap();
        let NodeKind::Leaf(Field::Blobby(b), _) = &n.kind else { panic!() };
        let kernels: Vec<Kernel> = b.primitives().iter().map(|p| p.kernel).collect();
        assert_eq!(
            kernels,
            [
                Kernel::Blinn { blobbiness: 4.0 },
                Kernel::Cubic,
                Kernel::Blinn { blobbiness: 4.0 },
                Kernel::Blinn { blobbiness: 2.0 }
            ]
        );
        assert_eq!(b.threshold(), DEFAULT_THRESHOLD);
        assert_eq!(Kernel::from_name("blinn"), Some(Kernel::Blinn { blobbiness: DEFAULT_BLOBBINESS }));
    }

    #[test]
    fn validation_messages_point_at_the_key() {
        let e = node("[a]\ntype = \"round_box\"\nsize = [1, 1, 1]\nrounding = 0.6").unwrap_err();
        assert_eq!((e.line, e.column), (4, 12));
        assert!(e.message.starts_with("rounding 0.6 is larger than half the smallest side"), "{}", e.message);
        let e = node("[a]\ntype = \"blobby\"\nballs = [{ center = [0, 0, 0], radius = -1 }]").unwrap_err();
        assert_eq!((e.line, e.column), (3, 41));
        assert_eq!(e.message, "radius must be a positive finite number, got -1");
        let e = node("[a]\ntype = \"cylinder\"\nradius = 1\nheight = 0").unwrap_err();
        assert_eq!((e.line, e.column), (4, 10));
    }

    #[test]
    fn instances_have_one_operand() {
        let n = node("[a]\ntype = \"instance\"\nof = \"b\"\nscale = 2").unwrap();
        let NodeKind::Csg { of, .. } = n.kind else { panic!() };
        assert_eq!(of[0].0, "b");
        assert_eq!(n.transform.unwrap().at(0.0).scale, 2.0);
        let e = node("[a]\ntype = \"instance\"\nof = [\"b\"]").unwrap_err();
        assert_eq!((e.line, e.column), (3, 6));
    }

    #[test]
    fn csg_needs_two_operands() {
        let e = node("[a]\ntype = \"union\"\nof = [\"b\"]").unwrap_err();
        assert_eq!((e.line, e.column), (3, 6));
        let n = node("[a]\ntype = \"difference\"\nof = [\"b\", \"c\", \"d\"]\nsmooth = 0.25").unwrap();
        let NodeKind::Csg { op, of, smooth } = n.kind else { panic!() };
        assert_eq!((op, of.len(), smooth), (CsgOp::Difference, 3, 0.25));
    }
}
