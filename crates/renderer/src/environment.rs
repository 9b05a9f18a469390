//! The scene's environment (docs/environment.md): where its radiance comes from (a file, the
//! built-in `studio`, a constant colour), decoded into linear equirectangular texels for
//! glossy-reflect's [`EnvironmentMap`], and the background pass that draws it behind the
//! scene. The floor reflects it through glossy-reflect's environment term.

use crate::RenderError;
use glossy_reflect::{
    fullscreen::FullscreenPipeline, shaders, EnvironmentMap, EnvironmentSettings, EquirectImage,
    GlossyReflector,
};
use std::path::{Path, PathBuf};

/// Where a scene's environment comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum EnvironmentSource {
    /// No environment: the floor reflects nothing where the mirrored scene is empty.
    None,
    /// The built-in procedural studio: a soft sky, a grey ground and two soft boxes.
    Studio,
    /// A constant linear radiance.
    Color([f32; 3]),
    /// An equirectangular linear HDR file: Radiance `.hdr` or OpenEXR `.exr`.
    File(PathBuf),
}

/// Parses `r,g,b` of linear components, finite and >= 0.
pub fn parse_rgb(text: &str) -> Result<[f32; 3], String> {
    let parts: Vec<&str> = text.split(',').collect();
    let values: Vec<f32> = parts
        .iter()
        .map(|p| p.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("`{text}` is not three numbers r,g,b"))?;
    match values.as_slice() {
        [r, g, b] if values.iter().all(|v| v.is_finite() && *v >= 0.0) => Ok([*r, *g, *b]),
        [_, _, _] => Err(format!(
            "colour `{text}`: each component must be finite and >= 0"
        )),
        _ => Err(format!("`{text}` is not three numbers r,g,b")),
    }
}

impl std::str::FromStr for EnvironmentSource {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "none" => Ok(Self::None),
            "studio" => Ok(Self::Studio),
            "" => {
                Err("the environment is empty (expected FILE, studio, color:r,g,b or none)".into())
            }
            _ => match s.strip_prefix("color:") {
                Some(rgb) => parse_rgb(rgb).map(Self::Color),
                None => Ok(Self::File(PathBuf::from(s))),
            },
        }
    }
}

impl std::fmt::Display for EnvironmentSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::None => write!(f, "none"),
            Self::Studio => write!(f, "studio"),
            Self::Color([r, g, b]) => write!(f, "color:{r},{g},{b}"),
            Self::File(path) => write!(f, "{}", path.display()),
        }
    }
}

/// What the main pass shows behind the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Background {
    /// The environment itself, sharp.
    Environment,
    /// The environment at the prefiltered level of GGX alpha [`BLURRED_BACKGROUND_ALPHA`].
    Blurred,
    /// A constant linear colour.
    Color([f32; 3]),
}

/// The lobe width of [`Background::Blurred`]: perceptual roughness 0.5.
pub const BLURRED_BACKGROUND_ALPHA: f32 = 0.25;

impl std::str::FromStr for Background {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "environment" => Ok(Self::Environment),
            "blurred" => Ok(Self::Blurred),
            _ => match s.strip_prefix("color:") {
                Some(rgb) => parse_rgb(rgb).map(Self::Color),
                None => Err(format!(
                    "unknown background `{s}` (expected environment, blurred or color:r,g,b)"
                )),
            },
        }
    }
}

/// Decoded linear texels of an environment, RGBA rows from the top (+Y).
#[derive(Clone, Debug, PartialEq)]
pub struct EquirectTexels {
    /// Width in texels.
    pub width_px: u32,
    /// Height in texels.
    pub height_px: u32,
    /// `width_px * height_px` RGBA texels.
    pub rgba_linear: Vec<f32>,
}

impl EquirectTexels {
    /// The view glossy-reflect's [`EnvironmentMap::new`] takes.
    pub fn as_image(&self) -> EquirectImage<'_> {
        EquirectImage {
            width_px: self.width_px,
            height_px: self.height_px,
            rgba_linear: &self.rgba_linear,
        }
    }
}

