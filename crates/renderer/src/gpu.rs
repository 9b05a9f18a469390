//! Adapter and device selection: Vulkan first, then GL, on whatever adapter exists (a real GPU,
//! or Mesa's lavapipe / llvmpipe on the CPU), and the device's loss: every [`Gpu`] records
//! wgpu's device-lost callback, so a caller can tell a lost device from any other failure
//! ([`Gpu::lost`]) and, in tests, lose it on purpose ([`Gpu::simulate_loss`]).

use crate::RenderError;
use std::sync::{Arc, Mutex};

/// Which wgpu backend to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackendChoice {
    /// Vulkan if any adapter offers it, else GL.
    Auto,
    /// Vulkan only.
    Vulkan,
    /// OpenGL / GLES only.
    Gl,
}

impl std::str::FromStr for BackendChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "auto" => Ok(Self::Auto),
            "vulkan" => Ok(Self::Vulkan),
            "gl" => Ok(Self::Gl),
            other => Err(format!(
                "unknown backend `{other}` (expected auto, vulkan or gl)"
            )),
        }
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
}

impl Gpu {
    /// Opens a device on the best adapter of `choice`, enabling clip distances and timestamp
    /// queries where the adapter has them.
    pub fn new(choice: BackendChoice) -> Result<Self, RenderError> {
        let attempts: &[wgpu::Backends] = match choice {
            BackendChoice::Auto => &[wgpu::Backends::VULKAN, wgpu::Backends::GL],
            BackendChoice::Vulkan => &[wgpu::Backends::VULKAN],
            BackendChoice::Gl => &[wgpu::Backends::GL],
        };
        let mut reasons = Vec::new();
        for &backends in attempts {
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
        // Mesa 22.3's lavapipe segfaults in vkCmdBeginDebugUtilsLabelEXT on our reflection
        // frames (seen on Debian 12), so debug labels reach it only when asked for with
        // WGPU_DEBUG=1.
        let lavapipe =
            info.backend == wgpu::Backend::Vulkan && info.device_type == wgpu::DeviceType::Cpu;
        let (instance, adapter) = if lavapipe
            && flags.contains(wgpu::InstanceFlags::DEBUG)
            && std::env::var_os("WGPU_DEBUG").is_none()
        {
            drop(adapter);
            drop(instance);
            Self::pick(backends, flags - wgpu::InstanceFlags::DEBUG)?
        } else {
            (instance, adapter)
        };
        let wanted = wgpu::Features::CLIP_DISTANCES
            | wgpu::Features::TIMESTAMP_QUERY
            | wgpu::Features::FLOAT32_BLENDABLE
            | wgpu::Features::FLOAT32_FILTERABLE;
        let features = adapter.features() & wanted;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("glossy device"),
            required_features: features,
            required_limits: adapter.limits(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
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

    /// The largest texture side the device accepts.
    pub fn max_texture_side(&self) -> u32 {
        self.device.limits().max_texture_dimension_2d
    }
}
