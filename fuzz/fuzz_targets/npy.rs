//! .npy reference images: see `isotrace_fuzz::render_files`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    isotrace_fuzz::render_files::npy(data);
});
