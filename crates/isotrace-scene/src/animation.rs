//! Animated values: a number or a vector that changes with the animation's time t ∈ [0, 1], given
//! in a scene file as keyframes or as an orbit, and how they are read and evaluated.
//!
//! - **Keys** `{ keys = [[t₀, v₀], [t₁, v₁], ...], interpolate = "linear" | "smooth" }`: times in
//!   [0, 1], strictly increasing; the value is held before the first key and after the last.
//!   `"linear"` (the default) interpolates linearly between neighbouring keys. `"smooth"` is the
//!   monotone piecewise cubic Hermite interpolant of Fritsch and Butland (1984), itself a refinement
//!   of Fritsch and Carlson's "Monotone piecewise cubic interpolation" (SIAM J. Numer. Anal. 17,
//!   1980): slopes at the keys are weighted harmonic means of the neighbouring secants (zero where
//!   the data turn), so each component stays between the values of its two neighbouring keys. A
//!   radius that is positive at every key is therefore positive at every time. The first and the last
//!   key have slope zero (the motion eases in and out of the held values), except on a track that
//!   loops (keys at t = 0 and t = 1 with the same value), whose slope there is taken across the seam.
//! - **Orbit** `{ orbit = C, semi_axes = [a, b], turns = n }` (positions only):
//!   p(t) = C + a cos(2π n t) + b sin(2π n t), an ellipse (a circle when a ⊥ b and |a| = |b|).
//!
//! Tracks are generic over the number of components `N`: 1 for numbers, 3 for vectors.

use crate::SceneError;
use crate::error::Source;
use crate::reader::{TableReader, Value, array, describe, number, vec3};
use std::f64::consts::TAU;
use toml::de::DeValue;

/// How a keyframe track interpolates between its keys.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Interpolation {
    /// Straight lines between neighbouring keys.
    Linear,
    /// A monotone cubic through the keys (no overshoot, continuous velocity).
    Smooth,
}

impl Interpolation {
    const NAMES: [&'static str; 2] = ["linear", "smooth"];
}

/// Keyframes: strictly increasing times in [0, 1] and a value at each.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Keys<const N: usize> {
    times: Vec<f64>,
    values: Vec<[f64; N]>,
    /// dv/dt at each key, for [`Interpolation::Smooth`] (empty for linear).
    slopes: Vec<[f64; N]>,
    interpolation: Interpolation,
}

impl<const N: usize> Keys<N> {
    /// Keys at `times` (at least two, strictly increasing) with these values.
    pub(crate) fn new(times: Vec<f64>, values: Vec<[f64; N]>, interpolation: Interpolation) -> Self {
        debug_assert!(times.len() >= 2 && times.len() == values.len());
        let mut keys = Self { times, values, slopes: Vec::new(), interpolation };
        if interpolation == Interpolation::Smooth {
            keys.slopes = keys.monotone_slopes();
        }
        keys
    }

    /// True when the track has keys at 0 and 1 with equal values: its last frame leads into its first.
    fn is_closed(&self) -> bool {
        let n = self.times.len();
        self.times[0] == 0.0 && self.times[n - 1] == 1.0 && self.values[0] == self.values[n - 1]
    }

    /// Fritsch–Butland slopes: a weighted harmonic mean of the two neighbouring secants, zero where
    /// they differ in sign; zero at the ends, or across the seam for a closed track.
    fn monotone_slopes(&self) -> Vec<[f64; N]> {
        let (t, v) = (&self.times, &self.values);
        let n = t.len();
        let secant = |k: usize, c: usize| (v[k + 1][c] - v[k][c]) / (t[k + 1] - t[k]);
        // the slope at a key between a step of length h0 with secant d0 and one of h1 with d1
        let blend = |h0: f64, d0: f64, h1: f64, d1: f64| {
            if d0 * d1 <= 0.0 {
                return 0.0;
            }
            let (w0, w1) = (2.0 * h1 + h0, h1 + 2.0 * h0);
            (w0 + w1) / (w0 / d0 + w1 / d1)
        };
        let mut slopes = vec![[0.0; N]; n];
        for (k, slope) in slopes.iter_mut().enumerate().take(n - 1).skip(1) {
            for (c, s) in slope.iter_mut().enumerate() {
                *s = blend(t[k] - t[k - 1], secant(k - 1, c), t[k + 1] - t[k], secant(k, c));
            }
        }
        if self.is_closed() {
            let seam: [f64; N] =
                std::array::from_fn(|c| blend(t[n - 1] - t[n - 2], secant(n - 2, c), t[1] - t[0], secant(0, c)));
            slopes[0] = seam;
            slopes[n - 1] = seam;
        }
        slopes
    }

