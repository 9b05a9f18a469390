//! The egui side panel: adapter and backend, scene and camera, every reflection parameter,
//! the debug views, frame times with a graph and per-pass GPU times, vsync and screenshots.

use crate::camera::Camera;
use crate::planes_overlay::Segment;
use glossy_reflect::{
    Attenuation, GgxMaterial, ModelKind, PlaneOrientation, Resolution, MAX_PLANES,
    PAPER_REFLECTION_SCALE,
};
use glossy_renderer::{DebugView, FrameReport, Mode, RenderOptions};
use std::collections::VecDeque;

/// Frames kept for the frame-time graph.
pub const FRAME_HISTORY: usize = 240;

/// What the frame shows, beyond the renderer's own debug views.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Display {
    /// The final image.
    #[default]
    Image,
    /// The floor's stencil mask (the renderer's [`DebugView::StencilMask`]).
    StencilMask,
    /// The reflection buffer after the attenuation pass, before the blur, at its own
    /// resolution scaled to the window (alpha, the coverage, shown as opaque).
    ReflectionBuffer,
    /// The reflection buffer after the 4x4 blur.
    BlurredReflection,
}

impl Display {
    /// Label in the panel.
    pub fn label(self) -> &'static str {
        match self {
            Display::Image => "image",
            Display::StencilMask => "stencil mask",
            Display::ReflectionBuffer => "reflection buffer",
            Display::BlurredReflection => "blurred reflection",
        }
    }
}

/// Which attenuation the panel selects; kept apart from [`Attenuation`] so switching to
/// analytic and back keeps the plane count and orientation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AttenuationKind {
    /// Fitted planes.
    Planes,
    /// Exact per pixel.
    Analytic,
    /// None.
    Off,
}

/// Everything the panel edits.
#[derive(Clone, Debug)]
pub struct Settings {
    /// The renderer's options (the attenuation is rebuilt from the three fields below).
    pub options: RenderOptions,
    /// Attenuation kind.
    pub attenuation: AttenuationKind,
    /// Plane count for `Planes`.
    pub plane_count: u32,
    /// Plane orientation for `Planes`.
    pub orientation: PlaneOrientation,
    /// What the frame shows.
    pub display: Display,
    /// Draw the attenuation planes as lines over the frame.
    pub show_planes: bool,
    /// Present with vsync.
    pub vsync: bool,
    /// The panel's "add a reflector" field: `y=H` or `a,b,c,d`.
    pub new_plane: String,
    /// The environment's switch and settings (`None`: the viewer has no environment to show).
    pub environment: Option<EnvironmentPanel>,
}

/// The panel's environment controls.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvironmentPanel {
    /// Reflect and show the environment.
    pub enabled: bool,
    /// Linear factor on its radiance.
    pub intensity: f32,
    /// Rotation about +Y in degrees.
    pub rotation_deg: f32,
}

impl Settings {
    /// The panel's state for `options`; `display` applies unless `options.debug` asks for
    /// the stencil mask.
    pub fn new(options: RenderOptions, vsync: bool, display: Display, show_planes: bool) -> Self {
        let (attenuation, plane_count, orientation) = match options.paper.attenuation {
            Attenuation::Planes { count, orientation } => {
                (AttenuationKind::Planes, count, orientation)
            }
            Attenuation::Analytic => (AttenuationKind::Analytic, 64, PlaneOrientation::Tilted),
            Attenuation::Off => (AttenuationKind::Off, 64, PlaneOrientation::Tilted),
        };
        let display = match options.debug {
            DebugView::Off => display,
            DebugView::StencilMask => Display::StencilMask,
        };
        Self {
            options,
            attenuation,
            plane_count,
            orientation,
            display,
            show_planes,
            vsync,
            new_plane: String::new(),
            environment: None,
        }
    }

    /// The options the renderer gets this frame.
    pub fn render_options(&self) -> RenderOptions {
        let mut options = self.options;
        options.paper.attenuation = match self.attenuation {
            AttenuationKind::Planes => Attenuation::Planes {
                count: self.plane_count,
                orientation: self.orientation,
            },
            AttenuationKind::Analytic => Attenuation::Analytic,
            AttenuationKind::Off => Attenuation::Off,
        };
        options.debug = match self.display {
            Display::StencilMask => DebugView::StencilMask,
            _ => DebugView::Off,
        };
        options
    }
}

