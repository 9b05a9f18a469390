//! Adapter and device selection: Vulkan first, then Metal, DX12 and GL, on whatever adapter
//! exists (a real GPU, or Mesa's lavapipe / llvmpipe on the CPU).

use crate::RenderError;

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
