//! The GGX model's GPU half (docs/ggx.md): the coverage-premultiplied mip chain of the
//! reflection, and the filter that gathers a GGX lobe from it per texel, scaled by the lobe's
//! directional albedo. The lobe's numbers come from [`glossy_optics::GgxTable`], recomputed only
//! when the roughness or the index of refraction changes.

use crate::bindings::{sampler_entry, texture_entry, uniform_entry};
use crate::floor_textures::{FloorTextures, RoughnessTable};
use crate::fullscreen::{Fullscreen, FullscreenPipeline};
use crate::view::{CameraView, ReflectedView, ReflectorPlane};
use crate::{shaders, GgxMaterial, ReflectError};
use glam::Mat4;
use glossy_optics::{GgxTable, GGX_ALONG_TAPS, GGX_THETA_BINS};

/// vec4s per table row in ggx_filter.wgsl: along quantiles 0..3, 4..7, then (albedo, albedo
/// without Fresnel, across sigma, along sigma).
const ROW_VEC4S: usize = 3;
const _: () = assert!(GGX_ALONG_TAPS == 8, "ggx_filter.wgsl unpacks 8 along taps");

/// Keep in sync with `GgxUniforms` in ggx_filter.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GgxUniforms {
    world_from_clip: [[f32; 4]; 4],
    reflected_world_from_clip: [[f32; 4]; 4],
    clip_from_world: [[f32; 4]; 4],
    reflected_from_world: [[f32; 4]; 4],
    plane: [f32; 4],
    eye_world: [f32; 4],
    target_size: [f32; 4],
    /// Metallic, highest mip level, index of refraction, GGX alpha.
    params: [f32; 4],
    metal_color: [f32; 4],
}
const _: () = assert!(size_of::<GgxUniforms>() == 336);

/// Keep in sync with `GgxTableUniforms` in ggx_filter.wgsl (THETA_BINS rows of ROW_VEC4S).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GgxTableUniforms {
    rows: [[f32; 4]; GGX_THETA_BINS * ROW_VEC4S],
}
const _: () = assert!(size_of::<GgxTableUniforms>() == 64 * 3 * 16);

impl GgxTableUniforms {
    fn pack(table: &GgxTable) -> Self {
        let mut rows = [[0.0; 4]; GGX_THETA_BINS * ROW_VEC4S];
        rows.copy_from_slice(&pack_rows(table));
        Self { rows }
    }
}

/// A table's rows as ggx_filter.wgsl reads them, ROW_VEC4S vec4s per theta bin: the uniform
/// table, and one row of the roughness table of floor_textures.rs.
pub(crate) fn pack_rows(table: &GgxTable) -> Vec<[f32; 4]> {
    let mut rows = vec![[0.0; 4]; GGX_THETA_BINS * ROW_VEC4S];
    for (j, row) in table.rows.iter().take(GGX_THETA_BINS).enumerate() {
        let a = row.along_rad.map(|v| v as f32);
        rows[j * ROW_VEC4S] = [a[0], a[1], a[2], a[3]];
        rows[j * ROW_VEC4S + 1] = [a[4], a[5], a[6], a[7]];
        rows[j * ROW_VEC4S + 2] = [
            row.albedo as f32,
            row.albedo_no_fresnel as f32,
            row.across_sigma_rad as f32,
            row.along_sigma_rad as f32,
        ];
    }
    rows
}

/// Most mip levels of the reflection chain: level 7 of a quarter-resolution 1280x1024 buffer
/// is 2x2 texels, wider than any lobe the table describes.
pub const MAX_MIP_LEVELS: u32 = 8;

/// Mip levels of the reflection chain for a buffer of `size`.
pub(crate) fn mip_levels(size: [u32; 2]) -> u32 {
    (32 - size[0].max(size[1]).max(1).leading_zeros()).min(MAX_MIP_LEVELS)
}

/// How a frame's floor textures select the textured filter's pipeline.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FloorTexturing {
    /// The floor has a normal map.
    pub(crate) normal_map: bool,
}

