//! Headless rendering: a frame into an off-screen sRGB texture, read back into an image, with
//! the wait for it bounded by the device's frame timeout ([`crate::FrameWatch`]).

use crate::frame::{FrameReport, RenderOptions, Renderer};
use crate::gpu::Gpu;
use crate::scene_gpu::GpuScene;
use crate::watchdog::{record_simulated_hang, FrameWatch};
use crate::RenderError;
use glossy_reflect::CameraView;

/// Colour format of headless renders (8-bit sRGB, what PNG stores).
pub const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

/// A [`OFFSCREEN_FORMAT`] texture of `size` that a frame is rendered into, then sampled (the
/// viewer's and the page's blit) or copied out ([`read_texture`]).
pub fn create_frame_texture(device: &wgpu::Device, label: &str, size: [u32; 2]) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: size[0],
            height: size[1],
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: OFFSCREEN_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    })
}

/// Renders one frame of `scene` and returns its pixels (RGBA8, sRGB, rows top to bottom). A
/// frame that does not finish within [`Gpu::frame_timeout`] is [`RenderError::FrameTimeout`].
pub fn render_to_image(
    gpu: &Gpu,
    renderer: &mut Renderer,
    scene: &GpuScene,
    camera: &CameraView,
    size: [u32; 2],
    options: &RenderOptions,
) -> Result<(image::RgbaImage, FrameReport), RenderError> {
    let [width, height] = size;
    let max = gpu.max_texture_side();
    if width == 0 || height == 0 || width > max || height > max {
        return Err(RenderError::InvalidSize { width, height, max });
    }
    let watch = gpu.frame_watch(size, options.mode.name());
    let device = &gpu.device;
    let texture = create_frame_texture(device, "offscreen colour", size);
    let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("offscreen frame"),
    });
    let report = renderer.render(
        device,
        &gpu.queue,
        &mut encoder,
        scene,
        camera,
        &view,
        size,
        options,
        None,
    )?;
    record_simulated_hang(device, &mut encoder, &view, OFFSCREEN_FORMAT);
    let image = read_texture(gpu, encoder, &texture, &watch)?;
    Ok((image, report))
}

/// Copies an RGBA8 texture of `watch`'s size into an image, finishing and submitting
/// `encoder` on the way; waits for the frame until `watch`'s deadline.
pub fn read_texture(
    gpu: &Gpu,
    mut encoder: wgpu::CommandEncoder,
    texture: &wgpu::Texture,
    watch: &FrameWatch,
) -> Result<image::RgbaImage, RenderError> {
    let size = watch.size;
    // On a lost device the readback buffer would be invalid, and mapping an invalid buffer
    // is a validation error (a panic under wgpu's default handler): name the loss instead.
    gpu.check_lost()?;
    let readback = Readback::record(&gpu.device, &mut encoder, texture, size);
    let submission = watch.submit(&gpu.queue, encoder.finish())?;
    // A loss during the frame: wgpu reports it from its maintenance, which this poll runs.
    let _ = gpu.device.poll(wgpu::PollType::Poll);
    gpu.check_lost()?;
    let (sender, receiver) = std::sync::mpsc::channel();
    readback
        .buffer()
        .map_async(wgpu::MapMode::Read, .., move |result| {
            let _ = sender.send(result);
        });
    let waited = watch.wait(&gpu.device, Some(submission));
    // On a lost device the copy never ran and the poll's or the mapping's error would only
    // say so vaguely: name the loss.
    gpu.check_lost()?;
    waited?;
    // The finished wait ran the mapping's callback.
    receiver
        .recv_timeout(watch.timeout)
        .map_err(|e| RenderError::Gpu(format!("the readback's mapping never came: {e}")))?
        .map_err(|e| RenderError::Gpu(e.to_string()))?;
    readback.to_image()
}

/// An RGBA8 texture's copy on its way to the CPU: a buffer with rows padded to wgpu's copy
/// alignment. [`read_texture`] maps it by blocking on the device; a browser, which cannot
/// block, awaits the mapping instead (crates/web). Either way [`to_image`](Self::to_image)
/// then unpads it.
#[derive(Debug)]
pub struct Readback {
    buffer: wgpu::Buffer,
    size: [u32; 2],
    padded_row_bytes: u32,
}

impl Readback {
    /// Records the copy of `texture` (RGBA8, `size`) into a new mappable buffer.
    pub fn record(
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        texture: &wgpu::Texture,
        size: [u32; 2],
    ) -> Self {
        let [width, height] = size;
        let unpadded = 4 * width;
        let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let padded = unpadded.div_ceil(align) * align;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("offscreen readback"),
            size: u64::from(padded) * u64::from(height),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded),
                    rows_per_image: Some(height),
                },
            },
            wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
        );
        Self {
            buffer,
            size,
            padded_row_bytes: padded,
        }
    }

    /// The buffer to map for reading once the copy is submitted.
    pub fn buffer(&self) -> &wgpu::Buffer {
        &self.buffer
    }

    /// The pixels (rows top to bottom) of the mapped buffer, which it unmaps.
    pub fn to_image(&self) -> Result<image::RgbaImage, RenderError> {
        let [width, height] = self.size;
        let unpadded = 4 * width;
        let mapped = self
            .buffer
            .get_mapped_range(..)
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        let mut pixels = Vec::with_capacity((unpadded * height) as usize);
        for row in mapped.chunks_exact(self.padded_row_bytes as usize) {
            pixels.extend_from_slice(&row[..unpadded as usize]);
        }
        drop(mapped);
        self.buffer.unmap();
        image::RgbaImage::from_raw(width, height, pixels)
            .ok_or_else(|| RenderError::Gpu("readback size mismatch".into()))
    }
}
