//! The plugin's WGSL, validated by naga without a GPU.

#[test]
fn mirror_shader_validates() {
    let module =
        naga::front::wgsl::parse_str(glossy_bevy::MIRROR_SHADER).expect("mirror.wgsl parses");
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .expect("mirror.wgsl validates");
}
