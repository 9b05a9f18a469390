//! Driver workarounds chosen from the adapter: the scene samplers' anisotropy, which llvmpipe
//! (Mesa's CPU rasteriser, behind both lavapipe and GL) cannot be trusted with (issue 25,
//! docs/robustness.md), and its environment override for reproducing the hang.

use crate::RenderError;

/// Anisotropic filtering of the scene's trilinear samplers where the driver is sound.
pub const DEFAULT_ANISOTROPY: u16 = 8;

/// The largest anisotropy wgpu accepts.
pub const MAX_ANISOTROPY: u16 = 16;

/// Environment variable that forces the scene samplers' anisotropy (1 to
/// [`MAX_ANISOTROPY`]) on any driver, e.g. `GLOSSY_ANISOTROPY=8` to see llvmpipe's hang.
pub const ANISOTROPY_ENV: &str = "GLOSSY_ANISOTROPY";

/// Whether anisotropic sampling can hang a frame on this adapter: Mesa's llvmpipe, which
/// lavapipe (Vulkan) and the GL driver share. Its anisotropic path never finished some frames
/// of the cathedral (`--view paper --size 223x48` among them); with anisotropy 1 they take
/// about a second. Told apart by name ("llvmpipe (LLVM 15.0.6, 256 bits)" under both APIs),
/// by lavapipe's driver name, or as a CPU device of a Mesa driver.
pub fn anisotropic_sampling_hangs(info: &wgpu::AdapterInfo) -> bool {
    let mesa = info.driver_info.contains("Mesa") || info.driver.contains("Mesa");
    info.name.contains("llvmpipe")
        || info.driver == "llvmpipe"
        || (mesa && info.device_type == wgpu::DeviceType::Cpu)
}

/// The anisotropy of the scene's trilinear samplers on the adapter of `info`: 1 where
/// [`anisotropic_sampling_hangs`], else [`DEFAULT_ANISOTROPY`], unless [`ANISOTROPY_ENV`] sets
/// it.
pub fn scene_anisotropy(info: &wgpu::AdapterInfo) -> Result<u16, RenderError> {
    match std::env::var(ANISOTROPY_ENV) {
        Ok(value) => parse_anisotropy(&value),
        Err(std::env::VarError::NotPresent) => Ok(if anisotropic_sampling_hangs(info) {
            1
        } else {
            DEFAULT_ANISOTROPY
        }),
        Err(std::env::VarError::NotUnicode(value)) => Err(RenderError::Anisotropy {
            value: value.to_string_lossy().into_owned(),
            max: MAX_ANISOTROPY,
        }),
    }
}

fn parse_anisotropy(value: &str) -> Result<u16, RenderError> {
    value
        .trim()
        .parse::<u16>()
        .ok()
        .filter(|v| (1..=MAX_ANISOTROPY).contains(v))
        .ok_or_else(|| RenderError::Anisotropy {
            value: value.to_owned(),
            max: MAX_ANISOTROPY,
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn adapter(
        name: &str,
        driver: &str,
        driver_info: &str,
        kind: wgpu::DeviceType,
    ) -> wgpu::AdapterInfo {
        wgpu::AdapterInfo {
            name: name.into(),
            driver: driver.into(),
            driver_info: driver_info.into(),
            device_type: kind,
            ..lavapipe()
        }
    }

    /// What wgpu reports for lavapipe on Debian 12.
    fn lavapipe() -> wgpu::AdapterInfo {
        let mut info = wgpu::AdapterInfo::new(wgpu::DeviceType::Cpu, wgpu::Backend::Vulkan);
        info.name = "llvmpipe (LLVM 15.0.6, 256 bits)".into();
        info.driver = "llvmpipe".into();
        info.driver_info = "Mesa 22.3.6 (LLVM 15.0.6)".into();
        info
    }

    #[test]
    fn llvmpipe_is_recognised_under_vulkan_and_gl() {
        assert!(anisotropic_sampling_hangs(&lavapipe()));
        let gl = adapter(
            "llvmpipe (LLVM 15.0.6, 256 bits)",
            "",
            "4.5 (Core Profile) Mesa 22.3.6",
            wgpu::DeviceType::Other,
        );
        assert!(anisotropic_sampling_hangs(&gl));
        let softpipe = adapter("softpipe", "", "3.3 Mesa 22.3.6", wgpu::DeviceType::Cpu);
        assert!(anisotropic_sampling_hangs(&softpipe));
    }

    #[test]
    fn real_gpus_keep_their_anisotropy() {
        let radv = adapter(
            "AMD Radeon RX 6600 (RADV NAVI23)",
            "radv",
            "Mesa 22.3.6",
            wgpu::DeviceType::DiscreteGpu,
        );
        assert!(!anisotropic_sampling_hangs(&radv));
        let nvidia = adapter(
            "NVIDIA GeForce RTX 3060",
            "NVIDIA",
            "535.54.03",
            wgpu::DeviceType::DiscreteGpu,
        );
        assert!(!anisotropic_sampling_hangs(&nvidia));
        // A CPU device that is not Mesa's (WARP) is not known to hang.
        let warp = adapter(
            "Microsoft Basic Render Driver",
            "",
            "",
            wgpu::DeviceType::Cpu,
        );
        assert!(!anisotropic_sampling_hangs(&warp));
    }

    #[test]
    fn the_override_takes_1_to_16_only() {
        assert_eq!(parse_anisotropy("8").ok(), Some(8));
        assert_eq!(parse_anisotropy(" 1 ").ok(), Some(1));
        assert_eq!(parse_anisotropy("16").ok(), Some(16));
        for bad in ["0", "17", "-1", "", "eight", "2.5"] {
            let error = parse_anisotropy(bad).expect_err(bad).to_string();
            assert!(
                error.contains(ANISOTROPY_ENV) && error.contains("1..=16"),
                "{error}"
            );
        }
    }
}
