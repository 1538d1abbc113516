//! `--texcoord N` on arbitrary files: the first byte picks the set, the rest
//! is the glTF; the UV checks and the rasteriser must not panic.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    aobake::fuzzing::texcoord(data);
});
