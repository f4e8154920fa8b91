//! The committed seed corpus (`fuzz/corpus/<target>/seed-*`, written by `fuzz/make_seeds.py`)
//! through the targets' own functions: each `seed-ok-*` file is accepted and each `seed-err-*`
//! file refused, and none breaks a target's contract; so the seeds start the fuzzer from inputs
//! that reach deep into the readers, and the targets accept what they should.

use isotrace_fuzz::{Outcome, animation, mesh, render_files, scene};
use isotrace_mesh::Format;
use std::path::{Path, PathBuf};

fn run(target: &str, data: &[u8]) -> Outcome {
    match target {
        "scene" => scene::scene(data),
        "animation" => animation::animation(data),
        "ply_ascii" | "ply_binary" => mesh::read(data, Format::Ply, mesh::PLY),
        "obj" => mesh::read(data, Format::Obj, mesh::OBJ),
        "stl_ascii" | "stl_binary" => mesh::read(data, Format::Stl, mesh::STL),
        "glb" => mesh::read(data, Format::Glb, mesh::GLB),
        "npy" => render_files::npy(data),
        "checkpoint" => render_files::checkpoint(data),
        other => panic!("no target {other}"),
    }
}

fn seeds(target: &str) -> Vec<PathBuf> {
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus").join(target);
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&folder)
        .unwrap_or_else(|e| panic!("{}: {e}", folder.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with("seed-"))
        .collect();
    paths.sort();
    paths
}

#[test]
fn every_seed_gets_the_outcome_its_name_says() {
    let targets = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz_targets");
    let mut wrong = Vec::new();
    let mut count = 0;
    for entry in std::fs::read_dir(targets).unwrap() {
        let name = entry.unwrap().path().file_stem().unwrap().to_string_lossy().into_owned();
        let paths = seeds(&name);
        assert!(paths.iter().any(|p| p.to_string_lossy().contains("seed-ok-")), "{name} has no accepted seed");
        for path in paths {
            let file = path.file_name().unwrap().to_string_lossy().into_owned();
            let outcome = run(&name, &std::fs::read(&path).unwrap());
            count += 1;
            match (file.starts_with("seed-ok-"), outcome) {
                (true, Outcome::Accepted) | (false, Outcome::Refused(_)) => {}
                (_, outcome) => wrong.push(format!("{name}/{file}: {outcome:?}")),
            }
        }
    }
    assert!(count > 50, "only {count} seeds");
    assert!(wrong.is_empty(), "seeds with the wrong outcome:\n{}", wrong.join("\n"));
}
