//! The environment term (docs/environment.md): what a glossy floor reflects where the mirrored
//! scene holds nothing. An [`EnvironmentMap`] is an equirectangular radiance map, prefiltered
//! once on the GPU into one level per GGX lobe width (importance-sampled, filtered importance
//! sampling against very bright suns), with its intensity and rotation as uniforms. The GGX
//! filter adds it in each texel's reflected direction at the lobe's width, times the part of
//! the lobe the reflection buffer does not cover (`1 -` filtered coverage), and scaled by the
//! same directional albedo E(theta, a) as the reflection: so partial coverage at silhouettes
//! blends and nothing leaks. [`shaders::ENVIRONMENT`](crate::shaders::ENVIRONMENT) is the
//! lookup for an engine's own shaders (a background, image-based lighting), bound as group 1
//! with [`EnvironmentMap::bind_group`].

use crate::bindings::{sampler_entry, texture_entry, uniform_entry};
use crate::fullscreen::{color_pass, ColorTarget, Fullscreen, FullscreenPipeline};
use crate::{shaders, ReflectError};

/// Prefiltered levels of a map whose sides allow them: level k holds perceptual roughness
/// k / (levels - 1), so 6 levels put GGX alpha 0, 0.04, 0.16, 0.36, 0.64 and 1 on the levels
/// and interpolate between.
pub const ENVIRONMENT_LEVELS: u32 = 6;
/// Samples per prefiltered texel. Filtered importance sampling needs far fewer than point
/// sampling: each sample reads the mip level that covers its share of the lobe.
pub const PREFILTER_SAMPLES: u32 = 128;
/// Largest accepted map side in texels (the prefilter's cost grows with the texels).
pub const MAX_ENVIRONMENT_SIDE: u32 = 8192;
/// Format of the prefiltered map: filterable on every device, and enough range for a sun of
/// 40,000 times the mean (up to 65504).
pub const ENVIRONMENT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// Keep in sync with `EnvironmentUniforms` in environment.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct EnvironmentUniforms {
    /// Intensity, cos(rotation), sin(rotation), highest prefiltered level.
    params: [f32; 4],
}
const _: () = assert!(size_of::<EnvironmentUniforms>() == 16);

/// Keep in sync with `PrefilterUniforms` in prefilter.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct PrefilterUniforms {
    /// GGX alpha of the level, samples, the source's highest mip level, unused.
    params: [f32; 4],
    /// The source's level-0 size, the target level's size (texels).
    sizes: [f32; 4],
}
const _: () = assert!(size_of::<PrefilterUniforms>() == 32);

/// An equirectangular map of linear radiance, +Y up in the top row (the mapping of
/// docs/environment.md), as the caller decoded it.
#[derive(Clone, Copy, Debug)]
pub struct EquirectImage<'a> {
    /// Width in texels (2 to [`MAX_ENVIRONMENT_SIDE`]).
    pub width_px: u32,
    /// Height in texels (1 to [`MAX_ENVIRONMENT_SIDE`]).
    pub height_px: u32,
    /// Linear RGBA radiance, row by row from the top, `width_px * height_px` texels of four
    /// floats (alpha is ignored).
    pub rgba_linear: &'a [f32],
}

/// How a map is applied; changing these needs no new prefilter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvironmentSettings {
    /// Linear factor on the map's radiance, finite and >= 0.
    pub intensity: f32,
    /// Rotation of the map about +Y, radians, finite.
    pub rotation_rad: f32,
}

impl Default for EnvironmentSettings {
    fn default() -> Self {
        Self {
            intensity: 1.0,
            rotation_rad: 0.0,
        }
    }
}

impl EnvironmentSettings {
    fn validate(&self) -> Result<(), ReflectError> {
        if !self.intensity.is_finite() || self.intensity < 0.0 {
            return Err(ReflectError::InvalidSettings(format!(
                "environment intensity {} must be finite and >= 0",
                self.intensity
            )));
        }
        if !self.rotation_rad.is_finite() {
            return Err(ReflectError::InvalidSettings(format!(
                "environment rotation {} rad must be finite",
                self.rotation_rad
            )));
        }
        Ok(())
    }
}

/// A prefiltered environment on the GPU. Create it once per map
/// ([`EnvironmentMap::new`], which records and submits the prefilter) and hand it to every
/// frame that should reflect it ([`FrameInputs::environment`](crate::FrameInputs)).
#[derive(Debug)]
pub struct EnvironmentMap {
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    levels: u32,
    size: [u32; 2],
    settings: EnvironmentSettings,
}