    /// The value at time `t` (held outside the keys' range).
    pub(crate) fn at(&self, t: f64) -> [f64; N] {
        let (times, values) = (&self.times, &self.values);
        let last = times.len() - 1;
        if t <= times[0] {
            return values[0];
        }
        if t >= times[last] {
            return values[last];
        }
        // the step [k, k + 1] holding t
        let k = times.partition_point(|&x| x <= t) - 1;
        let h = times[k + 1] - times[k];
        let s = (t - times[k]) / h;
        let (a, b) = (values[k], values[k + 1]);
        let mut out = [0.0; N];
        match self.interpolation {
            Interpolation::Linear => {
                for c in 0..N {
                    out[c] = a[c] + (b[c] - a[c]) * s;
                }
            }
            Interpolation::Smooth => {
                // cubic Hermite basis
                let (s2, s3) = (s * s, s * s * s);
                let (h00, h10, h01, h11) = (2.0 * s3 - 3.0 * s2 + 1.0, s3 - 2.0 * s2 + s, 3.0 * s2 - 2.0 * s3, s3 - s2);
                let (ma, mb) = (self.slopes[k], self.slopes[k + 1]);
                for c in 0..N {
                    out[c] = h00 * a[c] + h10 * h * ma[c] + h01 * b[c] + h11 * h * mb[c];
                }
            }
        }
        out
    }
}

/// A value over the animation: constant, keyframed, or an orbit.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Track<const N: usize> {
    /// The same value at every time.
    Still([f64; N]),
    /// Keyframes.
    Keys(Keys<N>),
    /// center + a cos(2π turns t) + b sin(2π turns t).
    Orbit {
        /// The center of the ellipse.
        center: [f64; N],
        /// Its two semi-axes (conjugate semi-diameters): where it is at t = 0 and a quarter turn on.
        semi_axes: [[f64; N]; 2],
        /// Turns over the animation (negative: the other way round).
        turns: f64,
    },
}

impl<const N: usize> Track<N> {
    /// The value at time `t` ∈ [0, 1].
    pub(crate) fn at(&self, t: f64) -> [f64; N] {
        match self {
            Track::Still(v) => *v,
            Track::Keys(keys) => keys.at(t),
            Track::Orbit { center, semi_axes: [a, b], turns } => {
                let (sin, cos) = (TAU * turns * t).sin_cos();
                std::array::from_fn(|c| center[c] + a[c] * cos + b[c] * sin)
            }
        }
    }

    /// True when the value never changes.
    pub(crate) fn is_still(&self) -> bool {
        matches!(self, Track::Still(_))
    }

    /// True when the value at t = 1 is the value at t = 0.
    pub(crate) fn loops(&self) -> bool {
        match self {
            Track::Still(_) => true,
            Track::Keys(keys) => keys.values[0] == keys.values[keys.values.len() - 1],
            Track::Orbit { turns, .. } => turns.fract() == 0.0,
        }
    }

    /// The times of the keys (none for still values and orbits).
    pub(crate) fn key_times(&self) -> &[f64] {
        match self {
            Track::Keys(keys) => &keys.times,
            _ => &[],
        }
    }

