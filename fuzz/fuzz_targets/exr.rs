//! The EXR map reader (`aobake compare`) on arbitrary bytes.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    aobake::fuzzing::exr(data);
});