/// The layout of group 1 of every shader that includes environment.wgsl.
pub(crate) fn environment_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("glossy environment"),
        entries: &[
            uniform_entry(0, size_of::<EnvironmentUniforms>()),
            texture_entry(1, true),
            sampler_entry(2),
        ],
    })
}

/// The equirectangular sampler: wraps around the vertical seam, clamps at the poles.
fn equirect_sampler(device: &wgpu::Device, label: &str) -> wgpu::Sampler {
    device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some(label),
        address_mode_u: wgpu::AddressMode::Repeat,
        address_mode_v: wgpu::AddressMode::ClampToEdge,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        mipmap_filter: wgpu::MipmapFilterMode::Linear,
        ..Default::default()
    })
}

fn level_size(size: [u32; 2], level: u32) -> [u32; 2] {
    size.map(|v| (v >> level).max(1))
}

/// Mip levels of a full chain for `size`.
fn full_chain(size: [u32; 2]) -> u32 {
    32 - size[0].max(size[1]).max(1).leading_zeros()
}

fn level_view(texture: &wgpu::Texture, label: &str, level: u32) -> wgpu::TextureView {
    texture.create_view(&wgpu::TextureViewDescriptor {
        label: Some(label),
        base_mip_level: level,
        mip_level_count: Some(1),
        ..Default::default()
    })
}

fn mip_texture(device: &wgpu::Device, label: &str, size: [u32; 2], levels: u32) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: size[0],
            height: size[1],
            depth_or_array_layers: 1,
        },
        mip_level_count: levels,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: ENVIRONMENT_FORMAT,
        usage: wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    })
}

/// The prefilter's pipelines and layouts, made for one map and dropped after it.
struct Prefilter {
    layout: wgpu::BindGroupLayout,
    convert_layout: wgpu::BindGroupLayout,
    convert: wgpu::RenderPipeline,
    downsample: wgpu::RenderPipeline,
    lobe: wgpu::RenderPipeline,
}

impl Prefilter {
    fn new(device: &wgpu::Device, fullscreen: &Fullscreen) -> Self {
        let uniform = wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: wgpu::BufferSize::new(size_of::<PrefilterUniforms>() as u64),
            },
            count: None,
        };
        let sampler = sampler_entry(2);
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("glossy environment prefilter"),
            entries: &[uniform, texture_entry(1, true), sampler],
        });
        let convert_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("glossy environment upload"),
            entries: &[texture_entry(1, false)],
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("glossy environment prefilter"),
            source: wgpu::ShaderSource::Wgsl(shaders::PREFILTER.into()),
        });
        let pipeline = |label: &str, layout: &wgpu::BindGroupLayout, entry: &str| {
            fullscreen.pipeline(
                device,
                &FullscreenPipeline {
                    label,
                    bind_group_layouts: &[layout],
                    module: &module,
                    fragment_entry: entry,
                    constants: &[],
                    target: ENVIRONMENT_FORMAT.into(),
                    depth_stencil: None,
                    sample_count: 1,
                },
            )
        };
        let convert = pipeline("glossy environment upload", &convert_layout, "fs_convert");
        let lobe = pipeline("glossy environment prefilter", &layout, "fs_main");
        // The downsample shader reads only bindings 1 and 2 of this layout.
        let downsample = fullscreen.simple(
            device,
            "glossy environment source chain",
            &[&layout],
            shaders::DOWNSAMPLE,
            ENVIRONMENT_FORMAT,
            None,
        );
        Self {
            layout,
            convert_layout,
            convert,
            downsample,
            lobe,
        }
    }
}

fn validate_image(image: &EquirectImage<'_>) -> Result<(), ReflectError> {
    let (w, h) = (image.width_px, image.height_px);
    if !(2..=MAX_ENVIRONMENT_SIDE).contains(&w) || !(1..=MAX_ENVIRONMENT_SIDE).contains(&h) {
        return Err(ReflectError::InvalidSettings(format!(
            "environment map size {w}x{h} must be within 2..={MAX_ENVIRONMENT_SIDE} by 1..={MAX_ENVIRONMENT_SIDE} texels"
        )));
    }
    let expected = w as usize * h as usize * 4;
    if image.rgba_linear.len() != expected {
        return Err(ReflectError::InvalidSettings(format!(
            "environment map data has {} floats; {w}x{h} RGBA needs {expected}",
            image.rgba_linear.len()
        )));
    }
    if let Some(bad) = image
        .rgba_linear
        .iter()
        .find(|v| !v.is_finite() || **v < 0.0)
    {
        return Err(ReflectError::InvalidSettings(format!(
            "environment map radiance {bad} must be finite and >= 0"
        )));
    }
    Ok(())
}