    /// The largest value of component `c` over the animation (for a number track: its maximum).
    /// Exact for keys, whose interpolants stay between neighbouring keys.
    pub(crate) fn max(&self, c: usize) -> f64 {
        match self {
            Track::Still(v) => v[c],
            Track::Keys(keys) => keys.values.iter().map(|v| v[c]).fold(f64::NEG_INFINITY, f64::max),
            Track::Orbit { center, semi_axes: [a, b], .. } => center[c] + a[c].hypot(b[c]),
        }
    }
}

impl Track<3> {
    /// The value at `t` as a vector.
    pub(crate) fn vector_at(&self, t: f64) -> glam::DVec3 {
        glam::DVec3::from_array(self.at(t))
    }
}

impl Track<1> {
    /// The value at `t` as a number.
    pub(crate) fn number_at(&self, t: f64) -> f64 {
        self.at(t)[0]
    }
}

/// What a track may be and how each of its values is checked.
pub(crate) struct TrackRules<'c, const N: usize> {
    /// Whether `orbit` is allowed (positions only).
    pub(crate) orbit: bool,
    /// A check of every value (the constant, or each key's), failing with a message.
    pub(crate) check: &'c dyn Fn([f64; N]) -> Result<(), String>,
}

impl<const N: usize> TrackRules<'_, N> {
    /// No check beyond finite numbers.
    pub(crate) fn any(orbit: bool) -> Self {
        TrackRules { orbit, check: &|_| Ok(()) }
    }
}

/// The keys a track's table may hold.
const KEY_TRACK_KEYS: [&str; 2] = ["keys", "interpolate"];
const ORBIT_TRACK_KEYS: [&str; 5] = ["keys", "interpolate", "orbit", "semi_axes", "turns"];

/// Reads one value of `N` components: a number for `N = 1`, `[x, y, z]` for `N = 3`.
fn plain<const N: usize>(src: &Source<'_>, name: &str, value: &Value<'_>) -> Result<[f64; N], SceneError> {
    let mut out = [0.0; N];
    match N {
        1 => out[0] = number(src, name, value)?,
        3 => out.copy_from_slice(&vec3(src, name, value)?.to_array()),
        _ => unreachable!("tracks have 1 or 3 components"),
    }
    Ok(out)
}

/// Reads the value of an animatable key `name`: a plain value, or a table of keys or an orbit.
pub(crate) fn track<const N: usize>(
    src: &Source<'_>,
    name: &str,
    value: &Value<'_>,
    rules: &TrackRules<'_, N>,
) -> Result<Track<N>, SceneError> {
    let checked = |v: [f64; N], at: &Value<'_>| (rules.check)(v).map(|()| v).map_err(|m| src.error(at.span(), m));
    let DeValue::Table(table) = value.get_ref() else {
        return Ok(Track::Still(checked(plain(src, name, value)?, value)?));
    };
    let allowed: &[&str] = if rules.orbit { &ORBIT_TRACK_KEYS } else { &KEY_TRACK_KEYS };
    if !rules.orbit
        && let Some(orbit) = table.get("orbit")
    {
        return Err(src.error(
            orbit.span(),
            format!(
                "{name} cannot orbit: orbits move positions (center, start, end, translate); give {name} keys instead"
            ),
        ));
    }
    let r = TableReader::new(src, table, value.span(), format!("the animation of {name}"), allowed)?;
    match (r.get("keys"), r.get("orbit")) {
        (Some(_), Some(orbit)) => {
            Err(src
                .error(orbit.span(), format!("the animation of {name} has both keys and an orbit; give one of them")))
        }
        (None, None) => {
            let hint = if rules.orbit { " or orbit = [x, y, z] with semi_axes" } else { "" };
            Err(r.error(format!("the animation of {name} needs keys = [[time, value], ...]{hint}")))
        }
        (Some(keys), None) => {
            for key in ["semi_axes", "turns"] {
                if r.get(key).is_some() {
                    return Err(r.error_at(key, format!("{key} belongs to an orbit, but {name} is given by keys")));
                }
            }
            keyframes(src, name, keys, &r, &checked)
        }
        (None, Some(orbit)) => {
            if r.get("interpolate").is_some() {
                return Err(r.error_at("interpolate", format!("interpolate belongs to keys, but {name} is an orbit")));
            }
            let center = plain(src, &format!("the orbit's center of {name}"), orbit)?;
            let Some(axes_value) = r.get("semi_axes") else {
                return Err(r.error(format!(
                    "the orbit of {name} is missing the required key \"semi_axes\" = [[ax, ay, az], [bx, by, bz]] \
                     (where it is at t = 0, and a quarter turn later, relative to the center)"
                )));
            };
            let axes = array(src, "semi_axes", axes_value)?;
            if axes.len() != 2 {
                return Err(src.error(
                    axes_value.span(),
                    format!(
                        "semi_axes must be two vectors [[ax, ay, az], [bx, by, bz]], got {}",
                        describe(axes_value.get_ref())
                    ),
                ));
            }
            let semi_axes = [plain(src, "semi_axes[0]", &axes[0])?, plain(src, "semi_axes[1]", &axes[1])?];
            let turns = r.optional_f64("turns")?.unwrap_or(1.0);
            if turns == 0.0 {
                return Err(r.error_at("turns", format!("turns must not be 0 (then {name} would not move)")));
            }
            Ok(Track::Orbit { center, semi_axes, turns })
        }
    }
}

