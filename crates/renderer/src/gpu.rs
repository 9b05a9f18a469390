//! Adapter and device selection: Vulkan first, then Metal, DX12 and GL, on whatever adapter
//! exists (a real GPU, or Mesa's lavapipe / llvmpipe on the CPU), and the device's loss: every
//! [`Gpu`] records wgpu's device-lost callback, so a caller can tell a lost device from any other
//! failure ([`Gpu::lost`]) and, in tests, lose it on purpose ([`Gpu::simulate_loss`]).

use crate::RenderError;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Which wgpu backend to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackendChoice {
    /// The first backend of Vulkan, Metal, DX12, GL that this build has and that offers an
    /// adapter.
    Auto,
    /// Vulkan only.
    Vulkan,
    /// Metal only (macOS, iOS).
    Metal,
    /// Direct3D 12 only (Windows).
    Dx12,
    /// OpenGL / GLES only.
    Gl,
}

impl BackendChoice {
    /// Every choice, in the order of the CLI's list.
    pub const ALL: [BackendChoice; 5] = [
        BackendChoice::Auto,
        BackendChoice::Vulkan,
        BackendChoice::Metal,
        BackendChoice::Dx12,
        BackendChoice::Gl,
    ];

    /// `auto`, `vulkan`, `metal`, `dx12` or `gl`.
    pub fn name(self) -> &'static str {
        match self {
            BackendChoice::Auto => "auto",
            BackendChoice::Vulkan => "vulkan",
            BackendChoice::Metal => "metal",
            BackendChoice::Dx12 => "dx12",
            BackendChoice::Gl => "gl",
        }
    }

    /// The wgpu backends tried, in order.
    fn attempts(self) -> &'static [wgpu::Backends] {
        match self {
            BackendChoice::Auto => &[
                wgpu::Backends::VULKAN,
                wgpu::Backends::METAL,
                wgpu::Backends::DX12,
                wgpu::Backends::GL,
            ],
            BackendChoice::Vulkan => &[wgpu::Backends::VULKAN],
            BackendChoice::Metal => &[wgpu::Backends::METAL],
            BackendChoice::Dx12 => &[wgpu::Backends::DX12],
            BackendChoice::Gl => &[wgpu::Backends::GL],
        }
    }
}

impl std::str::FromStr for BackendChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Self::ALL.iter().map(|b| b.name()).collect();
                format!(
                    "unknown backend `{s}` (expected one of {})",
                    names.join(", ")
                )
            })
    }
}