/// Facts the panel shows but does not edit.
#[derive(Debug)]
pub struct Info<'a> {
    /// Adapter name.
    pub adapter: &'a str,
    /// Backend name.
    pub backend: &'a str,
    /// Scene name.
    pub scene: &'a str,
    /// Triangles in the scene.
    pub triangles: u64,
    /// Names of the scene's views, for the number keys.
    pub views: &'a [String],
    /// Eye height above the reflector in metres (above y = 0 without one).
    pub eye_height_m: f32,
    /// Frame size in pixels.
    pub size: [u32; 2],
    /// CPU frame-to-frame times in milliseconds, oldest first.
    pub frame_ms: &'a VecDeque<f32>,
    /// GPU time of each pass in milliseconds, where the adapter has timestamp queries.
    pub gpu_pass_ms: &'a [(String, f64)],
    /// Why there are no GPU pass times, when there are none.
    pub gpu_note: Option<&'a str>,
    /// The last device loss survived, if any.
    pub device_note: Option<&'a str>,
    /// What the last frame drew.
    pub report: Option<&'a FrameReport>,
    /// The latest message (screenshot written, file dropped, errors).
    pub message: &'a str,
    /// Segments of the attenuation planes in window pixels, when shown.
    pub plane_segments: &'a [Segment],
    /// The scene's reflectors' planes, in the scene's order.
    pub reflectors: &'a [glossy_scene::Plane],
}

/// What the user asked for in the panel this frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Actions {
    /// Go to the named view with this index.
    pub view: Option<usize>,
    /// Frame the whole scene.
    pub frame_scene: bool,
    /// Write a screenshot.
    pub screenshot: bool,
    /// Add a reflector in this plane.
    pub add_reflector: Option<glossy_scene::floor::PlaneChoice>,
    /// Remove the scene's reflector with this index (its triangles stay, as a plain surface).
    pub remove_reflector: Option<usize>,
    /// A message for the panel (a plane that does not parse).
    pub note: Option<String>,
    /// The environment's controls changed.
    pub environment: Option<EnvironmentPanel>,
}

/// Draws the panel (and the plane lines) and applies its edits to `settings` and `camera`.
pub fn panel(
    ui: &mut egui::Ui,
    settings: &mut Settings,
    camera: &mut Camera,
    info: &Info<'_>,
    pixels_per_point: f32,
) -> Actions {
    let mut actions = Actions::default();
    egui::Panel::left("glossy panel")
        .resizable(true)
        .default_size(270.0)
        .show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                ui.heading("glossy view");
                ui.label(format!("{} ({})", info.adapter, info.backend));
                if let Some(note) = info.device_note {
                    ui.colored_label(ui.visuals().warn_fg_color, note);
                }
                ui.label(format!(
                    "{}: {} triangles, {}x{} px",
                    info.scene, info.triangles, info.size[0], info.size[1]
                ));
                ui.separator();
                camera_section(ui, camera, info, &mut actions);
                ui.separator();
                reflection_section(ui, settings);
                ui.separator();
                reflectors_section(ui, settings, info, &mut actions);
                ui.separator();
                environment_section(ui, settings, &mut actions);
                debug_section(ui, settings);
                ui.separator();
                timing_section(ui, info);
                ui.separator();
                ui.checkbox(&mut settings.vsync, "vsync");
                if ui.button("screenshot (F12)").clicked() {
                    actions.screenshot = true;
                }
                if !info.message.is_empty() {
                    ui.label(info.message);
                }
                ui.separator();
                ui.small(
                    "drag: orbit · right drag: look · WASD/QE: fly (Shift faster) · \
                     wheel: zoom · F: frame · 1-9: views · H: hide panel · F12: screenshot",
                );
            });
        });
    if settings.show_planes {
        // What the panel leaves of the window, so the lines never cross the panel.
        let painter = ui.painter_at(ui.available_rect_before_wrap());
        draw_plane_segments(&painter, info.plane_segments, pixels_per_point);
    }
    actions
}

fn camera_section(ui: &mut egui::Ui, camera: &mut Camera, info: &Info<'_>, actions: &mut Actions) {
    ui.label(format!("eye height {:.2} m", info.eye_height_m));
    ui.label(format!(
        "eye ({:.2}, {:.2}, {:.2}) m, fov {:.0}°",
        camera.eye.x, camera.eye.y, camera.eye.z, camera.fov_y_deg
    ));
    ui.add(egui::Slider::new(&mut camera.fov_y_deg, 10.0..=120.0).text("fov (°)"));
    ui.horizontal_wrapped(|ui| {
        for (i, name) in info.views.iter().enumerate() {
            let label = if i < 9 {
                format!("{} {name}", i + 1)
            } else {
                name.clone()
            };
            if ui.button(label).clicked() {
                actions.view = Some(i);
            }
        }
        if ui.button("F frame").clicked() {
            actions.frame_scene = true;
        }
    });
}

