//! `aobake.toml` parsing and its value checks on arbitrary text.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    aobake::fuzzing::project_toml(data);
});
