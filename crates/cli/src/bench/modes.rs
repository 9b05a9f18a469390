//! The modes `glossy bench` times: each a name and how it sets the render options. This module
//! needs nothing of the CLI's own, so that `args` can take `--modes`'s default from it without
//! an import circle.

use glossy_reflect::{Attenuation, ModelKind, PlaneOrientation};
use glossy_renderer::{Mode, RenderOptions};

/// A benchmark mode: a name and how it sets the render options.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BenchMode {
    /// The name on the command line and in the reports.
    pub name: &'static str,
    /// What the mode is, for `--help` and the markdown table.
    pub description: &'static str,
    mode: Mode,
    /// The reflection model of a glossy mode.
    model: Option<ModelKind>,
    attenuation: Option<Attenuation>,
}

/// Every mode, in report order: the paper's four columns first.
pub const MODES: &[BenchMode] = &[
    BenchMode {
        name: "none",
        description: "no reflection (paper: no mirror)",
        mode: Mode::None,
        model: None,
        attenuation: None,
    },
    BenchMode {
        name: "mirror",
        description: "perfect mirror, full resolution (paper: perfect mirror)",
        mode: Mode::Mirror,
        model: None,
        attenuation: None,
    },
    BenchMode {
        name: "glossy-64",
        description: "the paper's glossy reflection, 64 attenuation planes",
        mode: Mode::Glossy,
        model: Some(ModelKind::Paper),
        attenuation: Some(Attenuation::Planes {
            count: 64,
            orientation: PlaneOrientation::Tilted,
        }),
    },
    BenchMode {
        name: "glossy-128",
        description: "the paper's glossy reflection, 128 attenuation planes",
        mode: Mode::Glossy,
        model: Some(ModelKind::Paper),
        attenuation: Some(Attenuation::Planes {
            count: 128,
            orientation: PlaneOrientation::Tilted,
        }),
    },
    BenchMode {
        name: "glossy-analytic",
        description: "glossy reflection, exact per-pixel attenuation instead of planes",
        mode: Mode::Glossy,
        model: Some(ModelKind::Paper),
        attenuation: Some(Attenuation::Analytic),
    },
    BenchMode {
        name: "ggx",
        description: "GGX model: lobe energy per pixel, depth-gated anisotropic filter (--roughness)",
        mode: Mode::Glossy,
        model: Some(ModelKind::Ggx),
        attenuation: None,
    },
    BenchMode {
        name: "mirror-fresnel",
        description: "baseline: sharp full-resolution mirror times the exact Fresnel factor",
        mode: Mode::MirrorFresnel,
        model: None,
        attenuation: None,
    },
    BenchMode {
        name: "gauss-fullres",
        description: "peer: full-resolution mirror, separable Gaussian (Babylon.js MirrorTexture blurKernel)",
        mode: Mode::GaussFullres,
        model: None,
        attenuation: None,
    },
    BenchMode {
        name: "kawase-depth",
        description: "peer: half-resolution mirror, Kawase blur, depth-driven mix (drei MeshReflectorMaterial)",
        mode: Mode::KawaseDepth,
        model: None,
        attenuation: None,
    },
    BenchMode {
        name: "accum-16",
        description: "peer: 16 jittered mirrors accumulated (Diefenbach 1996)",
        mode: Mode::Accum16,
        model: None,
        attenuation: None,
    },
];

impl BenchMode {
    /// The mode called `name`.
    pub fn find(name: &str) -> Result<BenchMode, String> {
        MODES
            .iter()
            .find(|m| m.name == name)
            .copied()
            .ok_or_else(|| {
                let names: Vec<&str> = MODES.iter().map(|m| m.name).collect();
                format!("unknown mode `{name}` (expected {})", names.join(", "))
            })
    }

    pub(super) fn options(&self, base: &RenderOptions) -> RenderOptions {
        let mut options = *base;
        options.mode = self.mode;
        if let Some(model) = self.model {
            options.model = model;
        }
        if let Some(attenuation) = self.attenuation {
            options.paper.attenuation = attenuation;
        }
        options
    }
}

/// `--modes` when not given: every mode.
pub const DEFAULT_MODES: &str =
    "none,mirror,glossy-64,glossy-128,glossy-analytic,ggx,mirror-fresnel,gauss-fullres,kawase-depth,accum-16";