impl EnvironmentMap {
    /// Uploads `image`, prefilters it on the GPU (submitted to `queue` before this returns) and
    /// binds it for the shaders that include environment.wgsl.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        reflector: &crate::GlossyReflector,
        image: &EquirectImage<'_>,
        settings: EnvironmentSettings,
    ) -> Result<Self, ReflectError> {
        validate_image(image)?;
        settings.validate()?;
        let size = [image.width_px, image.height_px];
        let prefilter = Prefilter::new(device, reflector.fullscreen());
        let source_levels = full_chain(size);
        let levels = ENVIRONMENT_LEVELS.min(source_levels);
        let source = mip_texture(device, "glossy environment source", size, source_levels);
        let prefiltered = mip_texture(device, "glossy environment prefiltered", size, levels);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("glossy environment prefilter"),
        });
        upload(device, queue, &mut encoder, &prefilter, &source, image);
        let sampler = equirect_sampler(device, "glossy environment prefilter");
        source_chain(
            device,
            &mut encoder,
            &prefilter,
            &source,
            &sampler,
            source_levels,
        );
        copy_level_zero(&mut encoder, &source, &prefiltered, size);
        let lobes = LobeLevels {
            prefilter: &prefilter,
            source: &source,
            target: &prefiltered,
            sampler: &sampler,
            size,
            source_levels,
        };
        let uniforms_kept = lobes.record(device, queue, &mut encoder, levels);
        queue.submit([encoder.finish()]);
        drop(uniforms_kept);

        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("glossy environment uniforms"),
            size: size_of::<EnvironmentUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let view = prefiltered.create_view(&wgpu::TextureViewDescriptor {
            label: Some("glossy environment prefiltered"),
            ..Default::default()
        });
        let bind_group = bind_environment(
            device,
            reflector.environment_layout(),
            &uniforms,
            &view,
            &equirect_sampler(device, "glossy environment"),
        );
        let map = Self {
            uniforms,
            bind_group,
            levels,
            size,
            settings,
        };
        map.write_uniforms(queue);
        Ok(map)
    }

    /// A constant environment of linear `rgb` radiance (no prefilter needed: every lobe of it
    /// is the constant).
    pub fn constant(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        reflector: &crate::GlossyReflector,
        rgb_linear: [f32; 3],
        settings: EnvironmentSettings,
    ) -> Result<Self, ReflectError> {
        let texel = [rgb_linear[0], rgb_linear[1], rgb_linear[2], 1.0];
        let data: Vec<f32> = texel.repeat(4 * 2);
        Self::new(
            device,
            queue,
            reflector,
            &EquirectImage {
                width_px: 4,
                height_px: 2,
                rgba_linear: &data,
            },
            settings,
        )
    }

    /// Changes intensity and rotation (no new prefilter).
    pub fn set_settings(
        &mut self,
        queue: &wgpu::Queue,
        settings: EnvironmentSettings,
    ) -> Result<(), ReflectError> {
        settings.validate()?;
        self.settings = settings;
        self.write_uniforms(queue);
        Ok(())
    }

    /// The intensity and rotation in use.
    pub fn settings(&self) -> EnvironmentSettings {
        self.settings
    }

    /// Group 1 of a shader that includes [`shaders::ENVIRONMENT`](crate::shaders::ENVIRONMENT)
    /// (layout: [`GlossyReflector::environment_layout`](crate::GlossyReflector::environment_layout)).
    pub fn bind_group(&self) -> &wgpu::BindGroup {
        &self.bind_group
    }

    /// Prefiltered levels (level k: perceptual roughness k / (levels - 1)).
    pub fn levels(&self) -> u32 {
        self.levels
    }

    /// The map's size in texels.
    pub fn size(&self) -> [u32; 2] {
        self.size
    }

    fn write_uniforms(&self, queue: &wgpu::Queue) {
        let s = self.settings;
        let uniforms = EnvironmentUniforms {
            params: [
                s.intensity,
                s.rotation_rad.cos(),
                s.rotation_rad.sin(),
                (self.levels - 1) as f32,
            ],
        };
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&uniforms));
    }
}

