//! The `animation` target: animation keys and orbits, through the public scene API. Its input is
//! read as choices ([`Draw`]) that build two scene files, which go to [`isotrace_scene::parse`]:
//!
//! - **A sphere whose `scale` is keyed** (and sometimes its `rotate`), with times and values that
//!   are mostly valid and sometimes not (repeated, decreasing, outside [0, 1], non-finite, zero or
//!   negative scales, one key, an unknown interpolation). Posed at time t, the sphere of radius 1
//!   scaled by s(t) has the value −s(t) at the origin, whatever the rotation, so the keys'
//!   documented behaviour can be checked through the field: the file is accepted exactly when its
//!   keys follow the rules of `docs/scene-format.md`; at each key's time the scale is the key's
//!   value; before the first key and after the last (times below 0, above 1, infinite or NaN
//!   included, which `Scene::field_at` clamps) it is held; between two keys it stays between their
//!   values, for linear and smooth interpolation alike; posing a field in place gives what a fresh
//!   pose gives; the scene loops exactly when the tracks end where they start; frame times lie in
//!   [0, 1].
//! - **A blobby node** whose balls' and segments' centers, ends, radii and strengths, and the
//!   node's translation, are plain values, keys or orbits (and sometimes malformed ones), posed at a
//!   few times and evaluated like the `scene` target's fields (interval bounds must hold the
//!   values), with `Scene::bounds` over the animation when the file gives no `[mesh] bounds`.
//!
//! Why through scene files and not the keys' own type: `Keys` and `Track` are private to
//! `isotrace-scene`, and every track that exists was made by the reader from a file, after its
//! checks; calling their constructors directly would feed them inputs the reader never lets
//! through. Building well-formed files from choices keeps the fuzzer on the keys' values and
//! shapes instead of on TOML syntax (which the `scene` target covers).

use crate::draw::{Draw, toml_number, toml_vector};
use crate::{Bound, Outcome, bounded, one_thread};
use isotrace_geom::Point3;
use isotrace_scene::Scene;

/// Per byte of the generated scene text (not of the fuzz input): as [`crate::scene::SCENE`], whose
/// reasoning applies; the constant also covers `Scene::bounds` of an animated scene, one octree
/// of depth 6 at a time over 65 or more times.
pub const ANIMATION: Bound = crate::scene::SCENE;

/// Interpolation names drawn for keys: the two valid ones, none, and a wrong one.
const INTERPOLATIONS: [Option<&str>; 4] = [None, Some("linear"), Some("smooth"), Some("cubic")];

/// Keyframes as drawn: what the file says, valid or not.
#[derive(Clone, Debug)]
pub struct KeyTrack<const N: usize> {
    /// The keys' times, in the file's order.
    pub times: Vec<f64>,
    /// The keys' values.
    pub values: Vec<[f64; N]>,
    /// `interpolate`, when given.
    pub interpolate: Option<&'static str>,
}

impl<const N: usize> KeyTrack<N> {
    /// Draws 2 to 8 keys (sometimes 0 or 1), with `value` drawing each key's value.
    pub fn draw(draw: &mut Draw<'_>, mut value: impl FnMut(&mut Draw<'_>) -> [f64; N]) -> Self {
        let count = match draw.below(16) {
            15 => usize::from(draw.below(2)),
            n => 2 + usize::from(n % 7),
        };
        let mut times: Vec<f64> = Vec::with_capacity(count);
        for _ in 0..count {
            let t = next_time(draw, times.last().copied());
            times.push(t);
        }
        let values = (0..count).map(|_| value(draw)).collect();
        let interpolate = INTERPOLATIONS[usize::from(draw.below(4))];
        KeyTrack { times, values, interpolate }
    }

    /// Whether the reader must accept these keys, given `valid` for each value (finite numbers
    /// passing the key's own rule).
    pub fn is_valid(&self, valid: impl Fn(&[f64; N]) -> bool) -> bool {
        self.times.len() >= 2
            && self.times.iter().all(|t| t.is_finite() && (0.0..=1.0).contains(t))
            && self.times.windows(2).all(|w| w[0] < w[1])
            && self.values.iter().all(|v| v.iter().all(|x| x.is_finite()) && valid(v))
            && self.interpolate != Some("cubic")
    }

    /// The keys as a TOML inline table.
    pub fn toml(&self) -> String {
        let keys: Vec<String> = self
            .times
            .iter()
            .zip(&self.values)
            .map(|(&t, v)| {
                let value = if N == 1 {
                    toml_number(v[0])
                } else {
                    format!("[{}]", v.iter().map(|&x| toml_number(x)).collect::<Vec<_>>().join(", "))
                };
                format!("[{}, {value}]", toml_number(t))
            })
            .collect();
        let interpolate = self.interpolate.map_or(String::new(), |name| format!(", interpolate = \"{name}\""));
        format!("{{ keys = [{}]{interpolate} }}", keys.join(", "))
    }

    /// Whether the track's last value is its first (what `Scene::loops` asks of keys).
    fn ends_where_it_starts(&self) -> bool {
        self.values.first() == self.values.last()
    }
}

