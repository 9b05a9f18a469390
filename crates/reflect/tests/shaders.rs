//! Every WGSL shader of the crate parses and validates with naga, without a GPU.

fn validate(name: &str, source: &str) -> naga::Module {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    module
}

#[test]
fn every_shader_validates() {
    for (name, source) in glossy_reflect::shaders::ALL {
        validate(name, source);
    }
}

/// The fragment stages drawn with the full-screen triangle read only what it writes:
/// `@location(0)` as a `vec2<f32>` (uv), besides builtins.
#[test]
fn fragment_stages_read_only_what_the_fullscreen_triangle_writes() {
    use glossy_reflect::shaders;
    let fullscreen = validate("fullscreen.wgsl", shaders::FULLSCREEN);
    assert_eq!(fullscreen.entry_points.len(), 1);
    assert_eq!(
        fullscreen.entry_points[0].name,
        glossy_reflect::fullscreen::VERTEX_ENTRY
    );
    for (name, source) in [
        ("analytic.wgsl", shaders::ANALYTIC),
        ("blur.wgsl", shaders::BLUR),
        ("composite.wgsl", shaders::COMPOSITE),
        ("downsample.wgsl", shaders::DOWNSAMPLE),
        ("ggx_filter.wgsl", shaders::GGX_FILTER),
    ] {
        let module = validate(name, source);
        for entry in &module.entry_points {
            assert_eq!(
                entry.stage,
                naga::ShaderStage::Fragment,
                "{name}: {}",
                entry.name
            );
            for argument in &entry.function.arguments {
                if let Some(naga::Binding::Location { location, .. }) = argument.binding {
                    assert_eq!(location, 0, "{name}: {}", entry.name);
                    assert!(
                        matches!(
                            module.types[argument.ty].inner,
                            naga::TypeInner::Vector {
                                size: naga::VectorSize::Bi,
                                scalar: naga::Scalar::F32
                            }
                        ),
                        "{name}: {} reads location 0 as something else than vec2<f32>",
                        entry.name
                    );
                }
            }
        }
    }
}

#[test]
fn validation_catches_a_broken_shader() {
    // Guards the test above against passing vacuously.
    let broken = glossy_reflect::shaders::BLUR.replace("sum * 0.25", "sum * undefined_name");
    let result = std::panic::catch_unwind(|| validate("broken", &broken));
    assert!(result.is_err());
}
