//! The viewer's WGSL (the blit onto the surface and the reflection-buffer view) validates with
//! naga, without a GPU.

#[test]
fn blit_validates() {
    let source = glossy_viewer::BLIT_SHADER;
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("blit.wgsl: {}", e.emit_to_string(source)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("blit.wgsl: {}", e.emit_to_string(source)));
    // The entry point the pipeline names exists (the vertex stage is glossy-reflect's
    // full-screen triangle).
    let names: Vec<&str> = module
        .entry_points
        .iter()
        .map(|e| e.name.as_str())
        .collect();
    assert_eq!(names, ["fs_main"]);
}
