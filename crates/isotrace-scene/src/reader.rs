//! Reading values out of a parsed TOML tree, with positioned errors.
//!
//! [`TableReader`] wraps one table: it rejects unknown keys up front (so that a misspelled key is
//! reported as unknown, with a suggestion, rather than as a missing required key), then hands out
//! typed values. Every error it makes points at the offending key or value, or at the table's
//! header when a required key is missing.

use crate::SceneError;
use crate::error::Source;
use glam::DVec3;
use std::ops::Range;
use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// A value of the parsed tree with its byte span.
pub(crate) type Value<'a> = Spanned<DeValue<'a>>;

/// A string of the parsed tree (a name) with the byte span of its value.
pub(crate) type Named<'a> = (&'a str, Range<usize>);

/// "a string", "an integer", ...: what a value is, for error messages.
pub(crate) fn describe(value: &DeValue<'_>) -> String {
    match value {
        DeValue::String(s) => format!("the string \"{s}\""),
        DeValue::Integer(i) => format!("the integer {i}"),
        DeValue::Float(f) => format!("the float {f}"),
        DeValue::Boolean(b) => format!("the boolean {b}"),
        DeValue::Datetime(_) => "a date-time".into(),
        DeValue::Array(a) => format!("an array of {} element{}", a.len(), if a.len() == 1 { "" } else { "s" }),
        DeValue::Table(_) => "a table".into(),
    }
}

/// The edit distance between two strings, in characters: insertions, deletions, substitutions
/// and transpositions of neighbours each cost 1 (optimal string alignment), so "prat" is 1 from
/// "part".
fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    // d[i][j]: distance between a[..i] and b[..j]
    let mut d = vec![vec![0usize; b.len() + 1]; a.len() + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for (j, cell) in d[0].iter_mut().enumerate() {
        *cell = j;
    }
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut best = (d[i - 1][j] + 1).min(d[i][j - 1] + 1).min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                best = best.min(d[i - 2][j - 2] + 1);
            }
            d[i][j] = best;
        }
    }
    d[a.len()][b.len()]
}

/// The candidate closest to `word`, when it is close enough to be a plausible typo.
pub(crate) fn suggest<'c>(word: &str, candidates: impl IntoIterator<Item = &'c str>) -> Option<&'c str> {
    let limit = (word.chars().count() / 3).max(1);
    candidates
        .into_iter()
        .map(|c| (edit_distance(word, c), c))
        .filter(|&(d, _)| d <= limit)
        .min_by_key(|&(d, _)| d)
        .map(|(_, c)| c)
}

/// ` (did you mean "x"?)` or nothing.
pub(crate) fn did_you_mean<'c>(word: &str, candidates: impl IntoIterator<Item = &'c str>) -> String {
    suggest(word, candidates).map(|s| format!(" (did you mean \"{s}\"?)")).unwrap_or_default()
}

/// A value as a number: integers are accepted, NaN and infinities are refused.
pub(crate) fn number(src: &Source<'_>, name: &str, value: &Value<'_>) -> Result<f64, SceneError> {
    let x = match value.get_ref() {
        DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix())
            .map(|i| i as f64)
            .map_err(|_| src.error(value.span(), format!("{name}: the integer {i} is out of range")))?,
        DeValue::Float(f) => {
            let x: f64 = f
                .as_str()
                .parse()
                .map_err(|_| src.error(value.span(), format!("{name}: cannot read the number {f}")))?;
            if !x.is_finite() {
                return Err(src.error(value.span(), format!("{name} must be a finite number, got {f}")));
            }
            x
        }
        other => {
            return Err(not_animatable(src, name, value).unwrap_or_else(|| {
                src.error(value.span(), format!("{name} must be a number, got {}", describe(other)))
            }));
        }
    };
    Ok(x)
}

/// The keys that may be animated, for messages.
pub(crate) const ANIMATABLE: &str = "a ball's center, a segment's start and end, a primitive's radius and strength, \
                                     and any node's translate, rotate and scale";

