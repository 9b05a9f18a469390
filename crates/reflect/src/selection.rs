//! The reflector set: which of an engine's mirror surfaces a frame reflects, in which order,
//! with which stencil reference, and what each one's mirrored pass may skip.
//!
//! A frame offers every [`MirrorSurface`] of its scene; [`ReflectorSet::select`] keeps those
//! switched on, seen from their front (the eye strictly above the plane) and, with culling, on
//! screen; sorts them largest on screen first (a stable sort: the surfaces' order where equal,
//! and so with culling off); caps them at [`SelectionOptions::max_reflectors`]; and gives the
//! `k`-th kept one stencil reference `k + 1` (0 is what every other surface writes). Each
//! reflection then asks the set for its mirrored pass's culling
//! ([`ReflectorSet::mirrored_culling`]): the mirrored view's frustum narrowed to the surface's
//! screen rectangle grown by the reflection's reach, cut below the plane, and the scissor of
//! that rectangle in the reflection buffer.

use crate::culling::{screen_rect, Frustum, NdcRect, WorldBounds};
use crate::view::{CameraView, ReflectedView, ReflectorPlane};
use crate::ReflectError;

/// Most reflectors one frame reflects: their stencil references are 1 to this.
pub const MAX_REFLECTORS: u32 = 16;

/// One reflecting surface an engine offers a frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MirrorSurface {
    /// Its plane; the front is the side its normal points to.
    pub plane: ReflectorPlane,
    /// Its world-space bounding box (culling tests it against the camera's view).
    pub bounds: WorldBounds,
    /// Reflect it at all; off, it counts in [`ReflectorSkips::disabled`].
    pub enabled: bool,
}

/// How [`ReflectorSet::select`] chooses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SelectionOptions {
    /// Most surfaces kept, 1 to [`MAX_REFLECTORS`]; the rest count in
    /// [`ReflectorSkips::over_cap`].
    pub max_reflectors: u32,
    /// Skip surfaces off screen and narrow each mirrored pass to what its reflection can show.
    /// Off, every surface seen from the front is kept (whole screen, no scissor).
    pub culling: bool,
}

/// The surfaces a frame did not keep, by reason.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReflectorSkips {
    /// Off screen (culling on): no pass at all.
    pub hidden: u32,
    /// Seen from behind, the eye on the side facing away from its normal (or on the plane):
    /// a one-sided mirror shows nothing there.
    pub behind: u32,
    /// Past [`SelectionOptions::max_reflectors`].
    pub over_cap: u32,
    /// Switched off ([`MirrorSurface::enabled`]).
    pub disabled: u32,
}

/// A surface the frame reflects.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChosenReflector {
    /// Its index in the surfaces given to [`ReflectorSet::select`].
    pub index: usize,
    /// The stencil reference its pixels write in the main pass, 1 to [`MAX_REFLECTORS`].
    pub stencil_reference: u32,
    /// The part of the screen its bounds cover ([`NdcRect::FULL`] with culling off).
    pub screen_rect: NdcRect,
}

impl ChosenReflector {
    /// Its screen rectangle's share of the screen, 0 to 1 (1 with culling off).
    pub fn screen_fraction(&self) -> f32 {
        self.screen_rect.area() / NdcRect::FULL.area()
    }
}

/// What one mirrored pass may skip: objects outside `frustum`, pixels outside `scissor`.
#[derive(Clone, Debug, PartialEq)]
pub struct MirroredCulling {
    /// The mirrored view's volume through the reach rectangle, cut below the plane.
    pub frustum: Frustum,
    /// The reach rectangle's texels of the reflection buffer, `[x, y, width, height]`
    /// (`None`: it covers no texel).
    pub scissor: Option<[u32; 4]>,
}

/// The surfaces one frame reflects, in drawing order, and why the others are not.
#[derive(Clone, Debug, PartialEq)]
pub struct ReflectorSet {
    chosen: Vec<ChosenReflector>,
    skipped: ReflectorSkips,
    culling: bool,
    surface_count: usize,
    /// The height of the first surface seen from behind, for [`Self::require_front`].
    behind_height_m: Option<f32>,
}