/// The immutable GPU objects of the model.
#[derive(Debug)]
pub(crate) struct GgxPipelines {
    pub(crate) filter_layout: wgpu::BindGroupLayout,
    /// Group 1 of the filter: an [`EnvironmentMap`](crate::EnvironmentMap)'s bind group.
    pub(crate) environment_layout: wgpu::BindGroupLayout,
    /// Group 1 for frames without an environment (a black 1x1 map, never read).
    pub(crate) no_environment: wgpu::BindGroup,
    /// The filter's module, kept for the environment's pipelines.
    module: wgpu::ShaderModule,
    /// The rough floor's filter and the sharp mirror with the environment term, compiled by
    /// the first frame with an environment ([`GgxPipelines::ensure_environment`]).
    environment_pipelines: std::sync::OnceLock<[wgpu::RenderPipeline; 2]>,
    /// Group 2 of the textured filter: a [`FloorTextures`](crate::FloorTextures) bind group.
    floor_textures_layout: wgpu::BindGroupLayout,
    /// Group 3 of the textured filter: the frame's roughness table.
    roughness_table_layout: wgpu::BindGroupLayout,
    /// Group 2 for a coated floor without textures of its own: white, the factors everywhere.
    untextured: std::sync::OnceLock<FloorTextures>,
    /// The per-pixel roughness filter without and with the environment term (index bit 0),
    /// without and with a normal map (bit 1), without and with a coat (bit 2), compiled by the
    /// first frame with floor textures ([`GgxPipelines::ensure_textured`]).
    textured_pipelines: std::sync::OnceLock<[wgpu::RenderPipeline; 8]>,
    /// The rough floor's filter.
    pub(crate) filter_pipeline: wgpu::RenderPipeline,
    /// Roughness 0: the sharp mirror times the Fresnel factor (no taps).
    pub(crate) sharp_pipeline: wgpu::RenderPipeline,
    /// The footprint debug colours.
    pub(crate) footprint_pipeline: wgpu::RenderPipeline,
    pub(crate) downsample_pipeline: wgpu::RenderPipeline,
    pub(crate) trilinear: wgpu::Sampler,
    color_format: wgpu::TextureFormat,
}

impl GgxPipelines {
    /// The filter pipeline for `material`, with the environment term or without, with
    /// per-pixel roughness or without.
    pub(crate) fn filter_for(
        &self,
        material: &GgxMaterial,
        environment: bool,
        textures: Option<FloorTexturing>,
    ) -> &wgpu::RenderPipeline {
        if let Some(textures) = textures.filter(|_| !material.debug_footprint && material.gathers())
        {
            let index = usize::from(environment)
                + 2 * usize::from(textures.normal_map)
                + 4 * usize::from(material.coat.factor > 0.0);
            return match self.textured_pipelines.get() {
                Some(pipelines) => &pipelines[index],
                None => unreachable!("textured pipelines are made in prepare"),
            };
        }
        match (material.debug_footprint, !material.gathers(), environment) {
            (true, _, _) => &self.footprint_pipeline,
            (false, true, false) => &self.sharp_pipeline,
            (false, false, false) => &self.filter_pipeline,
            (false, sharp, true) => match self.environment_pipelines.get() {
                Some([filter, sharp_mirror]) => {
                    if sharp {
                        sharp_mirror
                    } else {
                        filter
                    }
                }
                // prepare() compiles them before any frame with an environment records.
                None => unreachable!("environment pipelines are made in prepare"),
            },
        }
    }

    /// Compiles the environment's filter pipelines once (frames without one never pay).
    pub(crate) fn ensure_environment(&self, device: &wgpu::Device, fullscreen: &Fullscreen) {
        self.environment_pipelines.get_or_init(|| {
            let pipeline =
                |label: &str, entry: &str| self.specialised(device, fullscreen, label, entry, true);
            [
                pipeline("glossy ggx filter + environment", "fs_main"),
                pipeline("glossy ggx sharp mirror + environment", "fs_sharp"),
            ]
        });
    }

