//! The error type of scene files, and the map from byte offsets to lines and columns.

use std::fmt;
use std::ops::Range;

/// An error in a scene file, with its position.
///
/// Displayed as `file:line:column: message`, the form compilers use and editors can jump to.
/// `line` and `column` are 1-based; the column counts characters (not bytes) from the start of the
/// line. Errors that belong to no place in the text (the file could not be read, a scene's bounds
/// cannot be computed) have `line == 0` and `column == 0` and display as `file: message`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{}", self.render())]
pub struct SceneError {
    /// The file name as given to [`crate::parse`] or [`crate::load`] (for a built-in scene,
    /// `builtin:NAME`).
    pub file: String,
    /// The 1-based line, or 0 when the error has no position.
    pub line: usize,
    /// The 1-based column in characters, or 0 when the error has no position.
    pub column: usize,
    /// What is wrong, and what was expected.
    pub message: String,
}

impl SceneError {
    /// An error without a position in the text (I/O errors, errors about the scene as a whole).
    pub fn unpositioned(file: impl Into<String>, message: impl Into<String>) -> Self {
        Self { file: file.into(), line: 0, column: 0, message: message.into() }
    }

    fn render(&self) -> String {
        if self.line == 0 {
            format!("{}: {}", self.file, self.message)
        } else {
            format!("{}:{}:{}: {}", self.file, self.line, self.column, self.message)
        }
    }
}

/// The text being parsed and its file name: turns byte spans into positioned errors.
#[derive(Clone, Copy)]
pub(crate) struct Source<'a> {
    pub(crate) file: &'a str,
    pub(crate) text: &'a str,
}

impl fmt::Debug for Source<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Source").field("file", &self.file).finish_non_exhaustive()
    }
}

impl<'a> Source<'a> {
    pub(crate) fn new(file: &'a str, text: &'a str) -> Self {
        Self { file, text }
    }

    /// The 1-based (line, column in characters) of the byte offset (clamped to the text, and
    /// moved back to a character boundary).
    pub(crate) fn position(&self, offset: usize) -> (usize, usize) {
        let mut offset = offset.min(self.text.len());
        while !self.text.is_char_boundary(offset) {
            offset -= 1;
        }
        let before = &self.text[..offset];
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let line = before.matches('\n').count() + 1;
        let column = before[line_start..].chars().count() + 1;
        (line, column)
    }

    /// An error at the start of `span`.
    pub(crate) fn error(&self, span: Range<usize>, message: impl Into<String>) -> SceneError {
        let (line, column) = self.position(span.start);
        SceneError { file: self.file.to_owned(), line, column, message: message.into() }
    }

    /// The text of `span` (empty when the span is out of range).
    pub(crate) fn slice(&self, span: Range<usize>) -> &'a str {
        self.text.get(span).unwrap_or("")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_are_one_based_and_count_characters() {
        let s = Source::new("f.toml", "ab\ncdé = 1\n\nx");
        assert_eq!(s.position(0), (1, 1));
        assert_eq!(s.position(2), (1, 3));
        assert_eq!(s.position(3), (2, 1));
        // 'é' is two bytes but one column
        assert_eq!(s.position(3 + 2 + 2), (2, 4));
        assert_eq!(s.position(s.text.len() - 1), (4, 1));
        assert_eq!(s.position(10_000), (4, 2));
    }

    #[test]
    fn display_forms() {
        let e = Source::new("a.toml", "x\ny").error(2..3, "bad");
        assert_eq!(e.to_string(), "a.toml:2:1: bad");
        assert_eq!(SceneError::unpositioned("a.toml", "gone").to_string(), "a.toml: gone");
    }
}
