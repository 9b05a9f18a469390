//! The renderer's WGSL (scene, with and without clip distances, the mask view and the peer
//! techniques) validates with naga, without a GPU.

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
    for physical in [false, true] {
        validate(
            &format!("scene.wgsl, physical {physical}"),
            &glossy_renderer::scene_shader(physical),
        );
        validate(
            &format!("scene.wgsl + scene_clip.wgsl, physical {physical}"),
            &glossy_renderer::scene_shader_with_clip_distances(physical),
        );
    }
    validate("mask.wgsl", glossy_renderer::MASK_SHADER);
    for (name, source) in glossy_renderer::peers::PEER_SHADERS {
        validate(name, source);
    }
}

#[test]
fn the_clip_entry_point_needs_the_extension() {
    // Without `enable clip_distances;` the clipped entry point must not validate, so the
    // shader really uses the builtin rather than passing vacuously.
    let source = format!(
        "{}\n{}",
        glossy_renderer::scene_shader(false),
        glossy_renderer::SCENE_CLIP_SHADER
    );
    assert!(naga::front::wgsl::parse_str(&source).is_err());
}