/// The next key time after `before`: mostly a valid step, sometimes a repeat, a step back, the
/// smallest step there is, an end of [0, 1] or any number.
fn next_time(draw: &mut Draw<'_>, before: Option<f64>) -> f64 {
    let prev = before.unwrap_or(0.0);
    match draw.below(16) {
        0..=9 => match before {
            None if draw.flag() => 0.0,
            None => f64::from(draw.byte()) / 255.0,
            Some(t) => t + (1.0 - t) * (f64::from(draw.byte()) + 1.0) / 256.0,
        },
        10 => 1.0,
        11 => prev,
        12 => before.map_or(0.0, f64::next_up),
        13 => prev - (f64::from(draw.byte()) + 1.0) / 256.0,
        _ => draw.number(),
    }
}

/// The sphere scene of the module page, as drawn.
#[derive(Clone, Debug)]
pub struct SphereScene {
    /// The keyed scale.
    pub scale: KeyTrack<1>,
    /// The keyed rotation, when there is one.
    pub rotate: Option<KeyTrack<3>>,
    /// `[animation] frames` and `fps`, when given.
    pub animation: Option<(i64, f64)>,
}

impl SphereScene {
    /// Draws a sphere scene.
    pub fn draw(draw: &mut Draw<'_>) -> Self {
        let scale = KeyTrack::draw(draw, |d| [d.positive()]);
        let rotate = draw.flag().then(|| KeyTrack::draw(draw, |d: &mut Draw<'_>| d.vector()));
        let animation = draw.flag().then(|| {
            const FRAMES: [i64; 9] = [1, 2, 3, 60, 99_999, 100_000, 100_001, 0, -5];
            let frames = match usize::from(draw.below(10)) {
                k if k < FRAMES.len() => FRAMES[k],
                _ => i64::from(draw.byte()),
            };
            (frames, draw.positive())
        });
        SphereScene { scale, rotate, animation }
    }

    /// The scene file.
    pub fn toml(&self) -> String {
        let mut text = String::new();
        if let Some((frames, fps)) = self.animation {
            text += &format!("[animation]\nframes = {frames}\nfps = {}\n\n", toml_number(fps));
        }
        text += "[nodes.ball]\ntype = \"sphere\"\nradius = 1.0\n";
        text += &format!("scale = {}\n", self.scale.toml());
        if let Some(rotate) = &self.rotate {
            text += &format!("rotate = {}\n", rotate.toml());
        }
        text
    }

    /// Whether the reader must accept the file.
    pub fn is_valid(&self) -> bool {
        self.scale.is_valid(|s| s[0] > 0.0)
            && self.rotate.as_ref().is_none_or(|r| r.is_valid(|_| true))
            && self.animation.is_none_or(|(frames, fps)| (1..=100_000).contains(&frames) && fps > 0.0 && fps <= 1000.0)
    }
}

/// Parses the sphere scene and checks its keys' behaviour (see the module page).
pub fn check_sphere(drawn: &SphereScene, text: &str) -> Outcome {
    let valid = drawn.is_valid();
    let scene = match isotrace_scene::parse(text, "keys.toml") {
        Ok(scene) => scene,
        Err(e) => {
            assert!(!valid, "valid keys were refused: {e}\n{text}");
            return Outcome::refused(e);
        }
    };
    assert!(valid, "invalid keys were accepted:\n{text}");
    assert!(scene.is_animated(), "keyed scale, yet not animated:\n{text}");
    let (times, scales) = (&drawn.scale.times, &drawn.scale.values);
    let scale_at = |t: f64| -scene.field_at(t).value(Point3::ZERO);
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs());
    for (&t, s) in times.iter().zip(scales) {
        let got = scale_at(t);
        assert!(same(got, s[0]), "the scale at key time {t} is {got}, not the key's {}:\n{text}", s[0]);
    }
    let (first, last) = (scales[0][0], scales[scales.len() - 1][0]);
    let t0 = times[0];
    for t in [-1.0, f64::NEG_INFINITY, f64::NAN, 0.0, 0.5 * t0] {
        let got = scale_at(t);
        assert!(same(got, first), "the scale at t = {t} is {got}, not the first key's {first}:\n{text}");
    }
    for t in [1.0, 1.5, f64::INFINITY, 1e300] {
        let got = scale_at(t);
        assert!(same(got, last), "the scale at t = {t} is {got}, not the last key's {last}:\n{text}");
    }
    for (w, v) in times.windows(2).zip(scales.windows(2)) {
        let (lo, hi) = (v[0][0].min(v[1][0]), v[0][0].max(v[1][0]));
        let slack = 1e-9 * hi;
        for f in [0.25, 0.5, 0.75] {
            let t = w[0] + f * (w[1] - w[0]);
            let got = scale_at(t);
            assert!(
                got >= lo - slack && got <= hi + slack,
                "the scale at t = {t} is {got}, outside the keys' [{lo}, {hi}] around it:\n{text}"
            );
        }
    }
    // posing in place, through a run of times, gives what a fresh pose gives
    let mut posed = scene.field_at(0.0);
    let probe = Point3::new(0.3, -0.2, 0.5);
    for t in [0.9, 0.1, t0, 0.5, 1.0, 0.0] {
        scene.update_field(t, &mut posed);
        let fresh = scene.field_at(t);
        for p in [Point3::ZERO, probe] {
            assert_eq!(posed.value(p).to_bits(), fresh.value(p).to_bits(), "pose in place at t = {t}, at {p}");
        }
    }
    let loops = drawn.scale.ends_where_it_starts() && drawn.rotate.as_ref().is_none_or(KeyTrack::ends_where_it_starts);
    assert_eq!(scene.loops(), loops, "loops:\n{text}");
    check_frames(&scene, drawn.animation.map(|(frames, _)| frames as u32));
    Outcome::Accepted
}

/// Frame times run from 0 through [0, 1], by k / n for a loop and k / (n − 1) otherwise.
fn check_frames(scene: &Scene, frames: Option<u32>) {
    assert_eq!(scene.frames(), frames.unwrap_or(isotrace_scene::DEFAULT_FRAMES));
    for n in [1, 2, 7, scene.frames()] {
        let mut before = 0.0;
        for k in [0, 1, n / 2, n.saturating_sub(1)] {
            let k = k.min(n.saturating_sub(1));
            let t = scene.frame_time(k, n);
            assert!((0.0..=1.0).contains(&t) && t >= before, "frame {k} of {n} at t = {t}");
            before = t;
        }
        if n > 1 {
            let last = scene.frame_time(n - 1, n);
            let expected = if scene.loops() { f64::from(n - 1) / f64::from(n) } else { 1.0 };
            assert_eq!(last, expected, "the last of {n} frames");
        }
    }
}

/// A position: a plain vector, keys, an orbit, or (sometimes) a malformed table.
fn position(draw: &mut Draw<'_>) -> String {
    match draw.below(8) {
        0..=2 => toml_vector(draw.vector()),
        3 | 4 => KeyTrack::draw(draw, |d: &mut Draw<'_>| d.vector()).toml(),
        5 | 6 => {
            let turns = if draw.flag() { format!(", turns = {}", toml_number(draw.number())) } else { String::new() };
            format!(
                "{{ orbit = {}, semi_axes = [{}, {}]{turns} }}",
                toml_vector(draw.vector()),
                toml_vector(draw.vector()),
                toml_vector(draw.vector())
            )
        }
        _ => match draw.below(3) {
            0 => format!("{{ orbit = {}, keys = [] }}", toml_vector(draw.vector())),
            1 => format!("{{ orbit = {} }}", toml_vector(draw.vector())),
            _ => format!("{{ orbit = {}, semi_axes = [{}] }}", toml_vector(draw.vector()), toml_vector(draw.vector())),
        },
    }
}

/// A number: plain, keyed, or (sometimes) an orbit, which numbers may not have.
fn number(draw: &mut Draw<'_>, positive: bool) -> String {
    let one = |d: &mut Draw<'_>| [if positive { d.positive() } else { d.number() }];
    match draw.below(8) {
        0..=3 => toml_number(one(draw)[0]),
        4..=6 => KeyTrack::draw(draw, one).toml(),
        _ => format!("{{ orbit = {}, semi_axes = [[1, 0, 0], [0, 1, 0]] }}", toml_vector(draw.vector())),
    }
}

/// The blobby scene of the module page, as a file.
pub fn blobby_scene(draw: &mut Draw<'_>) -> String {
    let mut text = String::new();
    if draw.flag() {
        text += "[mesh]\nresolution = 8\nbounds = [[-4, -4, -4], [4, 4, 4]]\n\n";
    }
    text += "[nodes.blobs]\ntype = \"blobby\"\n";
    if draw.flag() {
        let kernels = isotrace_field::Kernel::NAMES;
        text += &format!("kernel = \"{}\"\n", kernels[usize::from(draw.below(kernels.len() as u8))]);
    }
    if draw.flag() {
        text += &format!("threshold = {}\n", toml_number(draw.positive()));
    }
    if draw.flag() {
        text += &format!("translate = {}\n", position(draw));
    }
    let balls: Vec<String> = (0..1 + draw.below(3))
        .map(|_| {
            let strength = if draw.flag() { format!(", strength = {}", number(draw, false)) } else { String::new() };
            format!("{{ center = {}, radius = {}{strength} }}", position(draw), number(draw, true))
        })
        .collect();
    text += &format!("balls = [\n    {},\n]\n", balls.join(",\n    "));
    let segments: Vec<String> = (0..draw.below(3))
        .map(|_| format!("{{ start = {}, end = {}, radius = {} }}", position(draw), position(draw), number(draw, true)))
        .collect();
    if !segments.is_empty() {
        text += &format!("segments = [\n    {},\n]\n", segments.join(",\n    "));
    }
    text
}

/// Parses the blobby scene and uses it at a few times.
pub fn check_blobby(text: &str) -> Outcome {
    match isotrace_scene::parse(text, "blobs.toml") {
        Ok(scene) => {
            for t in [0.0, 0.25, 0.6, 1.0] {
                let field = scene.field_at(t);
                crate::scene::probe(&field);
            }
            if scene.is_animated() {
                check_frames(&scene, None);
            }
            if let Err(e) = scene.bounds() {
                assert!(!e.to_string().is_empty());
            }
            Outcome::Accepted
        }
        Err(e) => Outcome::refused(e),
    }
}

/// Builds both scenes from `data` and checks them: `Accepted` when both were accepted, else the
/// messages of the refusals.
pub fn animation(data: &[u8]) -> Outcome {
    one_thread();
    let mut draw = Draw::new(data);
    let sphere = SphereScene::draw(&mut draw);
    let sphere_text = sphere.toml();
    let blobby_text = blobby_scene(&mut draw);
    if std::env::var_os("ISOTRACE_FUZZ_SHOW").is_some() {
        eprintln!("-- the sphere scene:\n{sphere_text}\n-- the blobby scene:\n{blobby_text}");
    }
    let outcomes = [
        bounded("animation (sphere)", sphere_text.len(), ANIMATION, || check_sphere(&sphere, &sphere_text)),
        bounded("animation (blobby)", blobby_text.len(), ANIMATION, || check_blobby(&blobby_text)),
    ];
    let refusals: Vec<String> = outcomes
        .into_iter()
        .filter_map(|o| match o {
            Outcome::Accepted => None,
            Outcome::Refused(m) => Some(m),
        })
        .collect();
    if refusals.is_empty() { Outcome::Accepted } else { Outcome::Refused(refusals.join("\n")) }.told("animation")
}