    /// The floor textures of a floor without its own: a white metallic-roughness texture (the
    /// factors everywhere), made once.
    pub(crate) fn untextured(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> &FloorTextures {
        self.untextured.get_or_init(|| {
            let texture = device.create_texture(&wgpu::TextureDescriptor {
                label: Some("glossy white floor texture"),
                size: wgpu::Extent3d {
                    width: 1,
                    height: 1,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba8Unorm,
                usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            });
            queue.write_texture(
                texture.as_image_copy(),
                &[255; 4],
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(4),
                    rows_per_image: Some(1),
                },
                texture.size(),
            );
            let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
            let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some("glossy white floor texture"),
                ..Default::default()
            });
            let descriptor = crate::FloorTexturesDescriptor {
                label: "glossy white floor texture",
                metallic_roughness: &view,
                sampler: &sampler,
                uv_from_world: [[0.0; 4]; 2],
                roughness_range: [1.0, 1.0],
                metallic_range: [1.0, 1.0],
                normal: None,
            };
            match FloorTextures::new(device, &descriptor) {
                Ok(textures) => textures,
                // Every field above is in range.
                Err(e) => unreachable!("the white floor texture is valid: {e}"),
            }
        })
    }

    /// Compiles the per-pixel roughness filter's pipelines once (frames without floor textures
    /// never pay).
    pub(crate) fn ensure_textured(&self, device: &wgpu::Device, fullscreen: &Fullscreen) {
        self.textured_pipelines.get_or_init(|| {
            let layouts = [
                &self.filter_layout,
                &self.environment_layout,
                &self.floor_textures_layout,
                &self.roughness_table_layout,
            ];
            let flag = |on: bool| if on { 1.0 } else { 0.0 };
            let pipeline = |label: &str, environment: bool, normal_map: bool, coat: bool| {
                fullscreen.pipeline(
                    device,
                    &FullscreenPipeline {
                        label,
                        bind_group_layouts: &layouts,
                        module: &self.module,
                        fragment_entry: "fs_textured",
                        constants: &[
                            ("ENVIRONMENT", flag(environment)),
                            ("NORMAL_MAP", flag(normal_map)),
                            ("COAT", flag(coat)),
                        ],
                        target: self.color_format.into(),
                        depth_stencil: None,
                        sample_count: 1,
                    },
                )
            };
            std::array::from_fn(|index| {
                let (environment, normal_map, coat) =
                    (index & 1 != 0, index & 2 != 0, index & 4 != 0);
                let label = format!(
                    "glossy ggx textured filter{}{}{}",
                    if environment { " + environment" } else { "" },
                    if normal_map { " + normal map" } else { "" },
                    if coat { " + coat" } else { "" },
                );
                pipeline(&label, environment, normal_map, coat)
            })
        });
    }

    fn specialised(
        &self,
        device: &wgpu::Device,
        fullscreen: &Fullscreen,
        label: &str,
        entry: &str,
        environment: bool,
    ) -> wgpu::RenderPipeline {
        fullscreen.pipeline(
            device,
            &FullscreenPipeline {
                label,
                bind_group_layouts: &[&self.filter_layout, &self.environment_layout],
                module: &self.module,
                fragment_entry: entry,
                constants: &[("ENVIRONMENT", if environment { 1.0 } else { 0.0 })],
                target: self.color_format.into(),
                depth_stencil: None,
                sample_count: 1,
            },
        )
    }

    pub(crate) fn new(
        device: &wgpu::Device,
        fullscreen: &Fullscreen,
        sampled_layout: &wgpu::BindGroupLayout,
        color_format: wgpu::TextureFormat,
    ) -> Self {
        let filter_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("glossy ggx filter"),
            entries: &[
                uniform_entry(0, size_of::<GgxUniforms>()),
                uniform_entry(1, size_of::<GgxTableUniforms>()),
                texture_entry(2, true),
                texture_entry(3, false),
                sampler_entry(4),
            ],
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("glossy ggx filter"),
            source: wgpu::ShaderSource::Wgsl(shaders::GGX_FILTER.into()),
        });
        let environment_layout = crate::environment::environment_layout(device);
        let no_environment = crate::environment::empty_environment(device, &environment_layout);
        // One pipeline per entry point and environment rather than a uniform switch: a
        // software rasteriser (lavapipe) pays for both sides of a branch it cannot prove uniform.
        let specialised = |label: &str, entry: &str, environment: bool| {
            fullscreen.pipeline(
                device,
                &FullscreenPipeline {
                    label,
                    bind_group_layouts: &[&filter_layout, &environment_layout],
                    module: &module,
                    fragment_entry: entry,
                    constants: &[("ENVIRONMENT", if environment { 1.0 } else { 0.0 })],
                    target: color_format.into(),
                    depth_stencil: None,
                    sample_count: 1,
                },
            )
        };
        let filter = |label: &str, entry: &str| specialised(label, entry, false);
        let filter_pipeline = filter("glossy ggx filter", "fs_main");
        let sharp_pipeline = filter("glossy ggx sharp mirror", "fs_sharp");
        let footprint_pipeline = filter("glossy ggx footprint colours", "fs_footprint");
        let downsample_pipeline = fullscreen.simple(
            device,
            "glossy ggx mip chain",
            &[sampled_layout],
            shaders::DOWNSAMPLE,
            color_format,
            None,
        );
        let trilinear = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("glossy trilinear clamp"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            address_mode_w: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        Self {
            filter_layout,
            environment_layout,
            no_environment,
            module,
            environment_pipelines: std::sync::OnceLock::new(),
            floor_textures_layout: crate::floor_textures::floor_textures_layout(device),
            roughness_table_layout: crate::floor_textures::roughness_table_layout(device),
            textured_pipelines: std::sync::OnceLock::new(),
            untextured: std::sync::OnceLock::new(),
            color_format,
            filter_pipeline,
            sharp_pipeline,
            footprint_pipeline,
            downsample_pipeline,
            trilinear,
        }
    }
}

/// The model's per-frame buffers and its cached lobe table.
#[derive(Debug)]
pub(crate) struct GgxFrame {
    pub(crate) uniforms: wgpu::Buffer,
    pub(crate) table: wgpu::Buffer,
    /// (roughness, ior) of the table in `table`, as bits so the key compares exactly.
    table_key: Option<(u32, u32)>,
    /// The per-pixel roughness filter's group 3, made by the first frame with floor textures.
    pub(crate) roughness: Option<RoughnessTable>,
}

