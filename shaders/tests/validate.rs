//! Every composed WGSL module must parse and validate with naga, and the Rust
//! `AoParams` must have the layout of the WGSL `AoParams`.

use aobake_shaders::{AoParams, MODULES, OCCLUSION_COMMON};
use naga::valid::{Capabilities, ValidationFlags, Validator};

/// Parses and validates one module; the error is a readable, source-annotated message.
fn parse_and_validate(source: &str) -> Result<naga::Module, String> {
    let module = naga::front::wgsl::parse_str(source).map_err(|e| e.emit_to_string(source))?;
    Validator::new(ValidationFlags::all(), Capabilities::all())
        .validate(&module)
        .map_err(|e| e.emit_to_string(source))?;
    Ok(module)
}

#[test]
fn every_module_parses_and_validates() {
    let (mut checked, mut skipped, mut failures) = (Vec::new(), Vec::new(), Vec::new());
    for &(name, source) in MODULES {
        // Modules still being written may be empty; they are skipped, not failed.
        if source.trim().is_empty() {
            skipped.push(name);
            continue;
        }
        match parse_and_validate(source) {
            Ok(_) => checked.push(name),
            Err(message) => failures.push(format!("module `{name}`:\n{message}")),
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} WGSL modules failed:\n\n{}",
        failures.len(),
        MODULES.len(),
        failures.join("\n\n")
    );
    let n = checked.len();
    assert!(
        n >= 3,
        "only {n} modules checked ({checked:?}); skipped as empty: {skipped:?}"
    );
}

#[test]
fn ao_params_layout_matches_wgsl() {
    let module = parse_and_validate(OCCLUSION_COMMON).expect("occlusion_common validates");
    let (_, ty) = module
        .types
        .iter()
        .find(|(_, ty)| ty.name.as_deref() == Some("AoParams"))
        .expect("struct AoParams in occlusion.wgsl");
    let naga::TypeInner::Struct { members, span } = &ty.inner else {
        panic!("AoParams is not a struct: {:?}", ty.inner);
    };
    assert_eq!(*span as usize, size_of::<AoParams>(), "size of AoParams");
    assert_eq!(size_of::<AoParams>(), 16);
    let wgsl: Vec<(&str, u32)> = members
        .iter()
        .map(|m| (m.name.as_deref().unwrap_or("?"), m.offset))
        .collect();
    let rust = [
        (
            "inv_max_distance",
            core::mem::offset_of!(AoParams, inv_max_distance),
        ),
        ("eps_front", core::mem::offset_of!(AoParams, eps_front)),
        ("eps_clip", core::mem::offset_of!(AoParams, eps_clip)),
        ("offset", core::mem::offset_of!(AoParams, offset)),
    ]
    .map(|(name, offset)| (name, offset as u32));
    assert_eq!(wgsl, rust, "AoParams members (name, byte offset)");
}