impl ReflectorSet {
    /// Chooses among `surfaces` for `camera` (see the module's docs). Errors when
    /// `max_reflectors` is outside 1 to [`MAX_REFLECTORS`].
    pub fn select(
        surfaces: &[MirrorSurface],
        camera: &CameraView,
        options: &SelectionOptions,
    ) -> Result<Self, ReflectError> {
        if !(1..=MAX_REFLECTORS).contains(&options.max_reflectors) {
            return Err(ReflectError::OutOfRange {
                field: "SelectionOptions::max_reflectors",
                value: options.max_reflectors.to_string(),
                range: format!("1..={MAX_REFLECTORS}"),
            });
        }
        let eye_world = camera.eye_world();
        let clip_from_world = camera.clip_from_world();
        let mut skipped = ReflectorSkips::default();
        let mut behind_height_m = None;
        let mut chosen = Vec::new();
        for (index, surface) in surfaces.iter().enumerate() {
            if !surface.enabled {
                skipped.disabled += 1;
                continue;
            }
            let height_m = surface.plane.height_of(eye_world);
            if !faces(height_m) {
                skipped.behind += 1;
                behind_height_m.get_or_insert(height_m);
                continue;
            }
            let rect = if options.culling {
                match screen_rect(&surface.bounds, clip_from_world) {
                    Some(rect) => rect,
                    None => {
                        skipped.hidden += 1;
                        continue;
                    }
                }
            } else {
                NdcRect::FULL
            };
            chosen.push(ChosenReflector {
                index,
                stencil_reference: 0,
                screen_rect: rect,
            });
        }
        chosen.sort_by(|a, b| b.screen_rect.area().total_cmp(&a.screen_rect.area()));
        let cap = options.max_reflectors as usize;
        if chosen.len() > cap {
            skipped.over_cap = (chosen.len() - cap) as u32;
            chosen.truncate(cap);
        }
        for (k, c) in chosen.iter_mut().enumerate() {
            c.stencil_reference = k as u32 + 1;
        }
        Ok(Self {
            chosen,
            skipped,
            culling: options.culling,
            surface_count: surfaces.len(),
            behind_height_m,
        })
    }

    /// The surfaces kept, largest on screen first; the `k`-th has stencil reference `k + 1`.
    pub fn chosen(&self) -> &[ChosenReflector] {
        &self.chosen
    }

    /// Why the other surfaces are not kept.
    pub fn skipped(&self) -> ReflectorSkips {
        self.skipped
    }

    /// The stencil reference of every surface given to [`select`](Self::select), by index: its
    /// own where kept, 0 (the rest of the scene's) where not.
    pub fn stencil_references(&self) -> Vec<u32> {
        let mut references = vec![0; self.surface_count];
        for c in &self.chosen {
            references[c.index] = c.stencil_reference;
        }
        references
    }

    /// Errors with [`ReflectError::EyeBelowPlane`] when every surface switched on is seen from
    /// behind: a reflection asked for with the eye under the only floor is the caller's
    /// mistake, while one of several facing away is just skipped.
    pub fn require_front(&self) -> Result<(), ReflectError> {
        let switched_on = self.surface_count as u32 - self.skipped.disabled;
        match self.behind_height_m {
            Some(height_m) if self.skipped.behind == switched_on => {
                Err(ReflectError::EyeBelowPlane { height_m })
            }
            _ => Ok(()),
        }
    }

    /// The culling of `chosen`'s mirrored pass through `view` (the prepared reflection's
    /// mirrored camera): its screen rectangle grown by `reach_texels` texels of a
    /// `reflection_size` buffer under an `output_size` screen (plus a pixel for rounding;
    /// `None`: the reach has no bound, the whole screen). `None` with culling off.
    pub fn mirrored_culling(
        &self,
        chosen: &ChosenReflector,
        view: &ReflectedView,
        reach_texels: Option<u32>,
        output_size: [u32; 2],
        reflection_size: [u32; 2],
    ) -> Option<MirroredCulling> {
        if !self.culling {
            return None;
        }
        let rect = reach_rect(
            chosen.screen_rect,
            reach_texels,
            output_size,
            reflection_size,
        );
        Some(MirroredCulling {
            frustum: mirrored_frustum(view, rect),
            scissor: rect.scissor(reflection_size),
        })
    }
}

/// Whether an eye `height_m` above a surface's plane sees its front (a NaN height does not).
fn faces(height_m: f32) -> bool {
    height_m > 0.0
}