/// For a table of keys or an orbit given to a key that cannot change over time: the error saying so.
fn not_animatable(src: &Source<'_>, name: &str, value: &Value<'_>) -> Option<SceneError> {
    let DeValue::Table(t) = value.get_ref() else { return None };
    (t.get("keys").is_some() || t.get("orbit").is_some()).then(|| {
        src.error(
            value.span(),
            format!(
                "{name} cannot be animated; keys and orbits may be given to {ANIMATABLE} \
                 (see docs/scene-format.md#animation)"
            ),
        )
    })
}

/// A value as an integer (floats are refused, even integral ones).
pub(crate) fn integer(src: &Source<'_>, name: &str, value: &Value<'_>) -> Result<i64, SceneError> {
    match value.get_ref() {
        DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix())
            .map_err(|_| src.error(value.span(), format!("{name}: the integer {i} is out of range"))),
        other => Err(src.error(value.span(), format!("{name} must be an integer, got {}", describe(other)))),
    }
}

/// A value as a string.
pub(crate) fn string<'a>(src: &Source<'_>, name: &str, value: &'a Value<'_>) -> Result<&'a str, SceneError> {
    match value.get_ref() {
        DeValue::String(s) => Ok(s),
        other => Err(src.error(value.span(), format!("{name} must be a string, got {}", describe(other)))),
    }
}