fn reflection_section(ui: &mut egui::Ui, settings: &mut Settings) {
    let options = &mut settings.options;
    ui.horizontal(|ui| {
        ui.label("mode");
        for mode in [Mode::None, Mode::Mirror, Mode::Glossy, Mode::MirrorFresnel] {
            ui.selectable_value(&mut options.mode, mode, mode.name());
        }
    });
    ui.horizontal_wrapped(|ui| {
        ui.label("peers");
        for mode in [Mode::GaussFullres, Mode::KawaseDepth, Mode::Accum16] {
            ui.selectable_value(&mut options.mode, mode, mode.name());
        }
    });
    ui.add_enabled_ui(options.mode == Mode::Glossy, |ui| {
        ui.horizontal(|ui| {
            ui.label("model");
            for model in ModelKind::ALL {
                ui.selectable_value(&mut options.model, model, model.name());
            }
        });
    });
    if options.mode == Mode::Glossy && options.model == ModelKind::Ggx {
        ggx_section(ui, &mut options.ggx, &mut options.scene_materials);
    }
    let paper = options.mode == Mode::Glossy && options.model == ModelKind::Paper;
    ui.add_enabled_ui(paper, |ui| {
        ui.horizontal(|ui| {
            ui.label("attenuation");
            ui.selectable_value(&mut settings.attenuation, AttenuationKind::Planes, "planes");
            ui.selectable_value(
                &mut settings.attenuation,
                AttenuationKind::Analytic,
                "analytic",
            );
            ui.selectable_value(&mut settings.attenuation, AttenuationKind::Off, "off");
        });
        ui.add_enabled_ui(settings.attenuation == AttenuationKind::Planes, |ui| {
            ui.add(
                egui::Slider::new(&mut settings.plane_count, 1..=MAX_PLANES)
                    .logarithmic(true)
                    .text("planes"),
            );
            ui.horizontal(|ui| {
                ui.selectable_value(
                    &mut settings.orientation,
                    PlaneOrientation::Tilted,
                    "tilted",
                );
                ui.selectable_value(
                    &mut settings.orientation,
                    PlaneOrientation::Parallel,
                    "parallel",
                );
            });
        });
        let glossy = &mut options.paper;
        // Ranges are those PaperModel::validate accepts (alpha in [0, 45), eta > 1).
        ui.add(egui::Slider::new(&mut glossy.alpha_deg, 0.0..=44.0).text("α (°)"));
        ui.add(egui::Slider::new(&mut glossy.ior, 1.01..=3.0).text("η"));
        ui.add(
            egui::Slider::new(&mut glossy.fade_rate, 0.0..=200.0)
                .logarithmic(true)
                .text("fade rate k"),
        );
        let mut scale = glossy.resolution.scale_or(PAPER_REFLECTION_SCALE);
        ui.add(egui::Slider::new(&mut scale, 0.05..=1.0).text("reflection scale"));
        glossy.resolution = Resolution::Scale(scale);
        ui.checkbox(&mut glossy.fresnel, "Fresnel");
        ui.checkbox(&mut glossy.blur, "blur");
    });
    ui.checkbox(&mut options.floor_texture, "floor texture");
    ui.checkbox(&mut options.lit, "lit");
}

