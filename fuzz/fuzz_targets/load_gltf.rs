//! The scene loader on arbitrary GLB and glTF bytes: it must return a scene
//! or an error, never panic, hang or ask for unbounded memory.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    aobake::fuzzing::load_gltf(data);
});