/// A value as an array.
pub(crate) fn array<'a, 'i>(src: &Source<'_>, name: &str, value: &'a Value<'i>) -> Result<&'a [Value<'i>], SceneError> {
    match value.get_ref() {
        DeValue::Array(a) => Ok(a),
        other => Err(src.error(value.span(), format!("{name} must be an array, got {}", describe(other)))),
    }
}

/// A value as a table.
pub(crate) fn table<'a, 'i>(src: &Source<'_>, name: &str, value: &'a Value<'i>) -> Result<&'a DeTable<'i>, SceneError> {
    match value.get_ref() {
        DeValue::Table(t) => Ok(t),
        other => Err(src.error(value.span(), format!("{name} must be a table, got {}", describe(other)))),
    }
}

/// A value as a 3-vector `[x, y, z]` of finite numbers.
pub(crate) fn vec3(src: &Source<'_>, name: &str, value: &Value<'_>) -> Result<DVec3, SceneError> {
    let items = match value.get_ref() {
        DeValue::Array(a) => a,
        other => {
            if let Some(e) = not_animatable(src, name, value) {
                return Err(e);
            }
            return Err(src.error(
                value.span(),
                format!("{name} must be an array of 3 numbers [x, y, z], got {}", describe(other)),
            ));
        }
    };
    if items.len() != 3 {
        return Err(src.error(
            value.span(),
            format!(
                "{name} must be an array of 3 numbers [x, y, z], got {} element{}",
                items.len(),
                if items.len() == 1 { "" } else { "s" }
            ),
        ));
    }
    let mut v = [0.0; 3];
    for (out, (item, axis)) in v.iter_mut().zip(items.iter().zip(["x", "y", "z"])) {
        *out = number(src, &format!("{name}.{axis}"), item)?;
    }
    Ok(DVec3::from_array(v))
}

/// One table of the tree, with the keys it may hold.
#[derive(Debug)]
pub(crate) struct TableReader<'a, 'i> {
    src: &'a Source<'a>,
    table: &'a DeTable<'i>,
    span: Range<usize>,
    what: String,
}

impl<'a, 'i> TableReader<'a, 'i> {
    /// A reader for `table` (whose header or inline braces are at `span`), described as `what` in
    /// messages ("node \"plate\""). Fails on the first key (in text order) not in `allowed`.
    pub(crate) fn new(
        src: &'a Source<'a>,
        table: &'a DeTable<'i>,
        span: Range<usize>,
        what: impl Into<String>,
        allowed: &[&str],
    ) -> Result<Self, SceneError> {
        let reader = Self { src, table, span, what: what.into() };
        let mut keys: Vec<_> = table.iter().map(|(k, _)| k).collect();
        keys.sort_by_key(|k| k.span().start);
        if let Some(key) = keys.into_iter().find(|k| !allowed.contains(&&**k.get_ref())) {
            let name: &str = key.get_ref();
            return Err(src.error(
                key.span(),
                format!(
                    "unknown key \"{name}\"{} in {}; expected one of: {}",
                    did_you_mean(name, allowed.iter().copied()),
                    reader.what,
                    allowed.join(", ")
                ),
            ));
        }
        Ok(reader)
    }

    /// The span of the table's header or braces.
    pub(crate) fn span(&self) -> Range<usize> {
        self.span.clone()
    }

    /// The source, for errors of values handed out.
    pub(crate) fn source(&self) -> &'a Source<'a> {
        self.src
    }

    /// The raw value of `key`.
    pub(crate) fn get(&self, key: &str) -> Option<&'a Value<'i>> {
        self.table.get(key)
    }

    /// An error about `key`: at its value when present, else at the table.
    pub(crate) fn error_at(&self, key: &str, message: impl Into<String>) -> SceneError {
        let span = self.get(key).map_or(self.span(), |v| v.span());
        self.src.error(span, message)
    }

    /// An error at the table's header.
    pub(crate) fn error(&self, message: impl Into<String>) -> SceneError {
        self.src.error(self.span(), message)
    }

    /// A required key, read by `read` (the error names the table when the key is missing).
    pub(crate) fn required<T>(
        &self,
        key: &str,
        read: impl FnOnce(&'a Value<'i>) -> Result<T, SceneError>,
    ) -> Result<T, SceneError> {
        match self.get(key) {
            Some(v) => read(v),
            None => Err(self.error(format!("{} is missing the required key \"{key}\"", self.what))),
        }
    }

    fn optional<T>(
        &self,
        key: &str,
        read: impl FnOnce(&'a Value<'i>) -> Result<T, SceneError>,
    ) -> Result<Option<T>, SceneError> {
        self.get(key).map(read).transpose()
    }

    /// A required number (integers accepted).
    pub(crate) fn required_f64(&self, key: &str) -> Result<f64, SceneError> {
        self.required(key, |v| number(self.src, key, v))
    }

    /// An optional number (integers accepted).
    pub(crate) fn optional_f64(&self, key: &str) -> Result<Option<f64>, SceneError> {
        self.optional(key, |v| number(self.src, key, v))
    }

    /// An optional integer.
    pub(crate) fn optional_i64(&self, key: &str) -> Result<Option<i64>, SceneError> {
        self.optional(key, |v| integer(self.src, key, v))
    }

    /// A required `[x, y, z]`.
    pub(crate) fn required_vec3(&self, key: &str) -> Result<DVec3, SceneError> {
        self.required(key, |v| vec3(self.src, key, v))
    }

    /// A required string, with its span.
    pub(crate) fn required_str(&self, key: &str) -> Result<Named<'a>, SceneError> {
        self.required(key, |v| Ok((string(self.src, key, v)?, v.span())))
    }

    /// An optional string, with its span.
    pub(crate) fn optional_str(&self, key: &str) -> Result<Option<Named<'a>>, SceneError> {
        self.optional(key, |v| Ok((string(self.src, key, v)?, v.span())))
    }

    /// An optional array.
    pub(crate) fn optional_array(&self, key: &str) -> Result<Option<&'a [Value<'i>]>, SceneError> {
        self.optional(key, |v| array(self.src, key, v))
    }

    /// A required array of strings with their spans, and the span of the array.
    pub(crate) fn required_str_list(&self, key: &str) -> Result<(Vec<Named<'a>>, Range<usize>), SceneError> {
        self.required(key, |v| {
            let items = array(self.src, key, v)?;
            let names = items
                .iter()
                .map(|item| Ok((string(self.src, &format!("each element of {key}"), item)?, item.span())))
                .collect::<Result<_, SceneError>>()?;
            Ok((names, v.span()))
        })
    }

    /// An optional sub-table, as a reader with its own allowed keys.
    pub(crate) fn optional_table(
        &self,
        key: &str,
        what: impl Into<String>,
        allowed: &[&str],
    ) -> Result<Option<TableReader<'a, 'i>>, SceneError> {
        self.optional(key, |v| TableReader::new(self.src, table(self.src, key, v)?, v.span(), what, allowed))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with_table<R>(text: &str, f: impl FnOnce(&TableReader<'_, '_>) -> R) -> R {
        let src = Source::new("t.toml", text);
        let doc = DeTable::parse(text).unwrap();
        let reader = TableReader::new(&src, doc.get_ref(), 0..0, "the test table", &["a", "b", "v", "s", "n"]).unwrap();
        f(&reader)
    }

    #[test]
    fn numbers_accept_integers_and_refuse_nan() {
        with_table("a = 3\nb = 2.5\nv = nan\ns = 0x10", |r| {
            assert_eq!(r.required_f64("a").unwrap(), 3.0);
            assert_eq!(r.optional_f64("b").unwrap(), Some(2.5));
            assert_eq!(r.required_f64("s").unwrap(), 16.0);
            assert_eq!(r.optional_f64("n").unwrap(), None);
            let e = r.required_f64("v").unwrap_err();
            assert_eq!((e.line, e.column), (3, 5));
            assert_eq!(e.message, "v must be a finite number, got nan");
            let e = r.required_f64("n").unwrap_err();
            assert_eq!(e.message, "the test table is missing the required key \"n\"");
            assert_eq!(r.optional_i64("b").unwrap_err().message, "b must be an integer, got the float 2.5");
        });
        with_table("a = -inf", |r| {
            assert_eq!(r.required_f64("a").unwrap_err().message, "a must be a finite number, got -inf");
        });
    }

    #[test]
    fn vectors_check_length_and_elements() {
        with_table("a = [1, 2.5, -3]\nb = [1, 2]\nv = [1, \"x\", 3]\ns = 4", |r| {
            assert_eq!(r.required_vec3("a").unwrap(), DVec3::new(1.0, 2.5, -3.0));
            let e = r.required_vec3("b").unwrap_err();
            assert_eq!((e.line, e.column), (2, 5));
            assert!(e.message.contains("got 2 elements"), "{}", e.message);
            let e = r.required_vec3("v").unwrap_err();
            assert_eq!((e.line, e.column), (3, 9));
            assert_eq!(e.message, "v.y must be a number, got the string \"x\"");
            assert!(vec3(r.source(), "s", r.get("s").unwrap()).unwrap_err().message.contains("got the integer 4"));
        });
    }

    #[test]
    fn unknown_keys_are_refused_with_a_suggestion() {
        let text = "radius = 1\nradus = 2\n";
        let src = Source::new("t.toml", text);
        let doc = DeTable::parse(text).unwrap();
        let e = TableReader::new(&src, doc.get_ref(), 0..0, "ball 1", &["center", "radius"]).unwrap_err();
        assert_eq!((e.line, e.column), (2, 1));
        assert_eq!(
            e.message,
            "unknown key \"radus\" (did you mean \"radius\"?) in ball 1; expected one of: center, radius"
        );
    }

    #[test]
    fn strings_and_lists() {
        with_table("a = \"x\"\nb = [\"p\", \"q\"]\nv = [\"p\", 1]", |r| {
            assert_eq!(r.required_str("a").unwrap().0, "x");
            let (names, _) = r.required_str_list("b").unwrap();
            assert_eq!(names.iter().map(|n| n.0).collect::<Vec<_>>(), ["p", "q"]);
            let e = r.required_str_list("v").unwrap_err();
            assert_eq!((e.line, e.column), (3, 11));
            assert_eq!(r.required_str("b").unwrap_err().message, "b must be a string, got an array of 2 elements");
        });
    }

    #[test]
    fn suggestions() {
        assert_eq!(suggest("metabal", ["blinn", "metaball", "soft"]), Some("metaball"));
        assert_eq!(suggest("zzz", ["blinn", "metaball", "soft"]), None);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("prat", "part"), 1);
        assert_eq!(edit_distance("", "abc"), 3);
    }
}
