//! Render checkpoints, after a film size and description: see `isotrace_fuzz::render_files`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    isotrace_fuzz::render_files::checkpoint(data);
});