/// Size of the built-in studio.
const STUDIO_SIZE: [u32; 2] = [256, 128];

/// The built-in studio: a sky brightening towards the zenith, a darker ground, and two soft
/// rectangular boxes up to the left and right of -Z, each about 9 times the sky's radiance, so
/// a glossy floor shows a highlight and a horizon without any file.
pub fn studio() -> EquirectTexels {
    let [w, h] = STUDIO_SIZE;
    let mut rgba = Vec::with_capacity((w * h * 4) as usize);
    for y in 0..h {
        let theta = (y as f32 + 0.5) / h as f32 * std::f32::consts::PI;
        let elevation = std::f32::consts::FRAC_PI_2 - theta;
        for x in 0..w {
            let phi = (x as f32 + 0.5) / w as f32 * std::f32::consts::TAU;
            rgba.extend_from_slice(&studio_radiance(elevation, phi));
            rgba.push(1.0);
        }
    }
    EquirectTexels {
        width_px: w,
        height_px: h,
        rgba_linear: rgba,
    }
}

fn studio_radiance(elevation: f32, phi: f32) -> [f32; 3] {
    let up = elevation.sin();
    if up < 0.0 {
        // The ground: warm grey, a little brighter at the horizon.
        let g = 0.18 + 0.12 * (1.0 + up);
        return [g, g * 0.97, g * 0.92];
    }
    let sky = 0.55 + 0.45 * up;
    let mut rgb = [sky * 0.92, sky * 0.96, sky];
    // Two soft boxes at 35 degrees elevation, 50 degrees either side of -Z (phi = 0 is -Z).
    for centre in [-50.0_f32.to_radians(), 50.0_f32.to_radians()] {
        let d_phi = ((phi - centre + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU))
            - std::f32::consts::PI;
        let d_el = elevation - 35.0_f32.to_radians();
        let inside = (d_phi.abs() < 0.30) && (d_el.abs() < 0.18);
        if inside {
            rgb = rgb.map(|c| c + 8.0);
        }
    }
    rgb
}

/// Reads an equirectangular `.hdr` or `.exr` file into linear texels. Every failure names the
/// file and what to do.
pub fn read_equirect(path: &Path) -> Result<EquirectTexels, RenderError> {
    let fail = |what: String| RenderError::Environment {
        path: path.to_path_buf(),
        reason: what,
    };
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let format =
        match extension.as_deref() {
            Some("hdr") => image::ImageFormat::Hdr,
            Some("exr") => image::ImageFormat::OpenExr,
            _ => return Err(fail(
                "is not a .hdr or .exr file (give an equirectangular Radiance HDR or OpenEXR map)"
                    .into(),
            )),
        };
    let bytes = std::fs::read(path).map_err(|e| fail(format!("cannot be read: {e}")))?;
    let decoded = image::load_from_memory_with_format(&bytes, format).map_err(|e| {
        let text = e.to_string();
        if format == image::ImageFormat::OpenExr && text.to_ascii_lowercase().contains("compress")
        {
            fail(format!(
                "uses an OpenEXR compression this decoder lacks ({text}); re-save it with ZIP, PIZ or no compression, or as .hdr"
            ))
        } else {
            fail(format!("is not a readable {} image: {text}", format_name(format)))
        }
    })?;
    let rgba = decoded.into_rgba32f();
    let (width_px, height_px) = rgba.dimensions();
    Ok(EquirectTexels {
        width_px,
        height_px,
        rgba_linear: rgba.into_raw(),
    })
}

fn format_name(format: image::ImageFormat) -> &'static str {
    match format {
        image::ImageFormat::OpenExr => "OpenEXR",
        _ => "Radiance HDR",
    }
}

