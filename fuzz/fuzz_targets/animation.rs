//! Animation keys and orbits, through scene files built from the input: see `isotrace_fuzz::animation`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    isotrace_fuzz::animation::animation(data);
});
