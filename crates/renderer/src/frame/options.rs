//! What a frame of the renderer looks like, besides scene and camera: the reflection mode,
//! the glossy settings, the debug view, culling, the reflector cap and switches.

use glossy_reflect::{
    ClipMethod, GgxMaterial, ModelKind, PaperModel, ReflectError, ReflectionModel,
};

use crate::peers::PeerTechnique;
use crate::reflection_lod::ReflectionLod;
#[cfg(doc)]
use crate::{GpuScene, ReflectorSkips, SceneReflector};
#[cfg(doc)]
use glossy_reflect::MAX_REFLECTORS;

/// Which reflection the floor shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// No reflection (paper figure 10).
    None,
    /// Perfect full-resolution planar mirror with stencil (figure 11; the paper's baseline).
    Mirror,
    /// The glossy reflection of glossy-reflect in the model of the settings: GGX, or the
    /// paper's (figure 14) with its planes or the analytic variant.
    Glossy,
    /// Baseline: a sharp full-resolution mirror times the exact Fresnel factor of each pixel's
    /// view ray (the peers' composite, no blur), what a GGX floor tends to as its roughness
    /// goes to 0.
    MirrorFresnel,
    /// Peer: full-resolution mirror and a separable Gaussian (Babylon.js; docs/peers.md).
    GaussFullres,
    /// Peer: half-resolution mirror, Kawase blur, depth-driven mix (drei; docs/peers.md).
    KawaseDepth,
    /// Peer: 16 jittered mirrors accumulated (Diefenbach 1996; docs/peers.md).
    Accum16,
}

impl Mode {
    /// Every mode, in the order of the CLI's list.
    pub const ALL: [Mode; 7] = [
        Mode::None,
        Mode::Mirror,
        Mode::Glossy,
        Mode::MirrorFresnel,
        Mode::GaussFullres,
        Mode::KawaseDepth,
        Mode::Accum16,
    ];

    /// `none`, `mirror`, `glossy`, `mirror-fresnel`, `gauss-fullres`, `kawase-depth` or
    /// `accum-16`.
    pub fn name(self) -> &'static str {
        match self {
            Mode::None => "none",
            Mode::Mirror => "mirror",
            Mode::Glossy => "glossy",
            Mode::MirrorFresnel => "mirror-fresnel",
            Mode::GaussFullres => "gauss-fullres",
            Mode::KawaseDepth => "kawase-depth",
            Mode::Accum16 => "accum-16",
        }
    }

    /// The peer technique of this mode, if it is one (`mirror-fresnel` runs gauss-fullres
    /// without blur, see [`peer_settings`](Self::peer_settings)).
    pub fn peer(self) -> Option<PeerTechnique> {
        match self {
            Mode::MirrorFresnel | Mode::GaussFullres => Some(PeerTechnique::GaussFullres),
            Mode::KawaseDepth => Some(PeerTechnique::KawaseDepth),
            Mode::Accum16 => Some(PeerTechnique::Accum16),
            Mode::None | Mode::Mirror | Mode::Glossy => None,
        }
    }

    /// The settings a peer mode runs with: the user's, except for `mirror-fresnel`, which is
    /// gauss-fullres with a zero lobe (its Gaussian passes copy) and the Fresnel factor on.
    pub fn peer_settings(self, settings: &PaperModel) -> PaperModel {
        match self {
            Mode::MirrorFresnel => PaperModel {
                alpha_deg: 0.0,
                fresnel: true,
                ..*settings
            },
            _ => *settings,
        }
    }
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Self::ALL.iter().map(|m| m.name()).collect();
                format!("unknown mode `{s}` (expected one of {})", names.join(", "))
            })
    }
}

/// What the frame shows instead of the final image, for debugging.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DebugView {
    /// The final image.
    #[default]
    Off,
    /// The reflectors' stencil masks: white inside any, black outside.
    StencilMask,
}

/// [`RenderOptions::max_reflectors`] unless told otherwise.
pub const DEFAULT_MAX_REFLECTORS: u32 = 8;