/// Lowercase names of the backends in `backends`.
fn backend_names(backends: wgpu::Backends) -> String {
    let names: Vec<&str> = [
        (wgpu::Backends::VULKAN, "vulkan"),
        (wgpu::Backends::METAL, "metal"),
        (wgpu::Backends::DX12, "dx12"),
        (wgpu::Backends::GL, "gl"),
    ]
    .into_iter()
    .filter(|(b, _)| backends.contains(*b))
    .map(|(_, name)| name)
    .collect();
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

/// A device and queue with what the renderer needs to know about them.
#[derive(Debug)]
pub struct Gpu {
    /// The instance the adapter came from (a viewer creates its surface from it).
    pub instance: wgpu::Instance,
    /// The chosen adapter.
    pub adapter: wgpu::Adapter,
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// Adapter name, driver and backend.
    pub info: wgpu::AdapterInfo,
    /// Why the device was lost, once wgpu's device-lost callback has said so.
    lost: Arc<Mutex<Option<String>>>,
    /// How long a wait for a frame may take ([`crate::FrameWatch`]).
    frame_timeout: Duration,
}

impl Gpu {
    /// Opens a device on the best adapter of `choice`, enabling clip distances and timestamp
    /// queries where the adapter has them. A backend this build of wgpu lacks on this platform
    /// (Metal off Apple, DX12 off Windows) is [`RenderError::BackendUnavailable`]; `Auto`
    /// skips it.
    pub fn new(choice: BackendChoice) -> Result<Self, RenderError> {
        let available = wgpu::Instance::enabled_backend_features();
        let mut reasons = Vec::new();
        for &backends in choice.attempts() {
            if !available.contains(backends) {
                if choice == BackendChoice::Auto {
                    continue;
                }
                return Err(RenderError::BackendUnavailable {
                    backend: choice.name(),
                    available: backend_names(available),
                });
            }
            match Self::open(backends) {
                Ok(gpu) => return Ok(gpu),
                Err(reason) => reasons.push(format!("{backends:?}: {reason}")),
            }
        }
        Err(RenderError::NoAdapter(reasons.join("; ")))
    }

    fn open(backends: wgpu::Backends) -> Result<Self, String> {
        let flags = wgpu::InstanceFlags::default().with_env();
        let (instance, adapter) = Self::pick(backends, flags)?;
        let info = adapter.get_info();
        // Mesa 22.3's lavapipe segfaults in vkCmdBeginDebugUtilsLabelEXT (seen on Debian 12):
        // on it, glossy-reflect's documented workaround, labels kept from the driver, unless
        // asked for with WGPU_DEBUG=1.
        let (instance, adapter) = if glossy_reflect::debug_groups_crash(&info)
            && flags.contains(wgpu::InstanceFlags::DEBUG)
            && std::env::var_os("WGPU_DEBUG").is_none()
        {
            drop(adapter);
            drop(instance);
            Self::pick(backends, flags | wgpu::InstanceFlags::DISCARD_HAL_LABELS)?
        } else {
            (instance, adapter)
        };
        pollster::block_on(Self::request(instance, adapter))
    }

    /// Opens a device on `adapter` of `instance` as [`Gpu::new`] does (the same features, limits
    /// and device-lost callback), without blocking: a browser cannot wait on a promise, so the
    /// web app (crates/web) picks its adapter itself (WebGPU, or WebGL2 on its canvas) and
    /// awaits this.
    pub async fn from_adapter(
        instance: wgpu::Instance,
        adapter: wgpu::Adapter,
    ) -> Result<Self, RenderError> {
        Self::request(instance, adapter)
            .await
            .map_err(|reason| RenderError::Gpu(format!("cannot open a device: {reason}")))
    }

    async fn request(instance: wgpu::Instance, adapter: wgpu::Adapter) -> Result<Self, String> {
        let wanted = wgpu::Features::CLIP_DISTANCES
            | wgpu::Features::TIMESTAMP_QUERY
            | wgpu::Features::FLOAT32_BLENDABLE
            | wgpu::Features::FLOAT32_FILTERABLE;
        let features = adapter.features() & wanted;
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("glossy device"),
                required_features: features,
                required_limits: adapter.limits(),
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await
            .map_err(|e| e.to_string())?;
        let info = adapter.get_info();
        // wgpu holds one device-lost callback per device; it is this one, so that the viewer,
        // `glossy render` and `glossy bench` all learn of a loss the same way.
        let lost = Arc::new(Mutex::new(None::<String>));
        let sink = lost.clone();
        device.set_device_lost_callback(move |reason, message| {
            let reason = match reason {
                wgpu::DeviceLostReason::Destroyed => "destroyed".to_string(),
                wgpu::DeviceLostReason::Unknown => "unknown reason".to_string(),
            };
            let text = if message.trim().is_empty() {
                reason
            } else {
                format!("{reason}: {}", message.trim())
            };
            if let Ok(mut slot) = sink.lock() {
                slot.get_or_insert(text);
            }
        });
        Ok(Self {
            instance,
            adapter,
            device,
            queue,
            info,
            lost,
            frame_timeout: crate::DEFAULT_FRAME_TIMEOUT,
        })
    }

    fn pick(
        backends: wgpu::Backends,
        flags: wgpu::InstanceFlags,
    ) -> Result<(wgpu::Instance, wgpu::Adapter), String> {
        let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle();
        descriptor.backends = backends;
        descriptor.flags = flags;
        let instance = wgpu::Instance::new(descriptor);
        let mut adapters = pollster::block_on(instance.enumerate_adapters(backends));
        if adapters.is_empty() {
            return Err("no adapter".into());
        }
        // A real GPU before a software rasteriser; the order is stable for equal kinds.
        let rank = |a: &wgpu::Adapter| match a.get_info().device_type {
            wgpu::DeviceType::DiscreteGpu => 0,
            wgpu::DeviceType::IntegratedGpu => 1,
            wgpu::DeviceType::VirtualGpu => 2,
            wgpu::DeviceType::Other => 3,
            wgpu::DeviceType::Cpu => 4,
        };
        adapters.sort_by_key(rank);
        let adapter = adapters.remove(0);
        Ok((instance, adapter))
    }

    /// Lowercase backend name: `vulkan`, `gl`, ...
    pub fn backend_name(&self) -> String {
        self.info.backend.to_string().to_lowercase()
    }

    /// Why the device was lost, if wgpu has reported it lost. wgpu reports a loss from its
    /// maintenance, so this turns `Some` after a `poll` or `submit` that follows the loss.
    pub fn lost(&self) -> Option<String> {
        self.lost.lock().ok().and_then(|slot| slot.clone())
    }

    /// Fails with [`RenderError::DeviceLost`] if the device has been lost.
    pub fn check_lost(&self) -> Result<(), RenderError> {
        match self.lost() {
            Some(reason) => Err(RenderError::DeviceLost(reason)),
            None => Ok(()),
        }
    }

    /// Loses the device on purpose, as a driver reset would, for tests of the paths that must
    /// survive or report it: `Device::destroy`, then a poll so that wgpu runs the device-lost
    /// callback now rather than at some later call.
    pub fn simulate_loss(&self) {
        self.device.destroy();
        // The poll's own result says nothing the callback does not.
        let _ = self.device.poll(wgpu::PollType::wait_indefinitely());
    }

    /// How long a wait for a frame may take before it fails with
    /// [`RenderError::FrameTimeout`] ([`crate::DEFAULT_FRAME_TIMEOUT`] unless set).
    pub fn frame_timeout(&self) -> Duration {
        self.frame_timeout
    }

    /// Sets [`frame_timeout`](Self::frame_timeout); zero is [`RenderError::FrameTimeoutRange`].
    pub fn set_frame_timeout(&mut self, timeout: Duration) -> Result<(), RenderError> {
        if timeout.is_zero() {
            return Err(RenderError::FrameTimeoutRange {
                seconds: timeout.as_secs_f64(),
            });
        }
        self.frame_timeout = timeout;
        Ok(())
    }

    /// The watch of a frame of `size` in `mode` ([`crate::Mode::name`]) on this device, its
    /// deadline [`frame_timeout`](Self::frame_timeout) from now.
    pub fn frame_watch(&self, size: [u32; 2], mode: &'static str) -> crate::FrameWatch {
        crate::FrameWatch::new(size, mode, self.frame_timeout)
    }

    /// Gives up a device whose frame timed out: it still runs that frame, and dropping its
    /// queue would wait for the queue to go idle (wgpu does), that is forever. So all of it is
    /// leaked, with whatever thread of the driver runs the frame, until the process ends.
    /// Leak what was made on it too (`std::mem::forget`): on GL, dropping any of it needs the
    /// context that the stuck submission holds, and wgpu panics after waiting for it.
    pub fn abandon(self) {
        std::mem::forget(self);
    }

    /// The largest texture side the device accepts.
    pub fn max_texture_side(&self) -> u32 {
        self.device.limits().max_texture_dimension_2d
    }
}
