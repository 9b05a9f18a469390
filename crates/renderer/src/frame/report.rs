//! What a frame of the renderer drew: triangles, culling counters, and each reflector's
//! stencil reference, share of the screen, statistics and scissor.

use crate::peers::PeerStats;
use crate::scene_gpu::{DrawCounts, GpuScene};
use glossy_reflect::{ClipMethod, FrameStats, ReflectorSet, ReflectorSkips};

#[cfg(doc)]
use crate::RenderOptions;

/// What one frame drew.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameReport {
    /// Triangles in the scene.
    pub triangles_scene: u64,
    /// Scene triangles submitted this frame: main pass plus mirrored passes.
    pub triangles_drawn: u64,
    /// The first reflector's own statistics (`None` when no reflection ran: mode `none`, or
    /// no reflector to draw); [`reflectors`](Self::reflectors) has every one.
    pub reflection: Option<FrameStats>,
    /// How the mirrored pass clipped below the floor.
    pub clip_method: ClipMethod,
    /// The peer technique's statistics (peer modes only; `reflection` then carries its
    /// reflection size and own triangles too).
    pub peer: Option<PeerStats>,
    /// What the main pass drew after culling.
    pub main: DrawCounts,
    /// What the mirrored passes drew after culling, summed over the reflectors and a peer's
    /// mirrored renders (`None` when no mirrored pass ran: mode `none`, or no reflector in
    /// view).
    pub reflected: Option<DrawCounts>,
    /// The scissor of the first reflector's mirrored pass in texels of its reflection buffer,
    /// `[x, y, width, height]` (`None`: the whole buffer).
    pub reflected_scissor: Option<[u32; 4]>,
    /// Every reflector drawn, in drawing order (largest on screen first).
    pub reflectors: Vec<ReflectorReport>,
    /// The scene's reflectors that were not drawn, by reason.
    pub reflectors_skipped: ReflectorSkips,
}

/// What one reflector of a frame drew.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReflectorReport {
    /// The scene's reflector ([`glossy_scene::Scene::reflectors`] index).
    pub index: usize,
    /// Its stencil reference in the main pass.
    pub stencil_reference: u32,
    /// Its screen rectangle's share of the screen, 0 to 1 (1 with culling off).
    pub screen_fraction: f32,
    /// Its reflection's statistics (`None` in the stencil debug view).
    pub stats: Option<FrameStats>,
    /// What its mirrored pass drew (`None` when it had none: the stencil debug view).
    pub reflected: Option<DrawCounts>,
    /// Its mirrored pass's scissor, `[x, y, width, height]` in texels (`None`: the whole
    /// buffer).
    pub scissor: Option<[u32; 4]>,
    /// The GGX roughness its reflection used (`None` for the paper's model, the mirror and
    /// the peers): [`RenderOptions::glossy`]'s, or its own material's
    /// ([`RenderOptions::scene_materials`]).
    pub roughness: Option<f32>,
}

impl FrameReport {
    /// The report of a frame whose main pass drew `main`, before any reflection is recorded:
    /// one entry per reflector of `set`.
    pub(super) fn new(
        scene: &GpuScene,
        set: &ReflectorSet,
        main: DrawCounts,
        clip_method: ClipMethod,
    ) -> Self {
        Self {
            triangles_scene: scene.triangles(),
            triangles_drawn: main.triangles,
            reflection: None,
            clip_method,
            peer: None,
            main,
            reflected: None,
            reflected_scissor: None,
            reflectors: set
                .chosen()
                .iter()
                .map(|c| ReflectorReport {
                    index: c.index,
                    stencil_reference: c.stencil_reference,
                    screen_fraction: c.screen_fraction(),
                    stats: None,
                    reflected: None,
                    scissor: None,
                    roughness: None,
                })
                .collect(),
            reflectors_skipped: set.skipped(),
        }
    }

    /// Records what the peer technique drew on the first reflector.
    pub(super) fn add_peer(&mut self, counts: DrawCounts, stats: PeerStats) {
        let frame_stats = FrameStats {
            reflection_size: stats.reflection_size,
            triangles: stats.triangles,
            gain: 1.0,
            ..FrameStats::default()
        };
        self.add_reflected(0, counts, Some(frame_stats), None);
        self.peer = Some(stats);
    }

    /// Records what the `k`-th reflector drawn drew, into its entry and the frame's totals.
    pub(super) fn add_reflected(
        &mut self,
        k: usize,
        counts: DrawCounts,
        stats: Option<FrameStats>,
        scissor: Option<[u32; 4]>,
    ) {
        self.triangles_drawn += counts.triangles;
        self.reflected = Some(self.reflected.unwrap_or_default() + counts);
        if k == 0 {
            self.reflection = stats;
            self.reflected_scissor = scissor;
        }
        if let Some(entry) = self.reflectors.get_mut(k) {
            entry.reflected = Some(counts);
            entry.stats = stats;
            entry.scissor = scissor;
        }
    }
}