/// The mirrored view's volume through `rect` of the screen, cut below the reflector (what
/// its clip distance or oblique near plane removes).
pub fn mirrored_frustum(view: &ReflectedView, rect: NdcRect) -> Frustum {
    Frustum::narrowed(view.clip_from_world, rect).with_plane(view.clip_plane_world)
}

/// The screen rectangle `rect` grown by the reflection's reach (`reach_texels` texels of a
/// `reflection_size` buffer under an `output_size` screen, plus a pixel for rounding), or the
/// whole screen where the reach has no bound.
pub fn reach_rect(
    rect: NdcRect,
    reach_texels: Option<u32>,
    output_size: [u32; 2],
    reflection_size: [u32; 2],
) -> NdcRect {
    let Some(texels) = reach_texels else {
        return NdcRect::FULL;
    };
    let px_per_texel = (0..2)
        .map(|i| output_size[i] as f32 / reflection_size[i].max(1) as f32)
        .fold(1.0, f32::max);
    rect.expanded(texels as f32 * px_per_texel + 1.0, output_size)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn camera() -> CameraView {
        // 4 m above y = 0, looking down the -z axis at a point on the floor.
        CameraView::look_at(
            Vec3::new(0.0, 2.0, 6.0),
            Vec3::new(0.0, 0.0, 0.0),
            60.0,
            4.0 / 3.0,
            0.1,
            100.0,
        )
    }

    fn floor(half_m: f32, center_x: f32) -> MirrorSurface {
        MirrorSurface {
            plane: ReflectorPlane::horizontal(0.0),
            bounds: WorldBounds {
                min: Vec3::new(center_x - half_m, 0.0, -half_m),
                max: Vec3::new(center_x + half_m, 0.0, half_m),
            },
            enabled: true,
        }
    }

    fn options(max_reflectors: u32, culling: bool) -> SelectionOptions {
        SelectionOptions {
            max_reflectors,
            culling,
        }
    }

    #[test]
    fn largest_on_screen_first_with_references_in_order() {
        let surfaces = [floor(0.5, 0.0), floor(2.0, 0.0), floor(1.0, 0.0)];
        let set = ReflectorSet::select(&surfaces, &camera(), &options(8, true)).unwrap();
        let order: Vec<usize> = set.chosen().iter().map(|c| c.index).collect();
        assert_eq!(order, [1, 2, 0]);
        let references: Vec<u32> = set.chosen().iter().map(|c| c.stencil_reference).collect();
        assert_eq!(references, [1, 2, 3]);
        assert_eq!(set.stencil_references(), [3, 1, 2]);
        let fractions: Vec<f32> = set.chosen().iter().map(|c| c.screen_fraction()).collect();
        assert!(fractions[0] > fractions[1] && fractions[1] > fractions[2]);
        assert_eq!(set.skipped(), ReflectorSkips::default());
    }

    #[test]
    fn without_culling_the_surfaces_order_holds_and_nothing_is_hidden() {
        let far_aside = floor(0.5, 500.0);
        let surfaces = [floor(0.5, 0.0), far_aside, floor(2.0, 0.0)];
        let set = ReflectorSet::select(&surfaces, &camera(), &options(8, false)).unwrap();
        let order: Vec<usize> = set.chosen().iter().map(|c| c.index).collect();
        assert_eq!(order, [0, 1, 2]);
        assert!(set.chosen().iter().all(|c| c.screen_rect == NdcRect::FULL));
        let view = crate::ReflectedView::new(
            &camera(),
            &ReflectorPlane::horizontal(0.0),
            crate::ClipMethod::ClipDistance,
        )
        .unwrap();
        let culling = set.mirrored_culling(&set.chosen()[0], &view, Some(2), [64, 48], [16, 12]);
        assert_eq!(culling, None);
    }

    #[test]
    fn the_cap_keeps_the_largest_and_counts_the_rest() {
        let surfaces = [floor(0.5, 0.0), floor(2.0, 0.0), floor(1.0, 0.0)];
        let set = ReflectorSet::select(&surfaces, &camera(), &options(2, true)).unwrap();
        let order: Vec<usize> = set.chosen().iter().map(|c| c.index).collect();
        assert_eq!(order, [1, 2]);
        assert_eq!(set.skipped().over_cap, 1);
        assert_eq!(set.stencil_references(), [0, 1, 2]);
        for bad in [0, MAX_REFLECTORS + 1] {
            let err = ReflectorSet::select(&surfaces, &camera(), &options(bad, true)).unwrap_err();
            let message = err.to_string();
            assert!(
                message.contains("max_reflectors") && message.contains(&bad.to_string()),
                "{message}"
            );
        }
    }

    #[test]
    fn hidden_behind_and_disabled_surfaces_are_counted_not_chosen() {
        let behind_camera = floor(0.5, 0.0);
        let behind_camera = MirrorSurface {
            bounds: WorldBounds {
                min: Vec3::new(-0.5, 0.0, 20.0),
                max: Vec3::new(0.5, 0.0, 21.0),
            },
            ..behind_camera
        };
        // A ceiling at 3 m facing up: the eye at 2 m sees its back.
        let ceiling = MirrorSurface {
            plane: ReflectorPlane::horizontal(3.0),
            ..floor(2.0, 0.0)
        };
        let disabled = MirrorSurface {
            enabled: false,
            ..floor(2.0, 0.0)
        };
        let surfaces = [behind_camera, ceiling, disabled, floor(1.0, 0.0)];
        let set = ReflectorSet::select(&surfaces, &camera(), &options(8, true)).unwrap();
        let order: Vec<usize> = set.chosen().iter().map(|c| c.index).collect();
        assert_eq!(order, [3]);
        assert_eq!(
            set.skipped(),
            ReflectorSkips {
                hidden: 1,
                behind: 1,
                over_cap: 0,
                disabled: 1,
            }
        );
        assert_eq!(set.stencil_references(), [0, 0, 0, 1]);
        assert!(set.require_front().is_ok(), "one of several facing away");
    }

    #[test]
    fn every_surface_from_behind_is_the_eye_below_the_plane() {
        let surfaces = [
            MirrorSurface {
                plane: ReflectorPlane::horizontal(3.0),
                ..floor(2.0, 0.0)
            },
            MirrorSurface {
                enabled: false,
                ..floor(2.0, 0.0)
            },
        ];
        let set = ReflectorSet::select(&surfaces, &camera(), &options(8, true)).unwrap();
        assert!(set.chosen().is_empty());
        match set.require_front() {
            Err(ReflectError::EyeBelowPlane { height_m }) => assert_eq!(height_m, -1.0),
            other => panic!("{other:?}"),
        }
        // The eye on the plane sees neither side; a NaN eye sees nothing.
        let on_plane =
            CameraView::look_at(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), 60.0, 1.0, 0.1, 10.0);
        let set = ReflectorSet::select(&[floor(1.0, 0.0)], &on_plane, &options(1, true)).unwrap();
        assert_eq!(set.skipped().behind, 1);
        assert!(set.require_front().is_err());
        assert!(ReflectorSet::select(&[], &camera(), &options(1, true))
            .unwrap()
            .require_front()
            .is_ok());
    }

    #[test]
    fn mirrored_culling_narrows_to_the_reach_and_scissors_the_buffer() {
        let surfaces = [floor(0.5, 0.0)];
        let set = ReflectorSet::select(&surfaces, &camera(), &options(1, true)).unwrap();
        let chosen = set.chosen()[0];
        let view = crate::ReflectedView::new(
            &camera(),
            &surfaces[0].plane,
            crate::ClipMethod::ClipDistance,
        )
        .unwrap();
        let culling = set
            .mirrored_culling(&chosen, &view, Some(1), [256, 192], [64, 48])
            .unwrap();
        let [x, y, width, height] = culling.scissor.unwrap();
        assert!(width < 64 && height < 48, "{:?}", culling.scissor);
        assert!(x + width <= 64 && y + height <= 48);
        // The grown rectangle holds the surface's own rectangle.
        let grown = reach_rect(chosen.screen_rect, Some(1), [256, 192], [64, 48]);
        assert!(grown.min[0] < chosen.screen_rect.min[0]);
        assert!(grown.max[1] > chosen.screen_rect.max[1]);
        // An unbounded reach is the whole screen.
        let unbounded = set
            .mirrored_culling(&chosen, &view, None, [256, 192], [64, 48])
            .unwrap();
        assert_eq!(unbounded.scissor, Some([0, 0, 64, 48]));
    }
}
