//! Bounded waits for frames (issue 25): every wait of the renderer's callers for a frame's
//! work goes through a [`FrameWatch`], which gives up at the frame's deadline with
//! [`RenderError::FrameTimeout`] rather than block forever on a driver that never finishes
//! (llvmpipe's anisotropic sampling did). Its [`submit`](FrameWatch::submit) runs the
//! submission on a thread of its own, since wgpu's GL backend executes the commands there and
//! llvmpipe's GL blocks in it (in the readback) until the frame is done; its
//! [`wait`](FrameWatch::wait) is `device.poll` with a timeout. The device then still runs the
//! frame, so it can only be abandoned ([`crate::Gpu::abandon`]).
//!
//! Tests need a frame that never finishes on any driver: with [`SIMULATE_HANG_ENV`] set,
//! [`record_simulated_hang`] adds a pass of 2^31 - 1 full-screen triangles whose fragment
//! shader loops up to a bound read from a uniform (u32::MAX), so that no compiler can see
//! through it. (llvmpipe cuts every loop at 65,535 iterations, nested ones together, so a loop
//! alone ends in a second; the instances make it some billions of those.)

use crate::RenderError;
use std::time::{Duration, Instant};
use wgpu::util::DeviceExt;

/// The frame timeout of a new [`crate::Gpu`]: generous, since a big frame on a CPU driver
/// takes seconds, and the point is only that no frame waits forever.
pub const DEFAULT_FRAME_TIMEOUT: Duration = Duration::from_secs(60);

/// Environment variable that makes every frame of `glossy render`, `bench` and `view` hang
/// (any non-empty value but `0`), to test the watchdog.
pub const SIMULATE_HANG_ENV: &str = "GLOSSY_SIMULATE_HANG";

/// What a wait for a frame is bounded by, and what its error names. Native only: its deadline
/// is std's clock and its submission a thread, neither of which a browser has (the web app
/// awaits its frames instead).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameWatch {
    /// The frame's size in pixels.
    pub size: [u32; 2],
    /// The frame's mode ([`crate::Mode::name`]).
    pub mode: &'static str,
    /// How long the frame may take, from the watch's making to the end of its wait.
    pub timeout: Duration,
    deadline: Instant,
}

impl FrameWatch {
    /// The watch of a frame of `size` in `mode` that may take `timeout` from now.
    pub fn new(size: [u32; 2], mode: &'static str, timeout: Duration) -> Self {
        Self {
            size,
            mode,
            timeout,
            deadline: Instant::now() + timeout,
        }
    }

    /// Time left before the deadline (at least a millisecond, so a late wait still looks once).
    fn remaining(&self) -> Duration {
        self.deadline
            .saturating_duration_since(Instant::now())
            .max(Duration::from_millis(1))
    }

    /// Submits `commands` to `queue` on a thread of its own and waits for the submission to
    /// return until the deadline ([`RenderError::FrameTimeout`] past it). wgpu's GL backend
    /// runs the commands in the submission, and a frame llvmpipe never finishes blocks it
    /// there for good; the thread is then left to it.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn submit(
        &self,
        queue: &wgpu::Queue,
        commands: wgpu::CommandBuffer,
    ) -> Result<wgpu::SubmissionIndex, RenderError> {
        let queue = queue.clone();
        let (sender, receiver) = std::sync::mpsc::channel();
        std::thread::Builder::new()
            .name("glossy submit".into())
            .spawn(move || {
                // The receiver is gone only after a timeout; the index is then of no use.
                let _ = sender.send(queue.submit([commands]));
            })
            .map_err(|e| RenderError::Gpu(format!("cannot start the submission's thread: {e}")))?;
        receiver
            .recv_timeout(self.remaining())
            .map_err(|_| self.timed_out())
    }

    /// In a browser: the submission itself (wgpu's WebGPU and WebGL objects are not `Send`, and
    /// the browser's queue does not block in it).
    #[cfg(target_arch = "wasm32")]
    pub fn submit(
        &self,
        queue: &wgpu::Queue,
        commands: wgpu::CommandBuffer,
    ) -> Result<wgpu::SubmissionIndex, RenderError> {
        Ok(queue.submit([commands]))
    }

    /// Waits until the device has finished `submission` (the latest submission with `None`),
    /// and has run the callbacks of what it finished (buffer mappings), or fails with
    /// [`RenderError::FrameTimeout`] at the deadline.
    pub fn wait(
        &self,
        device: &wgpu::Device,
        submission: Option<wgpu::SubmissionIndex>,
    ) -> Result<(), RenderError> {
        let polled = device.poll(wgpu::PollType::Wait {
            submission_index: submission,
            timeout: Some(self.remaining()),
        });
        match polled {
            Ok(_) => Ok(()),
            Err(wgpu::PollError::Timeout) => Err(self.timed_out()),
            Err(e) => Err(RenderError::Gpu(e.to_string())),
        }
    }

    /// The error of this frame not finishing in time.
    pub fn timed_out(&self) -> RenderError {
        RenderError::FrameTimeout {
            width: self.size[0],
            height: self.size[1],
            mode: self.mode,
            timeout_s: self.timeout.as_secs_f64(),
        }
    }
}

