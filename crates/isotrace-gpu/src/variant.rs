//! What a render or ray casting pipeline is specialized on.
//!
//! One WGSL source ([`crate::SHADER_SOURCE`]) renders every scene. A [`Variant`] is that source
//! with some of its specialization constants (the lines `const HAS_…`, `const EMITS_…`,
//! `const SHAPE_…`, `const KERNEL_…`, `const FIELD_PROGRAMS`, `const PROGRAM_…`,
//! `const LINEAR_SCAN` and `const INTEGRATOR` of `shaders/common.wgsl`) rewritten for what one
//! scene holds and one integrator, so that the code the scene never runs is not compiled in: the
//! usual answer of GPU renderers to the cost of an uber-shader, and a large one on a software
//! GPU (lavapipe runs both sides of every branch it cannot prove uniform, and each loop
//! iteration holds all of its body).
//!
//! The scene's bytes do not depend on the variant: moving an object or changing a colour is a
//! buffer upload. Only a scene that gains a kind of object, material, emitter, distance shape or
//! kernel, or crosses [`LINEAR_SCAN_OBJECTS`], needs another variant, compiled once and kept by
//! the [`Gpu`](crate::Gpu). [`Variant::GENERIC`], the source as it stands, renders any scene
//! ([`Gpu::set_generic`](crate::Gpu::set_generic) makes every render use it, to measure what
//! specialization gains); its images are the specialized ones up to single precision's rounding
//! (on `cornell-blobs` at 48² × 2 samples, 6 of 6,912 values differ, by at most 0.006). The GPU
//! tests check the specialized variants against the CPU renderer.

use crate::encoding::{EncodedScene, kind, material, op};

/// Scenes of at most this many objects are scanned object by object instead of through the
/// top-level BVH: a loop of one trip count for every lane, without a stack. (On lavapipe the
/// Cornell box's eight objects render 2.6 times faster so; a GPU runs such a loop in lockstep,
/// every lane loading the same object.)
pub const LINEAR_SCAN_OBJECTS: u32 = 16;

/// The integrator numbers of the shaders' `Params.integrator`.
pub mod integrator {
    /// Unidirectional path tracing with next-event estimation and MIS.
    pub const PATH: u32 = 0;
    /// Next-event estimation only.
    pub const LIGHT_ONLY: u32 = 1;
    /// BSDF sampling only.
    pub const BSDF_ONLY: u32 = 2;
    /// Direct light, hard shadows, specular followed.
    pub const PREVIEW: u32 = 3;
    /// The normal at the first hit.
    pub const NORMALS: u32 = 4;
}

/// A render pipeline's specialization: what the scene holds, and the integrator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Variant {
    /// Object kinds present, indexed by [`kind`] (rectangle, cuboid, sphere, implicit, mesh).
    pub kinds: [bool; 5],
    /// Materials present, indexed by [`material`] (diffuse, mirror, rough conductor, dielectric).
    pub materials: [bool; 4],
    /// Kinds of the emitting objects (rectangle, cuboid, sphere, mesh).
    pub emitters: [bool; 4],
    /// Distance shapes in the fields, indexed by [`shape`](crate::encoding::shape) (sphere, box,
    /// torus, cylinder, capsule, plane).
    pub shapes: [bool; 6],
    /// Kernels of the blobby primitives, indexed by [`kernel_id`](crate::encoding::kernel_id).
    pub kernels: [bool; 5],
    /// Some field is more than a lone blobby sum or shape (it needs the stack machine).
    pub programs: bool,
    /// Some such field has a blobby sum among its leaves.
    pub program_blobby: bool,
    /// Some such field has a transformed part (frames).
    pub program_frames: bool,
    /// Every object tested in turn, instead of the top-level BVH.
    pub linear_scan: bool,
    /// The integrator ([`integrator`]), or `None` for the one the dispatch's parameters name.
    pub integrator: Option<u32>,
}

// the arrays below are indexed by these codes
const _: () = assert!(material::DIELECTRIC == 3 && kind::MESH == 4);

/// The specialization constants' names, in the order of [`Variant::constants`].
const KIND_NAMES: [&str; 5] = ["HAS_RECTANGLE", "HAS_CUBOID", "HAS_SPHERE", "HAS_IMPLICIT", "HAS_MESH"];
const MATERIAL_NAMES: [&str; 4] = ["HAS_DIFFUSE", "HAS_MIRROR", "HAS_ROUGH", "HAS_DIELECTRIC"];
const EMITTER_NAMES: [&str; 4] = ["EMITS_RECTANGLE", "EMITS_CUBOID", "EMITS_SPHERE", "EMITS_MESH"];
const SHAPE_NAMES: [&str; 6] =
    ["SHAPE_SPHERE", "SHAPE_BOX", "SHAPE_TORUS", "SHAPE_CYLINDER", "SHAPE_CAPSULE", "SHAPE_PLANE"];
