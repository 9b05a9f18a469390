// The stand-in for scene_pbr.wgsl in scenes lit by the renderer's own light (the cathedral,
// glTF scenes without lights or environment): no material takes the metallic-roughness
// model, and the module carries none of its code (scene_shader() in scene_gpu.rs says why).

fn physical_material() -> bool {
    return false;
}

fn shade_metallic_roughness(base: vec3<f32>, n: vec3<f32>, p: vec3<f32>) -> vec3<f32> {
    return base;
}
