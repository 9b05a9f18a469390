//! Every WGSL shader of the crate parses and validates with naga, without a GPU.

fn validate(name: &str, source: &str) {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
}

#[test]
fn every_shader_validates() {
    for (name, source) in glossy_reflect::shaders::ALL {
        validate(name, source);
    }
}

#[test]
fn validation_catches_a_broken_shader() {
    // Guards the test above against passing vacuously.
    let broken = glossy_reflect::shaders::BLUR.replace("sum * 0.25", "sum * undefined_name");
    let result = std::panic::catch_unwind(|| validate("broken", &broken));
    assert!(result.is_err());
}