const KERNEL_NAMES: [&str; 5] = ["KERNEL_BLINN", "KERNEL_METABALL", "KERNEL_SOFT", "KERNEL_MURAKAMI", "KERNEL_CUBIC"];

impl Variant {
    /// The source as it stands: every kind, material and emitter, the top-level BVH, the
    /// integrator of the parameters. It renders any scene.
    pub const GENERIC: Variant = Variant {
        kinds: [true; 5],
        materials: [true; 4],
        emitters: [true; 4],
        shapes: [true; 6],
        kernels: [true; 5],
        programs: true,
        program_blobby: true,
        program_frames: true,
        linear_scan: false,
        integrator: None,
    };

    /// Nothing: what [`Variant::of_scene`] starts from and adds a scene's contents to.
    const NOTHING: Variant = Variant {
        kinds: [false; 5],
        materials: [false; 4],
        emitters: [false; 4],
        shapes: [false; 6],
        kernels: [false; 5],
        programs: false,
        program_blobby: false,
        program_frames: false,
        linear_scan: false,
        integrator: None,
    };

    /// The variant for `scene` rendered with `integrator` (`None`: any).
    pub fn of_scene(scene: &EncodedScene, integrator: Option<u32>) -> Variant {
        let linear_scan = scene.header.object_count <= LINEAR_SCAN_OBJECTS;
        let mut v = Variant { linear_scan, integrator, ..Variant::NOTHING };

        for o in &scene.objects {
            if let Some(k) = v.kinds.get_mut(o.kind as usize) {
                *k = true;
            }
            if let Some(m) = v.materials.get_mut(o.material as usize) {
                *m = true;
            }
            if o.emits != 0 {
                let slot = match o.kind {
                    kind::RECTANGLE => Some(0),
                    kind::CUBOID => Some(1),
                    kind::SPHERE => Some(2),
                    kind::MESH => Some(3),
                    _ => None,
                };
                if let Some(e) = slot.and_then(|s| v.emitters.get_mut(s)) {
                    *e = true;
                }
            }
            if o.kind == kind::IMPLICIT {
                v.add_program(scene, o.data0 as usize, o.data1 as usize);
            }
        }
        v
    }

    /// Notes what the field program `scene.ops[first .. first + count]` uses.
    fn add_program(&mut self, scene: &EncodedScene, first: usize, count: usize) {
        let ops = scene.ops.get(first..first + count).unwrap_or_default();
        let head = |k: usize| ops.get(k).map_or(u32::MAX, |o| o.head[0]);
        let lone = (count == 1 && head(0) == op::SHAPE) || (count == 2 && head(0) == op::BLOBBY);
        self.programs |= !lone;
        let mut pc = 0;
        while let Some(o) = ops.get(pc) {
            match o.head[0] {
                op::SHAPE => {
                    if let Some(s) = self.shapes.get_mut(o.head[1] as usize) {
                        *s = true;
                    }
                }
                op::BLOBBY => {
                    self.program_blobby |= !lone;
                    let (first, count) = (o.head[1] as usize, o.head[2] as usize);
                    for p in scene.prims.get(first..first + count).unwrap_or_default() {
                        if let Some(k) = self.kernels.get_mut(p.kernel as usize) {
                            *k = true;
                        }
                    }
                    // the second slot holds the grid's resolution, not an operation
                    pc += 1;
                }
                op::PUSH_FRAME | op::POP_FRAME => self.program_frames = true,
                _ => {}
            }
            pc += 1;
        }
    }

    /// Whether the variant holds implicit surfaces (the march).
    pub fn implicit(&self) -> bool {
        self.kinds[kind::IMPLICIT as usize]
    }

    /// Whether the variant holds meshes.
    pub fn mesh(&self) -> bool {
        self.kinds[kind::MESH as usize]
    }

    /// Each specialization constant's line in the generic source and in this variant's.
    fn constants(&self) -> Vec<(String, String)> {
        let flag =
            |name: &str, on: bool| (format!("const {name}: bool = true;"), format!("const {name}: bool = {on};"));
        let mut lines = Vec::new();
        lines.extend(KIND_NAMES.iter().zip(self.kinds).map(|(n, on)| flag(n, on)));
        lines.extend(MATERIAL_NAMES.iter().zip(self.materials).map(|(n, on)| flag(n, on)));
        lines.extend(EMITTER_NAMES.iter().zip(self.emitters).map(|(n, on)| flag(n, on)));
        lines.extend(SHAPE_NAMES.iter().zip(self.shapes).map(|(n, on)| flag(n, on)));
        lines.extend(KERNEL_NAMES.iter().zip(self.kernels).map(|(n, on)| flag(n, on)));
        lines.push(flag("FIELD_PROGRAMS", self.programs));
        lines.push(flag("PROGRAM_BLOBBY", self.program_blobby));
        lines.push(flag("PROGRAM_FRAMES", self.program_frames));
        lines.push((
            "const LINEAR_SCAN: bool = false;".into(),
            format!("const LINEAR_SCAN: bool = {};", self.linear_scan),
        ));
        lines.push((
            "const INTEGRATOR: u32 = 255u;".into(),
            format!("const INTEGRATOR: u32 = {}u;", self.integrator.map_or(255, |i| i.min(254))),
        ));
        lines
    }