/// A value of a track, checked by [`TrackRules::check`] and placed at its text when it fails.
type Checked<'c, const N: usize> = dyn Fn([f64; N], &Value<'_>) -> Result<[f64; N], SceneError> + 'c;

/// `keys = [[t, v], ...]` and `interpolate`.
fn keyframes<const N: usize>(
    src: &Source<'_>,
    name: &str,
    keys_value: &Value<'_>,
    r: &TableReader<'_, '_>,
    checked: &Checked<'_, N>,
) -> Result<Track<N>, SceneError> {
    let example = if N == 1 { "[0.5, 2]" } else { "[0.5, [1, 0, 0]]" };
    let items = array(src, "keys", keys_value)?;
    if items.len() < 2 {
        return Err(src.error(
            keys_value.span(),
            format!(
                "keys of {name} must hold at least 2 keys [time, value], got {}; for a value that does not change, \
                 write the value itself",
                items.len()
            ),
        ));
    }
    let (mut times, mut values) = (Vec::with_capacity(items.len()), Vec::with_capacity(items.len()));
    for (i, item) in items.iter().enumerate() {
        let pair = match item.get_ref() {
            DeValue::Array(pair) if pair.len() == 2 => pair,
            other => {
                return Err(src.error(
                    item.span(),
                    format!("key {} of {name} must be [time, value], e.g. {example}, got {}", i + 1, describe(other)),
                ));
            }
        };
        let t = number(src, &format!("the time of key {} of {name}", i + 1), &pair[0])?;
        if !(0.0..=1.0).contains(&t) {
            return Err(src.error(
                pair[0].span(),
                format!("key times must be between 0 and 1 (the start and the end of the animation), got {t}"),
            ));
        }
        if let Some(&before) = times.last()
            && t <= before
        {
            return Err(src.error(
                pair[0].span(),
                format!("key times must increase, but key {} of {name} at t = {t} follows t = {before}", i + 1),
            ));
        }
        times.push(t);
        values.push(checked(plain(src, &format!("key {} of {name}", i + 1), &pair[1])?, &pair[1])?);
    }
    let interpolation = match r.optional_str("interpolate")? {
        None => Interpolation::Linear,
        Some(("linear", _)) => Interpolation::Linear,
        Some(("smooth", _)) => Interpolation::Smooth,
        Some((other, span)) => {
            return Err(src.error(
                span,
                format!(
                    "unknown interpolation \"{other}\"{}; expected one of: {}",
                    crate::reader::did_you_mean(other, Interpolation::NAMES),
                    Interpolation::NAMES.join(", ")
                ),
            ));
        }
    };
    Ok(Track::Keys(Keys::new(times, values, interpolation)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use toml::de::DeTable;

    fn parse_track<const N: usize>(text: &str, rules: &TrackRules<'_, N>) -> Result<Track<N>, SceneError> {
        let src = Source::new("a.toml", text);
        let doc = DeTable::parse(text).unwrap();
        track(&src, "v", doc.get_ref().get("v").unwrap(), rules)
    }

    fn keys(values: &[(f64, f64)], interpolation: Interpolation) -> Keys<1> {
        Keys::new(values.iter().map(|v| v.0).collect(), values.iter().map(|v| [v.1]).collect(), interpolation)
    }

    #[test]
    fn linear_keys_interpolate_and_hold() {
        let k = keys(&[(0.2, 1.0), (0.6, 3.0), (1.0, 2.0)], Interpolation::Linear);
        assert_eq!(k.at(0.0), [1.0]);
        assert_eq!(k.at(0.2), [1.0]);
        assert!((k.at(0.4)[0] - 2.0).abs() < 1e-12);
        assert_eq!(k.at(0.6), [3.0]);
        assert!((k.at(0.8)[0] - 2.5).abs() < 1e-12);
        assert_eq!(k.at(1.0), [2.0]);
    }

    #[test]
    fn smooth_keys_pass_through_the_keys_without_overshoot() {
        let data = [(0.0, 1.0), (0.3, 4.0), (0.5, 4.2), (0.7, 0.5), (1.0, 0.6)];
        let k = keys(&data, Interpolation::Smooth);
        for &(t, v) in &data {
            assert!((k.at(t)[0] - v).abs() < 1e-12, "at {t}");
        }
        for w in data.windows(2) {
            let (lo, hi) = (w[0].1.min(w[1].1), w[0].1.max(w[1].1));
            for i in 0..=100 {
                let t = w[0].0 + (w[1].0 - w[0].0) * f64::from(i) / 100.0;
                let v = k.at(t)[0];
                assert!(v >= lo - 1e-12 && v <= hi + 1e-12, "{v} at {t} leaves [{lo}, {hi}]");
            }
        }
        // continuous velocity: the one-sided difference quotients agree at an interior key
        let e = 1e-6;
        let (left, right) = ((k.at(0.3)[0] - k.at(0.3 - e)[0]) / e, (k.at(0.3 + e)[0] - k.at(0.3)[0]) / e);
        assert!((left - right).abs() < 1e-3 * left.abs().max(1.0), "{left} vs {right}");
        // eases in and out at the ends of an open track
        assert!((k.at(e)[0] - 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_closed_smooth_track_is_smooth_across_the_seam() {
        let k = keys(&[(0.0, 0.0), (0.25, 1.0), (0.75, -1.0), (1.0, 0.0)], Interpolation::Smooth);
        let e = 1e-6;
        let (start, end) = ((k.at(e)[0] - k.at(0.0)[0]) / e, (k.at(1.0)[0] - k.at(1.0 - e)[0]) / e);
        assert!(start > 1.0 && (start - end).abs() < 1e-3 * start, "{start} vs {end}");
    }

    #[test]
    fn orbits_are_ellipses() {
        let o: Track<3> =
            Track::Orbit { center: [1.0, 0.0, 0.0], semi_axes: [[2.0, 0.0, 0.0], [0.0, 1.0, 0.0]], turns: 1.0 };
        let close = |a: [f64; 3], b: [f64; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        assert!(close(o.at(0.0), [3.0, 0.0, 0.0]));
        assert!(close(o.at(0.25), [1.0, 1.0, 0.0]));
        assert!(close(o.at(0.5), [-1.0, 0.0, 0.0]));
        assert!(close(o.at(1.0), o.at(0.0)) && o.loops());
        assert_eq!(o.max(0), 3.0);
        let half = Track::<3>::Orbit { center: [0.0; 3], semi_axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], turns: 0.5 };
        assert!(!half.loops());
    }

    #[test]
    fn parsing_tracks() {
        let any = TrackRules::<3>::any(true);
        assert_eq!(parse_track("v = [1, 2, 3]", &any).unwrap(), Track::Still([1.0, 2.0, 3.0]));
        let t = parse_track("v = { keys = [[0, [0, 0, 0]], [1, [2, 0, 0]]], interpolate = \"smooth\" }", &any).unwrap();
        assert_eq!(t.key_times(), [0.0, 1.0]);
        assert!((t.at(0.5)[0] - 1.0).abs() < 1e-12);
        let t = parse_track("v = { orbit = [0, 0, 0], semi_axes = [[1, 0, 0], [0, 1, 0]], turns = 2 }", &any).unwrap();
        assert!((t.at(0.125)[1] - 1.0).abs() < 1e-12);
        let n = parse_track::<1>("v = { keys = [[0, 1], [0.5, 2]] }", &TrackRules::any(false)).unwrap();
        assert_eq!(n.number_at(0.75), 2.0);
    }

    #[test]
    fn track_errors_point_at_the_problem() {
        let any = TrackRules::<3>::any(true);
        let e = |text: &str| {
            let e = parse_track(text, &any).unwrap_err();
            (e.line, e.column, e.message)
        };
        let (l, c, m) = e("v = { keys = [[0, [0, 0, 0]], [1.5, [1, 0, 0]]] }");
        assert_eq!((l, c), (1, 32));
        assert!(m.starts_with("key times must be between 0 and 1"), "{m}");
        let (_, c, m) = e("v = { keys = [[0.5, [0, 0, 0]], [0.5, [1, 0, 0]]] }");
        assert_eq!(c, 34);
        assert_eq!(m, "key times must increase, but key 2 of v at t = 0.5 follows t = 0.5");
        let (_, c, m) = e("v = { keys = [[0, [0, 0, 0]], [1, [1, 0]]] }");
        assert_eq!(c, 35);
        assert_eq!(m, "key 2 of v must be an array of 3 numbers [x, y, z], got 2 elements");
        let (_, _, m) = e("v = { keys = [[0, [0, 0, 0]]] }");
        assert!(m.starts_with("keys of v must hold at least 2 keys"), "{m}");
        let (_, _, m) = e("v = { keys = [[0, [0, 0, 0]], [1, [0, 0, 0]]], interpolate = \"smoth\" }");
        assert!(m.starts_with("unknown interpolation \"smoth\" (did you mean \"smooth\"?)"), "{m}");
        let (_, _, m) = e("v = { orbit = [0, 0, 0] }");
        assert!(m.contains("missing the required key \"semi_axes\""), "{m}");
        let (_, _, m) = e("v = { orbit = [0, 0, 0], semi_axes = [[1, 0, 0]] }");
        assert!(m.starts_with("semi_axes must be two vectors"), "{m}");
        let (_, _, m) = e("v = { kees = 1 }");
        assert!(m.starts_with("unknown key \"kees\" (did you mean \"keys\"?) in the animation of v"), "{m}");
        let (_, _, m) = e("v = { }");
        assert!(m.contains("needs keys"), "{m}");
        let e =
            parse_track::<3>("v = { orbit = [0, 0, 0], semi_axes = [[1, 0, 0], [0, 1, 0]] }", &TrackRules::any(false));
        assert!(e.unwrap_err().message.starts_with("v cannot orbit"));
        let positive = TrackRules::<1> {
            orbit: false,
            check: &|v| if v[0] > 0.0 { Ok(()) } else { Err("must be positive".into()) },
        };
        let e = parse_track("v = { keys = [[0, 1], [1, -2]] }", &positive).unwrap_err();
        assert_eq!((e.column, e.message.as_str()), (27, "must be positive"));
    }
}