/// The scene's reflectors: each one's plane and what the last frame did with it, a switch
/// and a remove button per reflector, the per-frame cap, and a field to add one.
fn reflectors_section(
    ui: &mut egui::Ui,
    settings: &mut Settings,
    info: &Info<'_>,
    actions: &mut Actions,
) {
    let options = &mut settings.options;
    ui.label(format!("reflectors: {}", info.reflectors.len()));
    for (i, plane) in info.reflectors.iter().enumerate() {
        let drawn = info
            .report
            .and_then(|r| r.reflectors.iter().position(|d| d.index == i));
        let n = plane.normal;
        ui.horizontal(|ui| {
            // The renderer's switches are a 64-bit mask; further reflectors stay on.
            let bit = (i < 64).then(|| 1u64 << i);
            let mut on = bit.is_none_or(|b| options.disabled_reflectors & b == 0);
            let toggle = ui.checkbox(&mut on, format!("{}", i + 1));
            if let (true, Some(b)) = (toggle.changed(), bit) {
                options.disabled_reflectors ^= b;
            }
            ui.label(format!(
                "({:.2}, {:.2}, {:.2}) · p = {:.2}",
                n.x, n.y, n.z, plane.offset
            ));
            ui.label(match drawn {
                Some(k) => format!("drawn {}", k + 1),
                None => "not drawn".into(),
            });
            if ui.small_button("remove").clicked() {
                actions.remove_reflector = Some(i);
            }
        });
    }
    if let Some(report) = info.report {
        let s = report.reflectors_skipped;
        ui.small(format!(
            "skipped: {} off screen, {} seen from behind, {} over the cap, {} switched off",
            s.hidden, s.behind, s.over_cap, s.disabled
        ));
    }
    ui.add(
        egui::Slider::new(
            &mut options.max_reflectors,
            1..=glossy_renderer::MAX_REFLECTORS,
        )
        .text("at most per frame"),
    );
    ui.horizontal(|ui| {
        ui.add(
            egui::TextEdit::singleline(&mut settings.new_plane)
                .hint_text("y=H or a,b,c,d")
                .desired_width(120.0),
        );
        if ui.button("add reflector").clicked() {
            match settings.new_plane.parse() {
                Ok(choice) => actions.add_reflector = Some(choice),
                Err(e) => actions.note = Some(e),
            }
        }
    });
}

/// The GGX model's material: roughness (GGX alpha, glTF's perceptual roughness squared; a
/// logarithmic slider, so that the near-mirror range gets room), metalness, eta, the reflection
/// resolution and the footprint debug colours. Ranges are those GgxMaterial::validate
/// accepts.
fn ggx_section(
    ui: &mut egui::Ui,
    material: &mut GgxMaterial,
    scene_materials: &mut glossy_renderer::SceneMaterials,
) {
    let roughness = ui.add(
        egui::Slider::new(&mut material.alpha, 0.0..=1.0)
            .max_decimals(3)
            .logarithmic(true)
            .smallest_positive(1e-3)
            .text("roughness α (GGX)"),
    );
    let metallic = ui.add(egui::Slider::new(&mut material.metallic, 0.0..=1.0).text("metallic"));
    // A value set here is every reflector's, over their glTF materials' own.
    if roughness.changed() {
        scene_materials.roughness = false;
    }
    if metallic.changed() {
        scene_materials.metallic = false;
    }
    // The floor material of a glTF file: its factors, its metallic-roughness texture and
    // normal map, and its clear coat (docs/materials.md); off, the sliders above apply.
    let mut from_file = scene_materials.textures();
    if ui
        .checkbox(
            &mut from_file,
            "floor material from the file (textures, normal map, coat)",
        )
        .changed()
    {
        scene_materials.roughness = from_file;
        scene_materials.metallic = from_file;
    }
    ui.add(egui::Slider::new(&mut material.ior, 1.01..=3.0).text("η"));
    let mut auto = material.resolution == Resolution::Auto;
    ui.horizontal(|ui| {
        ui.checkbox(&mut auto, "resolution follows roughness");
        if auto {
            ui.label(format!(
                "({})",
                glossy_reflect::ggx_reflection_scale(material.alpha)
            ));
        }
    });
    if auto {
        material.resolution = Resolution::Auto;
    } else {
        let mut scale = material.resolution.scale_or(PAPER_REFLECTION_SCALE);
        ui.add(egui::Slider::new(&mut scale, 0.05..=1.0).text("reflection scale"));
        material.resolution = Resolution::Scale(scale);
    }
    ui.checkbox(
        &mut material.debug_footprint,
        "footprint colours (R along, G across, B ratio)",
    );
}

/// The environment (docs/environment.md): on or off, intensity and rotation; dropping an
/// `.hdr` or `.exr` on the window changes the map.
fn environment_section(ui: &mut egui::Ui, settings: &mut Settings, actions: &mut Actions) {
    let Some(panel) = settings.environment.as_mut() else {
        ui.label("environment: none (drop an .hdr or .exr file)");
        ui.separator();
        return;
    };
    let before = *panel;
    ui.checkbox(
        &mut panel.enabled,
        "environment (reflected, behind the scene)",
    );
    ui.add_enabled(
        panel.enabled,
        egui::Slider::new(&mut panel.intensity, 0.0..=8.0)
            .logarithmic(true)
            .text("intensity"),
    );
    ui.add_enabled(
        panel.enabled,
        egui::Slider::new(&mut panel.rotation_deg, -180.0..=180.0).text("rotation °"),
    );
    if *panel != before {
        actions.environment = Some(*panel);
    }
    ui.separator();
}