/// Everything that changes how a frame looks, besides scene and camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// Reflection mode.
    pub mode: Mode,
    /// The model of the glossy reflection (`Glossy` mode): [`paper`](Self::paper)'s or
    /// [`ggx`](Self::ggx)'s settings ([`reflection_model`](Self::reflection_model)). The
    /// renderer's default is the paper model, the one its golden images show.
    pub model: ModelKind,
    /// The paper model's settings; the peer modes take their material (alpha, eta, Fresnel)
    /// from them whatever `model` is.
    pub paper: PaperModel,
    /// The GGX model's floor material.
    pub ggx: GgxMaterial,
    /// Show the floor's texture (the paper omits it in figures 10, 11, 13 and 14).
    pub floor_texture: bool,
    /// Lambert lighting; off, every surface shows its texture colour (for path-traced checks).
    pub lit: bool,
    /// Clip method for the mirrored pass (falls back to the oblique near plane where the
    /// device lacks clip distances).
    pub clip_method: ClipMethod,
    /// Debug view.
    pub debug: DebugView,
    /// Skip what no pass can show: objects outside the view volume in the main pass, outside
    /// the mirrored view (narrowed to the floor's footprint on screen where the reflection's
    /// reach allows) in the mirrored pass, and the whole reflection when the floor is out of
    /// view ([`crate::culling`]). The image is the same either way; off is for comparison.
    pub culling: bool,
    /// Most reflectors drawn per frame, 1 to [`MAX_REFLECTORS`]: the largest on screen (with
    /// culling; in the scene's order without); the others show as plain surfaces and count in
    /// [`ReflectorSkips::over_cap`]. Peer modes reflect only the first.
    pub max_reflectors: u32,
    /// Reflectors shown as plain surfaces, without reflection: bit `i` is the scene's
    /// reflector `i` (the viewer's switches).
    pub disabled_reflectors: u64,
    /// Which levels of detail the glossy reflections' mirrored passes draw, where the scene
    /// was uploaded with chains ([`GpuScene::with_lod`], [`crate::reflection_lod`]); not in
    /// `mirror` mode, whose sharp image would show them, nor in the peers'. The main pass
    /// always draws the full scene.
    pub reflection_lod: ReflectionLod,
    /// Which GGX parameters each reflector takes from its own glTF material
    /// ([`SceneReflector::pbr`]) instead of [`ggx`](Self::ggx), where it has one.
    pub scene_materials: SceneMaterials,
}

/// The GGX parameters a reflector takes from its own glTF material: a table top of polished
/// wood next to a marble floor. Off by default; the CLI turns on what its flags leave open.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SceneMaterials {
    /// Roughness: GGX alpha = the material's perceptual `roughnessFactor` squared.
    pub roughness: bool,
    /// Metalness, with the base colour as the metal's colour.
    pub metallic: bool,
}

impl SceneMaterials {
    /// Whether a floor's metallic-roughness texture applies: it scales both factors, so only
    /// where both come from the file (`--roughness` or `--metallic` replace the material,
    /// its texture included).
    pub fn textures(self) -> bool {
        self.roughness && self.metallic
    }

    /// `settings` with the parts of `pbr` these switches select.
    pub fn apply(self, settings: &GgxMaterial, pbr: Option<glossy_scene::FloorPbr>) -> GgxMaterial {
        let mut settings = *settings;
        let Some(pbr) = pbr else {
            return settings;
        };
        if self.roughness {
            settings.alpha = glossy_reflect::ggx_alpha_from_perceptual(pbr.perceptual_roughness);
            // The coat is part of the file's material, which `--roughness` replaces.
            if let Some(coat) = pbr.clearcoat {
                settings.coat = glossy_reflect::CoatLayer {
                    factor: coat.factor,
                    alpha: glossy_reflect::ggx_alpha_from_perceptual(coat.perceptual_roughness),
                };
            }
        }
        if self.metallic {
            settings.metallic = pbr.metallic.clamp(0.0, 1.0);
            let [r, g, b, _] = pbr.base_color;
            settings.metal_color = [r, g, b].map(|c| c.clamp(0.0, 1.0));
        }
        settings
    }
}

impl RenderOptions {
    /// The glossy reflection's model with its settings, as [`model`](Self::model) selects.
    pub fn reflection_model(&self) -> ReflectionModel {
        match self.model {
            ModelKind::Paper => ReflectionModel::Paper(self.paper),
            ModelKind::Ggx => ReflectionModel::Ggx(self.ggx),
        }
    }

    /// These options with `model` as the glossy reflection's model and its settings.
    pub fn with_model(mut self, model: ReflectionModel) -> Self {
        self.model = model.kind();
        match model {
            ReflectionModel::Paper(paper) => self.paper = paper,
            ReflectionModel::Ggx(ggx) => self.ggx = ggx,
        }
        self
    }

    /// Checks both models' settings (the peers use the paper's whatever the model).
    pub fn validate(&self) -> Result<(), ReflectError> {
        self.paper.validate()?;
        self.ggx.validate()
    }
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            mode: Mode::Glossy,
            model: ModelKind::Paper,
            paper: PaperModel::default(),
            ggx: GgxMaterial::default(),
            floor_texture: true,
            lit: true,
            clip_method: ClipMethod::ClipDistance,
            debug: DebugView::Off,
            culling: true,
            max_reflectors: DEFAULT_MAX_REFLECTORS,
            disabled_reflectors: 0,
            reflection_lod: ReflectionLod::Auto,
            scene_materials: SceneMaterials::default(),
        }
    }
}