/// Whether [`SIMULATE_HANG_ENV`] asks for hanging frames.
pub fn simulate_hang() -> bool {
    std::env::var_os(SIMULATE_HANG_ENV).is_some_and(|v| !v.is_empty() && v != "0")
}

/// The never-ending pass's shader: a full-screen triangle whose every pixel runs a loop of
/// `iterations` steps (u32::MAX from the uniform buffer), with a result that is written out so
/// that the loop cannot be optimised away.
const HANG_SHADER: &str = r#"
struct Hang {
    iterations: u32,
    seed: f32,
}

@group(0) @binding(0) var<uniform> hang: Hang;

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((index << 1u) & 2u), f32(index & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

@fragment
fn fs_main(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    var x = fract(position.x * hang.seed + position.y);
    for (var i = 0u; i < hang.iterations; i++) {
        x = fract(x * 1.618034 + hang.seed);
    }
    return vec4<f32>(x, x, x, 1.0);
}
"#;

/// Records the never-ending pass into `output` (of `format`) when [`simulate_hang`] says so;
/// nothing otherwise. Its pipeline is made per call: it is a test's, and its frame never ends.
pub fn record_simulated_hang(
    device: &wgpu::Device,
    encoder: &mut wgpu::CommandEncoder,
    output: &wgpu::TextureView,
    format: wgpu::TextureFormat,
) {
    if !simulate_hang() {
        return;
    }
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("simulated hang"),
        source: wgpu::ShaderSource::Wgsl(HANG_SHADER.into()),
    });
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("simulated hang"),
        layout: None,
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[Some(format.into())],
        }),
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        multiview_mask: None,
        cache: None,
    });
    let mut uniforms = [0u8; 16];
    uniforms[..4].copy_from_slice(&u32::MAX.to_le_bytes());
    uniforms[4..8].copy_from_slice(&0.37f32.to_le_bytes());
    let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("simulated hang"),
        contents: &uniforms,
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("simulated hang"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: buffer.as_entire_binding(),
        }],
    });
    let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("simulated hang"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: output,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Load,
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: None,
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    });
    pass.set_pipeline(&pipeline);
    pass.set_bind_group(0, &bind_group, &[]);
    // i32::MAX: GL takes the count as a signed GLsizei.
    pass.draw(0..3, 0..i32::MAX as u32);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hang_shader_is_valid_wgsl() {
        let module = naga::front::wgsl::parse_str(HANG_SHADER).expect("parse");
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        )
        .validate(&module)
        .expect("validate");
    }

    #[test]
    fn a_timeout_names_size_mode_and_seconds() {
        let watch = FrameWatch::new([223, 48], "glossy", Duration::from_millis(2500));
        let text = watch.timed_out().to_string();
        assert!(
            text.contains("223x48") && text.contains("glossy") && text.contains("2.5 s"),
            "{text}"
        );
    }
}
