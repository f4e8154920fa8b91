//! STL files (seeded with binary ones): see `isotrace_fuzz::mesh`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    isotrace_fuzz::mesh::read(data, isotrace_mesh::Format::Stl, isotrace_fuzz::mesh::STL);
});
