//! Turning the shared scene and camera flags into a scene, a camera and render options.

use crate::args::{
    AttenuationArg, BackendArg, ClipArg, DebugViewArg, ModeArg, OrientationArg, SceneArgs,
    ShadingArg,
};
use anyhow::{bail, Context, Result};
use glossy_reflect::{Attenuation, ClipMethod, GlossySettings, PlaneOrientation};
use glossy_renderer::{BackendChoice, DebugView, Mode, RenderOptions};
use glossy_scene::{NamedView, Scene};

/// Field of view of `--eye/--target` cameras when `--fov-deg` is not given.
const DEFAULT_FOV_DEG: f32 = 60.0;

/// Builds or loads the scene named by `--scene`.
pub fn load_scene(args: &SceneArgs) -> Result<Scene> {
    if args.scene == "cathedral" {
        let options = glossy_scene::cathedral::CathedralOptions {
            detail: args.detail,
        };
        return glossy_scene::cathedral::cathedral(&options).context("building the cathedral");
    }
    let path = std::path::Path::new(&args.scene);
    if !path.exists() {
        bail!(
            "scene `{}` is neither `cathedral` nor an existing file",
            args.scene
        );
    }
    bail!(
        "scene file `{}`: glTF scenes are not supported yet; use --scene cathedral",
        path.display()
    )
}

/// The camera given by `--view` or `--eye/--target [--fov-deg]`.
pub fn view(args: &SceneArgs, scene: &Scene) -> Result<NamedView> {
    let mut view = match (args.eye, args.target) {
        (Some(eye), Some(target)) => NamedView {
            name: "custom".into(),
            eye,
            target,
            fov_y_deg: DEFAULT_FOV_DEG,
        },
        _ => scene.view(&args.view)?.clone(),
    };
    if let Some(fov) = args.fov_deg {
        view.fov_y_deg = fov;
    }
    if (view.target - view.eye).length() < 1e-6 {
        bail!("the eye and the target are the same point");
    }
    Ok(view)
}

/// Render options from the flags.
pub fn options(args: &SceneArgs) -> RenderOptions {
    let attenuation = match args.attenuation {
        AttenuationArg::Planes => Attenuation::Planes {
            count: args.planes,
            orientation: match args.orientation {
                OrientationArg::Tilted => PlaneOrientation::Tilted,
                OrientationArg::Parallel => PlaneOrientation::Parallel,
            },
        },
        AttenuationArg::Analytic => Attenuation::Analytic,
        AttenuationArg::Off => Attenuation::Off,
    };
    RenderOptions {
        mode: match args.mode {
            ModeArg::None => Mode::None,
            ModeArg::Mirror => Mode::Mirror,
            ModeArg::Glossy => Mode::Glossy,
        },
        glossy: GlossySettings {
            attenuation,
            alpha_deg: args.alpha_deg,
            ior: args.ior,
            fade_rate: args.fade_rate,
            fresnel: args.fresnel.on(),
            blur: args.blur.on(),
            reflection_scale: args.reflection_scale,
            ..GlossySettings::default()
        },
        floor_texture: args.floor_texture.on(),
        lit: args.shading == ShadingArg::Lit,
        clip_method: match args.clip {
            ClipArg::Auto => ClipMethod::ClipDistance,
            ClipArg::Oblique => ClipMethod::ObliqueNearPlane,
        },
        debug: match args.debug_view {
            DebugViewArg::Off => DebugView::Off,
            DebugViewArg::StencilMask => DebugView::StencilMask,
        },
    }
}

/// The backend choice from `--backend`.
pub fn backend(args: &SceneArgs) -> BackendChoice {
    match args.backend {
        BackendArg::Auto => BackendChoice::Auto,
        BackendArg::Vulkan => BackendChoice::Vulkan,
        BackendArg::Gl => BackendChoice::Gl,
    }
}