/// The texels of `source` (`None` for [`EnvironmentSource::None`]).
pub fn load(source: &EnvironmentSource) -> Result<Option<EquirectTexels>, RenderError> {
    Ok(match source {
        EnvironmentSource::None => None,
        EnvironmentSource::Studio => Some(studio()),
        EnvironmentSource::Color(rgb) => Some(EquirectTexels {
            width_px: 4,
            height_px: 2,
            rgba_linear: [rgb[0], rgb[1], rgb[2], 1.0].repeat(8),
        }),
        EnvironmentSource::File(path) => Some(read_equirect(path)?),
    })
}

/// A scene's environment on the GPU: the prefiltered map and what the background shows.
#[derive(Debug)]
pub struct SceneEnvironment {
    /// The prefiltered map the floors reflect.
    pub map: EnvironmentMap,
    /// What the main pass draws behind the scene.
    pub background: Background,
    /// The map's diffuse irradiance, which lights glTF materials (crate::ibl).
    pub irradiance: crate::ibl::IrradianceSh,
}

impl SceneEnvironment {
    /// Prefilters `texels` (once; keep the result for as long as the map is in use).
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        reflector: &GlossyReflector,
        texels: &EquirectTexels,
        settings: EnvironmentSettings,
        background: Background,
    ) -> Result<Self, RenderError> {
        let map = EnvironmentMap::new(device, queue, reflector, &texels.as_image(), settings)?;
        let irradiance = crate::ibl::IrradianceSh::from_texels(texels);
        Ok(Self {
            map,
            background,
            irradiance,
        })
    }
}

/// Keep in sync with `BackgroundUniforms` in background.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct BackgroundUniforms {
    world_from_clip: [[f32; 4]; 4],
    /// x: GGX alpha of the level shown; yzw: unused.
    params: [f32; 4],
    /// A plane (unit normal, offset) to mirror each pixel's direction about, for a mirrored
    /// view drawn with the main camera's pixels; a zero normal mirrors nothing.
    mirror_plane: [f32; 4],
}
const _: () = assert!(size_of::<BackgroundUniforms>() == 96);

/// background.wgsl, which [`background_shader`] puts after glossy-reflect's environment
/// lookup.
const BACKGROUND_WGSL: &str = include_str!("background.wgsl");

/// The background pass's WGSL: environment.wgsl's lookup, then background.wgsl.
pub fn background_shader() -> String {
    format!("{}{}", shaders::ENVIRONMENT, BACKGROUND_WGSL)
}