fn debug_section(ui: &mut egui::Ui, settings: &mut Settings) {
    ui.label("show");
    ui.horizontal_wrapped(|ui| {
        for display in [
            Display::Image,
            Display::StencilMask,
            Display::ReflectionBuffer,
            Display::BlurredReflection,
        ] {
            ui.selectable_value(&mut settings.display, display, display.label());
        }
    });
    ui.checkbox(&mut settings.show_planes, "attenuation planes as lines");
}

fn timing_section(ui: &mut egui::Ui, info: &Info<'_>) {
    let last = info.frame_ms.back().copied().unwrap_or(0.0);
    let mean = if info.frame_ms.is_empty() {
        0.0
    } else {
        info.frame_ms.iter().sum::<f32>() / info.frame_ms.len() as f32
    };
    ui.label(format!(
        "frame {last:.1} ms (mean {mean:.1} ms, {:.0} fps)",
        if mean > 0.0 { 1e3 / mean } else { 0.0 }
    ));
    frame_graph(ui, info.frame_ms);
    if let Some(report) = info.report {
        ui.label(format!("triangles drawn {}", report.triangles_drawn));
        let objects =
            |c: &glossy_renderer::DrawCounts| format!("{}/{}", c.objects, c.objects_total);
        ui.label(match &report.reflected {
            Some(reflected) => format!(
                "objects drawn: main {}, mirrored {}",
                objects(&report.main),
                objects(reflected)
            ),
            None => format!(
                "objects drawn: main {}, no mirrored pass",
                objects(&report.main)
            ),
        });
        if let Some(reflection) = &report.reflection {
            ui.label(format!(
                "reflection {}x{}, {} planes, gain {:.3}",
                reflection.reflection_size[0],
                reflection.reflection_size[1],
                reflection.planes,
                reflection.gain
            ));
        }
    }
    if info.gpu_pass_ms.is_empty() {
        if let Some(note) = info.gpu_note {
            ui.small(note);
        }
    } else {
        egui::Grid::new("gpu passes").show(ui, |ui| {
            for (name, ms) in info.gpu_pass_ms {
                ui.label(name);
                ui.monospace(format!("{ms:7.3} ms"));
                ui.end_row();
            }
        });
    }
}

/// Frame times as a polyline, oldest at the left, 0 at the bottom, the history's maximum at
/// the top.
fn frame_graph(ui: &mut egui::Ui, frame_ms: &VecDeque<f32>) {
    let width = ui.available_width().max(50.0);
    let (response, painter) = ui.allocate_painter(egui::vec2(width, 48.0), egui::Sense::hover());
    let rect = response.rect;
    painter.rect_filled(rect, 2.0, egui::Color32::from_gray(24));
    let max = frame_ms.iter().copied().fold(1.0f32, f32::max);
    let n = frame_ms.len();
    if n >= 2 {
        let points: Vec<egui::Pos2> = frame_ms
            .iter()
            .enumerate()
            .map(|(i, &ms)| {
                // Until the history is full, its frames span the whole width.
                let x = rect.left() + rect.width() * i as f32 / (n - 1) as f32;
                let y = rect.bottom() - rect.height() * (ms / max).clamp(0.0, 1.0);
                egui::pos2(x, y)
            })
            .collect();
        painter.line(points, egui::Stroke::new(1.0, egui::Color32::LIGHT_GREEN));
    }
    painter.text(
        rect.left_top() + egui::vec2(4.0, 2.0),
        egui::Align2::LEFT_TOP,
        format!("{max:.0} ms"),
        egui::FontId::monospace(10.0),
        egui::Color32::GRAY,
    );
}

/// The attenuation planes as lines, near planes yellow, far magenta, more opaque planes
/// brighter.
fn draw_plane_segments(painter: &egui::Painter, segments: &[Segment], pixels_per_point: f32) {
    let ppp = pixels_per_point.max(1e-3);
    for s in segments {
        let t = s.depth_rank;
        let alpha = (80.0 + 175.0 * s.opacity.sqrt()) as u8;
        let colour = egui::Color32::from_rgba_unmultiplied(
            255,
            (230.0 * (1.0 - t)) as u8,
            (255.0 * t) as u8,
            alpha,
        );
        painter.line_segment(
            [
                egui::pos2(s.a_px[0] / ppp, s.a_px[1] / ppp),
                egui::pos2(s.b_px[0] / ppp, s.b_px[1] / ppp),
            ],
            egui::Stroke::new(1.0, colour),
        );
    }
}
