//! Adapter and device selection: Vulkan first, then GL, on whatever adapter exists (a real GPU,
//! or Mesa's lavapipe / llvmpipe on the CPU).

use crate::RenderError;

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
        Ok(Self {
            instance,
            adapter,
            device,
            queue,
            info,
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

    /// The largest texture side the device accepts.
    pub fn max_texture_side(&self) -> u32 {
        self.device.limits().max_texture_dimension_2d
    }
}
