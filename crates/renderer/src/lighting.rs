//! The GPU half of the scene shader's physically based lighting (see [`crate::ibl`] for the
//! model): group 2's layout, a scene's light uniforms and the renderer's split-sum table, and
//! the black environment that stands in for group 3 in scenes without one.

use crate::ibl::{BrdfLutUniforms, GpuLight, IrradianceSh, LightingUniforms};
use crate::scene_gpu::ScenePipelines;
use glossy_scene::Light;
use wgpu::util::DeviceExt;

/// Group 2 of the scene shader: binding 0 the scene's `LightingUniforms`, binding 1 the
/// split-sum table.
pub(crate) fn lighting_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    let uniform = |binding: u32, size: usize| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: wgpu::BufferSize::new(size as u64),
        },
        count: None,
    };
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("scene lighting"),
        entries: &[
            uniform(0, size_of::<LightingUniforms>()),
            uniform(1, size_of::<BrdfLutUniforms>()),
        ],
    })
}

/// The split-sum table, tabulated here (a few milliseconds) and uploaded once.
pub(crate) fn brdf_lut_buffer(device: &wgpu::Device) -> wgpu::Buffer {
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("scene split-sum table"),
        contents: bytemuck::bytes_of(&BrdfLutUniforms::new()),
        usage: wgpu::BufferUsages::UNIFORM,
    })
}

/// A bind group of glossy-reflect's environment layout with intensity 0 and a black texel:
/// what group 3 binds for a scene without an environment (the shader does not read it then,
/// but every group of the layout must be bound).
pub(crate) fn no_environment(
    device: &wgpu::Device,
    environment_layout: &wgpu::BindGroupLayout,
) -> wgpu::BindGroup {
    let uniforms = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("no environment uniforms"),
        // EnvironmentUniforms: one vec4 (intensity, cos, sin, highest level), all zero.
        contents: bytemuck::bytes_of(&[0.0f32; 4]),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("no environment"),
        size: wgpu::Extent3d {
            width: 1,
            height: 1,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8Unorm,
        usage: wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    });
    let view = texture.create_view(&wgpu::TextureViewDescriptor {
        label: Some("no environment"),
        ..Default::default()
    });
    let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("no environment"),
        ..Default::default()
    });
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("no environment"),
        layout: environment_layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::TextureView(&view),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::Sampler(&sampler),
            },
        ],
    })
}

/// A scene's lights on the GPU and its group 2.
#[derive(Debug)]
pub(crate) struct SceneLighting {
    lights: Vec<GpuLight>,
    buffer: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

impl SceneLighting {
    /// Packs `lights` (a validated scene's, so at most `MAX_LIGHTS`).
    pub(crate) fn new(device: &wgpu::Device, pipelines: &ScenePipelines, lights: &[Light]) -> Self {
        let lights: Vec<GpuLight> = lights.iter().map(GpuLight::new).collect();
        let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("scene lighting"),
            contents: bytemuck::bytes_of(&LightingUniforms::new(&lights, None)),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scene lighting"),
            layout: pipelines.lighting_layout(),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: pipelines.brdf_lut().as_entire_binding(),
                },
            ],
        });
        Self {
            lights,
            buffer,
            bind_group,
        }
    }

    /// Uploads the lights with the environment's irradiance (`None`: no environment).
    pub(crate) fn write(&self, queue: &wgpu::Queue, irradiance: Option<&IrradianceSh>) {
        let uniforms = LightingUniforms::new(&self.lights, irradiance);
        queue.write_buffer(&self.buffer, 0, bytemuck::bytes_of(&uniforms));
    }

    /// Whether the scene has punctual lights.
    pub(crate) fn has_lights(&self) -> bool {
        !self.lights.is_empty()
    }

    pub(crate) fn bind_group(&self) -> &wgpu::BindGroup {
        &self.bind_group
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout_check::wgsl_layout;

    fn names(list: &[(&str, u32)]) -> Vec<(String, u32)> {
        list.iter().map(|(n, o)| (n.to_string(), *o)).collect()
    }

    #[test]
    fn lighting_uniforms_match_the_wgsl() {
        let source = crate::scene_gpu::scene_shader(true);
        let (span, offsets) = wgsl_layout(&source, "LightingUniforms");
        assert_eq!(span, size_of::<LightingUniforms>());
        assert_eq!(
            offsets,
            names(&[("params", 0), ("irradiance_sh", 16), ("lights", 160)])
        );
        let (span, offsets) = wgsl_layout(&source, "SceneLight");
        assert_eq!(span, size_of::<GpuLight>());
        assert_eq!(
            offsets,
            names(&[
                ("radiance", 0),
                ("position_range", 16),
                ("direction", 32),
                ("cone", 48)
            ])
        );
        let (span, offsets) = wgsl_layout(&source, "BrdfLut");
        assert_eq!(span, size_of::<BrdfLutUniforms>());
        assert_eq!(offsets, names(&[("texels", 0)]));
    }
}
