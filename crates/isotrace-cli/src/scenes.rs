//! `isotrace scenes` and `isotrace check`, and how a scene argument is resolved: a path to a TOML
//! file, or the name of a built-in scene.

use clap::Args;
use isotrace_scene::Scene;
use std::path::Path;

/// Arguments of `isotrace check`.
#[derive(Args, Debug)]
pub struct CheckArgs {
    /// A scene file (TOML) or the name of a built-in scene.
    pub scene: String,
}

/// Loads a scene from a path, or by built-in name when no such file exists.
pub fn resolve(scene: Option<&str>) -> Result<Scene, String> {
    let name = scene.unwrap_or(isotrace_scene::DEFAULT_SCENE);
    let path = Path::new(name);
    if path.exists() || name.ends_with(".toml") {
        return isotrace_scene::load(path).map_err(|e| e.to_string());
    }
    // (the registry's message lists the built-in names)
    isotrace_scene::builtin_scene(name).map_err(|e| format!("{name:?} is no scene file, and {}", e.message))
}

/// Prints the built-in scenes.
pub fn list() -> Result<(), String> {
    use isotrace_scene::BuiltinKind;
    let width = isotrace_scene::builtins().iter().map(|b| b.name.len()).max().unwrap_or(0);
    for b in isotrace_scene::builtins_of(BuiltinKind::Field) {
        let default = if b.name == isotrace_scene::DEFAULT_SCENE { " (default)" } else { "" };
        println!("{:width$}  {}{default}", b.name, b.description);
    }
    println!();
    println!("for `isotrace render`:");
    for b in isotrace_scene::builtins_of(BuiltinKind::Render) {
        println!("{:width$}  {}", b.name, b.description);
    }
    Ok(())
}

/// Validates a scene and prints a summary.
pub fn check(args: &CheckArgs) -> Result<(), String> {
    let scene = resolve(Some(&args.scene))?;
    let bounds = scene.bounds().map_err(|e| e.to_string())?;
    println!("{}: ok", args.scene);
    println!("  name        {}", scene.name);
    if !scene.description.is_empty() {
        println!("  description {}", scene.description);
    }
    println!(
        "  bounds      [{:.3}, {:.3}, {:.3}] .. [{:.3}, {:.3}, {:.3}]",
        bounds.min.x, bounds.min.y, bounds.min.z, bounds.max.x, bounds.max.y, bounds.max.z
    );
    println!("  resolution  {}", scene.mesh.resolution);
    println!("  primitives  {}", count_leaves(&scene.field));
    if scene.is_animated() {
        let loops = if scene.loops() { ", loops" } else { "" };
        println!("  animation   {} frames at {} fps{loops}", scene.frames(), scene.animation.fps);
    }
    Ok(())
}

fn count_leaves(f: &isotrace_field::Field) -> usize {
    use isotrace_field::Field;
    match f {
        Field::Shape(_) => 1,
        Field::Blobby(b) => b.primitives().len(),
        Field::Csg { a, b, .. } => count_leaves(a) + count_leaves(b),
        Field::Transformed { child, .. } => count_leaves(child),
    }
}