/// What the frame learnt from [`GgxFrame::prepare`].
pub(crate) struct GgxPrepared {
    /// CPU time of the table in milliseconds when it was recomputed this frame.
    pub(crate) table_ms: Option<f64>,
}

/// Inputs of [`GgxFrame::prepare`].
pub(crate) struct GgxInputs<'a> {
    pub(crate) camera: &'a CameraView,
    pub(crate) view: &'a ReflectedView,
    pub(crate) plane: &'a ReflectorPlane,
    pub(crate) material: &'a GgxMaterial,
    pub(crate) ior: f32,
    pub(crate) size: [u32; 2],
    /// The floor's metallic-roughness texture, if the frame has one.
    pub(crate) floor_textures: Option<&'a FloorTextures>,
}

fn mat(m: Mat4) -> [[f32; 4]; 4] {
    m.to_cols_array_2d()
}

impl GgxFrame {
    pub(crate) fn new(device: &wgpu::Device) -> Self {
        let buffer = |label: &str, size: usize| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        Self {
            uniforms: buffer("glossy ggx uniforms", size_of::<GgxUniforms>()),
            table: buffer("glossy ggx lobe table", size_of::<GgxTableUniforms>()),
            table_key: None,
            roughness: None,
        }
    }

    /// Recomputes the lobe table when roughness or ior changed and uploads this frame's uniforms.
    pub(crate) fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        inputs: &GgxInputs<'_>,
    ) -> Result<GgxPrepared, ReflectError> {
        let material = inputs.material;
        let mut textured_ms = None;
        if let Some(textures) = inputs.floor_textures {
            let table = self
                .roughness
                .get_or_insert_with(|| RoughnessTable::new(device));
            textured_ms = table.prepare(queue, textures, material)?;
        }
        let key = (material.alpha.to_bits(), inputs.ior.to_bits());
        let mut table_ms = None;
        if self.table_key != Some(key) {
            let start = web_time::Instant::now();
            let table = GgxTable::compute(f64::from(material.alpha), f64::from(inputs.ior))?;
            table_ms = Some(start.elapsed().as_secs_f64() * 1e3);
            queue.write_buffer(
                &self.table,
                0,
                bytemuck::bytes_of(&GgxTableUniforms::pack(&table)),
            );
            self.table_key = Some(key);
        }
        let camera = inputs.camera;
        let perspective = camera.clip_from_view.w_axis.w.abs() < 0.5;
        let size = inputs.size.map(|v| v as f32);
        let levels = mip_levels(inputs.size);
        let uniforms = GgxUniforms {
            world_from_clip: mat(camera.clip_from_world().inverse()),
            reflected_world_from_clip: mat(inputs.view.clip_from_world.inverse()),
            clip_from_world: mat(camera.clip_from_world()),
            reflected_from_world: mat(inputs.view.reflected_from_world),
            plane: inputs.plane.as_vec4().to_array(),
            eye_world: inputs
                .view
                .eye_world
                .extend(if perspective { 1.0 } else { 0.0 })
                .to_array(),
            target_size: [size[0], size[1], 1.0 / size[0], 1.0 / size[1]],
            params: [
                material.metallic,
                (levels - 1) as f32,
                inputs.ior,
                material.alpha,
            ],
            metal_color: [
                material.metal_color[0],
                material.metal_color[1],
                material.metal_color[2],
                0.0,
            ],
        };
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&uniforms));
        Ok(GgxPrepared {
            table_ms: match (table_ms, textured_ms) {
                (Some(a), Some(b)) => Some(a + b),
                (a, b) => a.or(b),
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniforms_match_their_wgsl() {
        use crate::layout_check::assert_uniform_layout;
        assert_uniform_layout!(
            GgxUniforms,
            crate::shaders::GGX_FILTER,
            "GgxUniforms",
            [
                world_from_clip,
                reflected_world_from_clip,
                clip_from_world,
                reflected_from_world,
                plane,
                eye_world,
                target_size,
                params,
                metal_color,
            ]
        );
        assert_uniform_layout!(
            GgxTableUniforms,
            crate::shaders::GGX_FILTER,
            "GgxTableUniforms",
            [rows]
        );
    }

    #[test]
    fn mip_levels_follow_the_larger_side() {
        assert_eq!(mip_levels([1, 1]), 1);
        assert_eq!(mip_levels([2, 1]), 2);
        assert_eq!(mip_levels([320, 256]), 8);
        assert_eq!(mip_levels([64, 48]), 7);
        assert_eq!(mip_levels([1280, 1024]), MAX_MIP_LEVELS);
    }
}