/// The pass that draws the environment behind the scene: first in the main pass, with depth
/// and stencil untouched, so the scene draws over it; and first in a peer technique's mirrored
/// view, the way three.js, drei and UE put the sky into their reflections.
#[derive(Debug)]
pub(crate) struct BackgroundPass {
    pipeline: wgpu::RenderPipeline,
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

impl BackgroundPass {
    pub(crate) fn new(
        device: &wgpu::Device,
        reflector: &GlossyReflector,
        output_format: wgpu::TextureFormat,
        depth_format: wgpu::TextureFormat,
    ) -> Self {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("background"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: wgpu::BufferSize::new(size_of::<BackgroundUniforms>() as u64),
                },
                count: None,
            }],
        });
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("background uniforms"),
            size: size_of::<BackgroundUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("background"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            }],
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("background"),
            source: wgpu::ShaderSource::Wgsl(background_shader().into()),
        });
        // Drawn first: no depth test, no depth or stencil write, so what the scene writes
        // (the floor's stencil reference included) is all the scene's.
        let keep = wgpu::StencilFaceState {
            compare: wgpu::CompareFunction::Always,
            fail_op: wgpu::StencilOperation::Keep,
            depth_fail_op: wgpu::StencilOperation::Keep,
            pass_op: wgpu::StencilOperation::Keep,
        };
        let pipeline = reflector.fullscreen().pipeline(
            device,
            &FullscreenPipeline {
                label: "background",
                bind_group_layouts: &[&layout, reflector.environment_layout()],
                module: &module,
                fragment_entry: "fs_main",
                constants: &[],
                target: output_format.into(),
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: depth_format,
                    depth_write_enabled: Some(false),
                    depth_compare: Some(wgpu::CompareFunction::Always),
                    stencil: wgpu::StencilState {
                        front: keep,
                        back: keep,
                        read_mask: 0,
                        write_mask: 0,
                    },
                    bias: wgpu::DepthBiasState::default(),
                }),
                sample_count: 1,
            },
        );
        Self {
            pipeline,
            uniforms,
            bind_group,
        }
    }

    /// Uploads the camera, the level and the mirror plane (`None`: the camera's own view) for
    /// this frame.
    pub(crate) fn prepare(
        &self,
        queue: &wgpu::Queue,
        world_from_clip: glam::Mat4,
        alpha: f32,
        mirror_plane: Option<glam::Vec4>,
    ) {
        let uniforms = BackgroundUniforms {
            world_from_clip: world_from_clip.to_cols_array_2d(),
            params: [alpha, 0.0, 0.0, 0.0],
            mirror_plane: mirror_plane.unwrap_or(glam::Vec4::ZERO).to_array(),
        };
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&uniforms));
    }

    /// Draws the background into `pass` (the main pass, before the scene).
    pub(crate) fn draw(&self, pass: &mut wgpu::RenderPass<'_>, map: &EnvironmentMap) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.set_bind_group(1, map.bind_group(), &[]);
        pass.draw(0..3, 0..1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn background_uniforms_match_the_wgsl() {
        let (size, offsets) =
            crate::layout_check::wgsl_layout(&background_shader(), "BackgroundUniforms");
        assert_eq!(size, size_of::<BackgroundUniforms>());
        assert_eq!(
            offsets,
            [
                ("world_from_clip".to_string(), 0),
                ("params".to_string(), 64),
                ("mirror_plane".to_string(), 80),
            ]
        );
    }

    #[test]
    fn sources_parse() {
        assert_eq!("none".parse(), Ok(EnvironmentSource::None));
        assert_eq!("studio".parse(), Ok(EnvironmentSource::Studio));
        assert_eq!(
            "color:0.5,0.25,1".parse(),
            Ok(EnvironmentSource::Color([0.5, 0.25, 1.0]))
        );
        assert!("color:1,2".parse::<EnvironmentSource>().is_err());
        assert!("color:-1,0,0".parse::<EnvironmentSource>().is_err());
        assert_eq!(
            "sky.hdr".parse(),
            Ok(EnvironmentSource::File(PathBuf::from("sky.hdr")))
        );
        assert_eq!("blurred".parse(), Ok(Background::Blurred));
        assert!("sky".parse::<Background>().is_err());
    }

    #[test]
    fn studio_has_a_bright_box_above_the_horizon_and_a_dark_ground() {
        let s = studio();
        let texel = |x: u32, y: u32| {
            let i = ((y * s.width_px + x) * 4) as usize;
            s.rgba_linear[i]
        };
        let [w, h] = STUDIO_SIZE;
        // Elevation 35 degrees is row (90 - 35) / 180 * h; azimuth 50 degrees is column
        // 50 / 360 * w.
        let row = ((55.0 / 180.0) * h as f32) as u32;
        let col = ((50.0 / 360.0) * w as f32) as u32;
        assert!(texel(col, row) > 8.0);
        assert!(texel(w / 2, h - 2) < 0.35);
        assert!(texel(w / 2, 1) > 0.9);
    }

    #[test]
    fn unreadable_files_name_the_file() {
        let err = read_equirect(Path::new("/nonexistent/sky.hdr")).unwrap_err();
        assert!(err.to_string().contains("/nonexistent/sky.hdr"), "{err}");
        let err = read_equirect(Path::new("sky.png")).unwrap_err();
        assert!(err.to_string().contains(".hdr or .exr"), "{err}");
    }
}
