//! Scene files, from TOML to a built field, evaluated, bounded and meshed: see `isotrace_fuzz::scene`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    isotrace_fuzz::scene::scene(data);
});