/// The bind group of group 1 for `view` (a prefiltered map, or the 1x1 black stand-in).
pub(crate) fn bind_environment(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    uniforms: &wgpu::Buffer,
    view: &wgpu::TextureView,
    sampler: &wgpu::Sampler,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("glossy environment"),
        layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::TextureView(view),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::Sampler(sampler),
            },
        ],
    })
}

/// The environment of a frame without one: a black 1x1 map, so the filter keeps one layout.
pub(crate) fn empty_environment(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
) -> wgpu::BindGroup {
    let texture = mip_texture(device, "glossy no environment", [1, 1], 1);
    let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("glossy no environment"),
        size: size_of::<EnvironmentUniforms>() as u64,
        usage: wgpu::BufferUsages::UNIFORM,
        mapped_at_creation: false,
    });
    let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
    bind_environment(
        device,
        layout,
        &uniforms,
        &view,
        &equirect_sampler(device, "glossy no environment"),
    )
}

/// Writes the f32 texels into a staging texture and converts them into level 0 of `source`.
fn upload(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    encoder: &mut wgpu::CommandEncoder,
    prefilter: &Prefilter,
    source: &wgpu::Texture,
    image: &EquirectImage<'_>,
) {
    let extent = wgpu::Extent3d {
        width: image.width_px,
        height: image.height_px,
        depth_or_array_layers: 1,
    };
    let staging = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("glossy environment upload"),
        size: extent,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba32Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    queue.write_texture(
        staging.as_image_copy(),
        bytemuck::cast_slice(image.rgba_linear),
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(image.width_px * 16),
            rows_per_image: Some(image.height_px),
        },
        extent,
    );
    let staging_view = staging.create_view(&wgpu::TextureViewDescriptor::default());
    let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("glossy environment upload"),
        layout: &prefilter.convert_layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 1,
            resource: wgpu::BindingResource::TextureView(&staging_view),
        }],
    });
    let target = level_view(source, "glossy environment source level 0", 0);
    let mut pass = color_pass(
        encoder,
        "glossy environment upload",
        ColorTarget::clear(&target, wgpu::Color::BLACK),
        None,
        None,
    );
    pass.set_pipeline(&prefilter.convert);
    pass.set_bind_group(0, &bind, &[]);
    pass.draw(0..3, 0..1);
}

/// The box-filtered chain of the source, which the prefilter's samples read by solid angle.
fn source_chain(
    device: &wgpu::Device,
    encoder: &mut wgpu::CommandEncoder,
    prefilter: &Prefilter,
    source: &wgpu::Texture,
    sampler: &wgpu::Sampler,
    levels: u32,
) {
    // Binding 0 is in the layout but unread by the downsample shader; any uniform buffer fits.
    let unused = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("glossy environment chain (unused uniforms)"),
        size: size_of::<PrefilterUniforms>() as u64,
        usage: wgpu::BufferUsages::UNIFORM,
        mapped_at_creation: false,
    });
    for level in 1..levels {
        let above = level_view(source, "glossy environment source level", level - 1);
        let target = level_view(source, "glossy environment source level", level);
        let bind = prefilter_bind(device, prefilter, &unused, &above, sampler);
        let mut pass = color_pass(
            encoder,
            "glossy environment source chain",
            ColorTarget::clear(&target, wgpu::Color::BLACK),
            None,
            None,
        );
        pass.set_pipeline(&prefilter.downsample);
        pass.set_bind_group(0, &bind, &[]);
        pass.draw(0..3, 0..1);
    }
}

fn prefilter_bind(
    device: &wgpu::Device,
    prefilter: &Prefilter,
    uniforms: &wgpu::Buffer,
    view: &wgpu::TextureView,
    sampler: &wgpu::Sampler,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("glossy environment prefilter"),
        layout: &prefilter.layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::TextureView(view),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::Sampler(sampler),
            },
        ],
    })
}