    /// The WGSL source of this variant.
    pub fn source(&self) -> String {
        let mut source = crate::SHADER_SOURCE.to_string();
        for (generic, specialized) in self.constants() {
            debug_assert_eq!(source.matches(&generic).count(), 1, "{generic}");
            source = source.replacen(&generic, &specialized, 1);
        }
        source
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_constant_is_in_the_source_once() {
        for (generic, _) in Variant::GENERIC.constants() {
            assert_eq!(crate::SHADER_SOURCE.matches(&generic).count(), 1, "{generic}");
        }
        assert_eq!(Variant::GENERIC.source(), crate::SHADER_SOURCE);
        let scan = format!("const SCAN_OBJECTS: u32 = {LINEAR_SCAN_OBJECTS}u;");
        assert_eq!(crate::SHADER_SOURCE.matches(&scan).count(), 1, "{scan}");
    }

    #[test]
    fn a_scene_gets_the_kinds_materials_and_emitters_it_holds() {
        let world = isotrace_render::cornell().unwrap();
        let scene = EncodedScene::from_world(&world).unwrap();
        let v = Variant::of_scene(&scene, Some(integrator::PATH));
        assert_eq!(v.kinds, [true, true, false, false, false]);
        assert_eq!(v.materials, [true, false, false, false]);
        assert_eq!(v.emitters, [true, false, false, false]);
        assert!(v.linear_scan && !v.programs && v.kernels == [false; 5]);
        let source = v.source();
        assert!(source.contains("const HAS_SPHERE: bool = false;"));
        assert!(source.contains("const LINEAR_SCAN: bool = true;"));
        assert!(source.contains("const INTEGRATOR: u32 = 0u;"));
    }

    #[test]
    fn the_blobs_of_the_cornell_box_are_a_blobby_leaf_and_a_program() {
        let world = isotrace_scene::load_world("cornell-blobs").unwrap();
        let v = Variant::of_scene(&EncodedScene::from_world(&world).unwrap(), None);
        assert_eq!(v.kinds, [true, false, false, true, false]);
        // the placed blob cluster (soft-object kernels) is folded into one blobby leaf; the CSG
        // part is a program of boxes, tori and cylinders in frames, without blobby leaves
        assert!(v.programs && !v.program_blobby && v.program_frames);
        assert_eq!(v.shapes, [false, true, true, true, false, false]);
        assert_eq!(v.kernels, [false, false, true, false, false]);
    }

    #[test]
    fn every_variant_parses_and_validates() {
        let flags = |bits: u32, n: usize| -> Vec<bool> { (0..n).map(|i| bits >> i & 1 == 1).collect() };
        // each constant off alone, and all off together, each also scanned and with a fixed integrator
        let mut variants = vec![Variant::GENERIC];
        let set = |bits: u32| {
            let on = flags(bits, 27);
            let mut v = Variant::GENERIC;
            v.kinds.copy_from_slice(&on[0..5]);
            v.materials.copy_from_slice(&on[5..9]);
            v.emitters.copy_from_slice(&on[9..13]);
            v.shapes.copy_from_slice(&on[13..19]);
            v.kernels.copy_from_slice(&on[19..24]);
            (v.programs, v.program_blobby, v.program_frames) = (on[24], on[25], on[26]);
            v
        };
        variants.extend((0..27).map(|i| set(!(1 << i))));
        variants.push(set(0));
        let more: Vec<Variant> = variants
            .iter()
            .flat_map(|v| {
                [Variant { linear_scan: true, ..*v }, Variant { integrator: Some(integrator::PREVIEW), ..*v }]
            })
            .collect();
        variants.extend(more);
        for v in variants {
            let source = v.source();
            let module = naga::front::wgsl::parse_str(&source)
                .unwrap_or_else(|e| panic!("{v:?}: {}", e.emit_to_string(&source)));
            naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::empty())
                .validate(&module)
                .unwrap_or_else(|e| panic!("{v:?}: {}", e.emit_to_string(&source)));
        }
    }
}
