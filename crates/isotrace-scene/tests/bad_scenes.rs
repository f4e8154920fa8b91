//! Every file in `tests/bad-scenes/` is a malformed scene whose first line says where the error
//! must be and what its message must contain: `# expect: LINE:COLUMN: substring of the message`.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

/// (line, column, message substring) from the first line of a bad scene.
fn expectation(path: &Path, text: &str) -> (usize, usize, String) {
    let first = text.lines().next().unwrap_or_default();
    let rest = first
        .strip_prefix("# expect: ")
        .unwrap_or_else(|| panic!("{}: the first line must be `# expect: LINE:COLUMN: message`", path.display()));
    let mut parts = rest.splitn(3, ':');
    let mut number = || -> usize {
        parts
            .next()
            .and_then(|s| s.trim().parse().ok())
            .unwrap_or_else(|| panic!("{}: bad `# expect` line", path.display()))
    };
    let (line, column) = (number(), number());
    let message = parts.next().unwrap_or_default().trim().to_owned();
    assert!(!message.is_empty(), "{}: the `# expect` line has no message", path.display());
    (line, column, message)
}

fn bad_scenes() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad-scenes");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("tests/bad-scenes exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn every_bad_scene_fails_where_and_how_it_says() {
    let files = bad_scenes();
    assert!(files.len() >= 15, "only {} bad scenes", files.len());
    let mut failures = Vec::new();
    for path in &files {
        let text = std::fs::read_to_string(path).unwrap();
        let (line, column, message) = expectation(path, &text);
        let result = catch_unwind(AssertUnwindSafe(|| isotrace_scene::load(path)));
        match result {
            Err(_) => failures.push(format!("{}: the parser panicked", path.display())),
            Ok(Ok(_)) => failures.push(format!("{}: parsed without error", path.display())),
            Ok(Err(e)) => {
                let ok = e.line == line && e.column == column && e.message.contains(&message);
                if !ok {
                    failures.push(format!("{}: expected {line}:{column}: {message}\n     got {e}", path.display()));
                }
                // the display form is what the CLI prints
                assert_eq!(e.to_string(), format!("{}:{}:{}: {}", path.display(), e.line, e.column, e.message));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} bad scenes misbehaved:\n{}",
        failures.len(),
        files.len(),
        failures.join("\n")
    );
}

#[test]
fn a_missing_file_is_an_io_error() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad-scenes/does-not-exist.toml");
    let e = isotrace_scene::load(&path).unwrap_err();
    assert_eq!((e.line, e.column), (0, 0));
    assert!(e.message.starts_with("could not read the scene file"), "{e}");
    assert!(e.to_string().starts_with(&path.display().to_string()));
}

#[test]
fn garbage_never_panics() {
    // truncations of every bad and good scene: each must give an Ok or an Err, never a panic
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    let mut files = bad_scenes();
    files.extend(std::fs::read_dir(root).unwrap().map(|e| e.unwrap().path()));
    for path in files {
        let text = std::fs::read_to_string(&path).unwrap();
        for cut in (0..text.len()).step_by(7).filter(|&c| text.is_char_boundary(c)) {
            let piece = &text[..cut];
            let r = catch_unwind(|| isotrace_scene::parse(piece, "cut.toml").map(|s| s.bounds()));
            assert!(r.is_ok(), "{} cut at {cut} panicked", path.display());
        }
    }
}