/// Level 0 of the prefiltered map is the source itself (alpha 0: the mirror).
fn copy_level_zero(
    encoder: &mut wgpu::CommandEncoder,
    source: &wgpu::Texture,
    target: &wgpu::Texture,
    size: [u32; 2],
) {
    encoder.copy_texture_to_texture(
        source.as_image_copy(),
        target.as_image_copy(),
        wgpu::Extent3d {
            width: size[0],
            height: size[1],
            depth_or_array_layers: 1,
        },
    );
}

/// The GGX levels 1.. of the prefiltered map.
struct LobeLevels<'a> {
    prefilter: &'a Prefilter,
    source: &'a wgpu::Texture,
    target: &'a wgpu::Texture,
    sampler: &'a wgpu::Sampler,
    size: [u32; 2],
    source_levels: u32,
}

impl LobeLevels<'_> {
    /// Records levels `1..levels`; returns their uniform buffers, which must live until the
    /// encoder is submitted.
    fn record(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        levels: u32,
    ) -> Vec<wgpu::Buffer> {
        let source_view = self.source.create_view(&wgpu::TextureViewDescriptor {
            label: Some("glossy environment source chain"),
            ..Default::default()
        });
        let mut kept = Vec::new();
        for level in 1..levels {
            let perceptual = level as f32 / (levels - 1) as f32;
            let [w, h] = level_size(self.size, level);
            let uniforms = PrefilterUniforms {
                params: [
                    perceptual * perceptual,
                    PREFILTER_SAMPLES as f32,
                    (self.source_levels - 1) as f32,
                    0.0,
                ],
                sizes: [self.size[0] as f32, self.size[1] as f32, w as f32, h as f32],
            };
            let buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("glossy environment prefilter level"),
                size: size_of::<PrefilterUniforms>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            queue.write_buffer(&buffer, 0, bytemuck::bytes_of(&uniforms));
            let bind = prefilter_bind(device, self.prefilter, &buffer, &source_view, self.sampler);
            let target = level_view(self.target, "glossy environment prefiltered level", level);
            let mut pass = color_pass(
                encoder,
                "glossy environment prefilter",
                ColorTarget::clear(&target, wgpu::Color::BLACK),
                None,
                None,
            );
            pass.set_pipeline(&self.prefilter.lobe);
            pass.set_bind_group(0, &bind, &[]);
            pass.draw(0..3, 0..1);
            drop(pass);
            kept.push(buffer);
        }
        kept
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::layout_check::wgsl_layout;

    #[test]
    fn uniforms_match_the_wgsl() {
        let (size, members) = wgsl_layout(shaders::GGX_FILTER, "EnvironmentUniforms");
        assert_eq!(size, size_of::<EnvironmentUniforms>());
        assert_eq!(members, [("params".to_string(), 0)]);
        let (size, members) = wgsl_layout(shaders::PREFILTER, "PrefilterUniforms");
        assert_eq!(size, size_of::<PrefilterUniforms>());
        assert_eq!(
            members,
            [("params".to_string(), 0), ("sizes".to_string(), 16)]
        );
    }

    #[test]
    fn level_sizes_halve_down_to_one() {
        assert_eq!(level_size([512, 256], 0), [512, 256]);
        assert_eq!(level_size([512, 256], 5), [16, 8]);
        assert_eq!(level_size([4, 2], 3), [1, 1]);
        assert_eq!(full_chain([512, 256]), 10);
        assert_eq!(full_chain([4, 2]), 3);
    }

    #[test]
    fn bad_images_name_the_field() {
        let data = vec![0.0; 4 * 4 * 2];
        let ok = EquirectImage {
            width_px: 4,
            height_px: 2,
            rgba_linear: &data,
        };
        assert!(validate_image(&ok).is_ok());
        let short = EquirectImage {
            rgba_linear: &data[..8],
            ..ok
        };
        assert!(validate_image(&short)
            .unwrap_err()
            .to_string()
            .contains("floats"));
        let narrow = EquirectImage { width_px: 1, ..ok };
        assert!(validate_image(&narrow)
            .unwrap_err()
            .to_string()
            .contains("size"));
        let mut nan = data.clone();
        nan[3] = f32::NAN;
        let nan = EquirectImage {
            rgba_linear: &nan,
            ..ok
        };
        assert!(validate_image(&nan)
            .unwrap_err()
            .to_string()
            .contains("radiance"));
        let settings = EnvironmentSettings {
            intensity: -1.0,
            rotation_rad: 0.0,
        };
        assert!(settings
            .validate()
            .unwrap_err()
            .to_string()
            .contains("intensity"));
    }
}
