//! The typed pass chain of a prepared reflection: what [`ReflectionFrame::prepare`] returns
//! (a [`PreparedFrame`], owned, borrowing nothing, so prepare and record can sit in different
//! phases of an engine), and the chain that records it in the only order that works:
//!
//! ```text
//! frame.recorder(&reflector, &prepared)?   -> ReflectionRecorder  (checks it is this frame's)
//!     .begin_reflected_pass(encoder, ..)   -> ReflectedPass       (draw the mirrored scene)
//!     .finish()                            -> ReflectedScene
//!     .filter(encoder, ..)                 -> FilteredReflection  (the model's passes)
//!     .composite(device, encoder, &target) -> Result<(), _>       (onto the floor)
//! ```
//!
//! Each step consumes the one before, so none can be skipped, repeated or reordered, and each
//! records every pass it stands for ([`PreparedFrame::recorded_passes`] lists them): no step
//! silently does nothing. [`ReflectionRecorder::record`] runs the whole chain with a closure.

use crate::frame::VERTICES_PER_PLANE;
use crate::fullscreen::{color_pass, read_only_depth_stencil, ColorTarget};
use crate::{
    Attenuation, FloorMask, FrameStats, GlossyReflector, PassTimestamps, ReflectError,
    ReflectedView, ReflectionFrame, ReflectionModel, ReflectionPass,
};

/// The targets of the main pass the composite draws into.
#[derive(Clone, Copy, Debug)]
pub struct CompositeTarget<'a> {
    /// The main pass's colour target (multisampled when the descriptor's `sample_count` is).
    pub color: &'a wgpu::TextureView,
    /// Where a multisampled `color` resolves to: the composite is then the last pass that draws
    /// into `color` and resolves it (the main pass stores its multisampled colour and resolves
    /// nothing). `None` when single-sampled, or when the caller resolves later itself.
    pub resolve_target: Option<&'a wgpu::TextureView>,
    /// The main pass's depth, as the reflector's [`FloorMask`] reads it.
    pub floor: FloorDepth<'a>,
}

/// The main pass's depth as the composite reads it, one variant per [`FloorMask`].
#[derive(Clone, Copy, Debug)]
pub enum FloorDepth<'a> {
    /// [`FloorMask::Stencil`]: the main pass's depth-stencil view, attached read-only so the
    /// composite tests the stencil.
    Stencil(&'a wgpu::TextureView),
    /// [`FloorMask::Depth`]: a depth-only view of the main pass's depth texture
    /// (`aspect: DepthOnly`, `TEXTURE_BINDING` usage), sampled to find the floor.
    Sampled(&'a wgpu::TextureView),
}

impl FloorDepth<'_> {
    fn name(&self) -> &'static str {
        match self {
            FloorDepth::Stencil(_) => "FloorDepth::Stencil",
            FloorDepth::Sampled(_) => "FloorDepth::Sampled",
        }
    }
}

/// A reflection prepared for this frame by [`ReflectionFrame::prepare`]: the mirrored view to
/// draw the scene with, the passes that will run and the statistics. It borrows nothing;
/// record it with [`ReflectionFrame::recorder`] on the frame that prepared it.
#[derive(Clone, Debug, PartialEq)]
pub struct PreparedFrame {
    pub(crate) view: ReflectedView,
    pub(crate) stats: FrameStats,
    pub(crate) recorded: Vec<ReflectionPass>,
    pub(crate) reach_texels: Option<u32>,
    pub(crate) reflection_size: [u32; 2],
    /// The frame's [`ReflectionFrame::prepare`] count when this was made.
    pub(crate) generation: u64,
    /// A buffer of the frame that made it, which identifies that frame.
    pub(crate) frame_id: wgpu::Buffer,
}

impl PreparedFrame {
    /// The mirrored camera and clip state the caller draws its scene with.
    pub fn view(&self) -> &ReflectedView {
        &self.view
    }

    /// Statistics of this frame.
    pub fn stats(&self) -> FrameStats {
        self.stats
    }

    /// The reflection buffer's size in pixels.
    pub fn reflection_size(&self) -> [u32; 2] {
        self.reflection_size
    }

    /// The passes the chain records, in order: for the paper model no attenuation pass when it
    /// is `Off` and no blur pass without blur; for the GGX model no mip chain where its filter
    /// reads none. Timers size their queries from it ([`PassTimestamps`]).
    pub fn recorded_passes(&self) -> &[ReflectionPass] {
        &self.recorded
    }

    /// How far around a pixel, in texels of the reflection buffer, the composite's value there
    /// is read from: the paper model's 4x4 blur and the composite's bilinear upsampling reach
    /// 4 texels (2 without blur), the sharp GGX floor (alpha 0) 3. Anything the mirrored pass
    /// draws farther than that outside the floor's screen rectangle is never seen, so a caller
    /// may cull and scissor the mirrored pass to that rectangle grown by this much
    /// ([`crate::ReflectorSet::mirrored_culling`]). `None` for a rough GGX floor, whose lobe
    /// (read from the whole mip chain) has no fixed reach: cull against the whole mirrored view.
    pub fn reach_texels(&self) -> Option<u32> {
        self.reach_texels
    }
}

/// [`PreparedFrame::reach_texels`] of a model.
pub(crate) fn reach_texels(model: &ReflectionModel) -> Option<u32> {
    match model {
        ReflectionModel::Paper(paper) if paper.blur => Some(4),
        ReflectionModel::Paper(_) => Some(2),
        ReflectionModel::Ggx(ggx) if !ggx.gathers() => Some(3),
        ReflectionModel::Ggx(_) => None,
    }
}

/// The passes a frame prepared with its model records, in order.
pub(crate) fn list_passes(frame: &ReflectionFrame) -> Vec<ReflectionPass> {
    let mips = records_mip_chain(frame);
    ReflectionPass::ALL
        .into_iter()
        .filter(|pass| match (&frame.model, pass) {
            (_, ReflectionPass::Reflected | ReflectionPass::Composite) => true,
            (ReflectionModel::Paper(paper), ReflectionPass::Attenuation) => {
                paper.attenuation != Attenuation::Off
            }
            (ReflectionModel::Paper(paper), ReflectionPass::Blur) => paper.blur,
            (ReflectionModel::Ggx(_), ReflectionPass::MipChain) => mips,
            (ReflectionModel::Ggx(_), ReflectionPass::Filter) => true,
            _ => false,
        })
        .collect()
}

/// Whether the frame builds the mip chain: the GGX model's filter reads it unless the floor is
/// smooth or the footprint is shown, and a one-texel buffer has no chain.
fn records_mip_chain(frame: &ReflectionFrame) -> bool {
    match &frame.model {
        ReflectionModel::Ggx(ggx) => {
            ggx.gathers() && !ggx.debug_footprint && !frame.targets.mip_chain.is_empty()
        }
        ReflectionModel::Paper(_) => false,
    }
}

impl ReflectionFrame {
    /// The recorder of `prepared`, the last [`prepare`](Self::prepare) of this frame with
    /// `reflector` (the one that created it). Errors when `prepared` is from another frame or
    /// from an earlier prepare of this one, whose targets and uniforms are gone.
    pub fn recorder<'a>(
        &'a self,
        reflector: &'a GlossyReflector,
        prepared: &PreparedFrame,
    ) -> Result<ReflectionRecorder<'a>, ReflectError> {
        if prepared.frame_id != self.mask_uniforms {
            return Err(ReflectError::OtherFrame);
        }
        if prepared.generation != self.generation {
            return Err(ReflectError::StalePrepare {
                prepared: prepared.generation,
                frame: self.generation,
            });
        }
        Ok(ReflectionRecorder {
            chain: Chain {
                frame: self,
                reflector,
                view: prepared.view,
                recorded: prepared.recorded.clone(),
            },
        })
    }
}

/// Group 1 of the composite: the environment term's uniforms, and the depth mask's uniforms
/// and `sampled_view` (the main pass's depth) under [`FloorMask::Depth`].
fn composite_frame_group(
    device: &wgpu::Device,
    frame: &ReflectionFrame,
    reflector: &GlossyReflector,
    sampled_view: Option<&wgpu::TextureView>,
) -> wgpu::BindGroup {
    let mut entries = vec![wgpu::BindGroupEntry {
        binding: crate::composite::ENVIRONMENT_UNIFORMS_BINDING,
        resource: frame.composite_environment.as_entire_binding(),
    }];
    if let Some(view) = sampled_view {
        let binding = if reflector.descriptor.sample_count > 1 {
            2
        } else {
            1
        };
        entries.push(wgpu::BindGroupEntry {
            binding: 0,
            resource: frame.mask_uniforms.as_entire_binding(),
        });
        entries.push(wgpu::BindGroupEntry {
            binding,
            resource: wgpu::BindingResource::TextureView(view),
        });
    }
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("glossy composite frame"),
        layout: &reflector.composite.frame_layout,
        entries: &entries,
    })
}

/// What every step of the chain records with.
#[derive(Debug)]
struct Chain<'a> {
    frame: &'a ReflectionFrame,
    reflector: &'a GlossyReflector,
    view: ReflectedView,
    recorded: Vec<ReflectionPass>,
}

/// The first step: begins the mirrored pass, or records the whole chain.
#[derive(Debug)]
pub struct ReflectionRecorder<'a> {
    chain: Chain<'a>,
}

impl<'a> ReflectionRecorder<'a> {
    /// The mirrored camera and clip state the caller draws its scene with.
    pub fn view(&self) -> &ReflectedView {
        &self.chain.view
    }

    /// Begins the mirrored-scene pass on the reflection targets (colour cleared to the
    /// background, depth to 1). Draw the scene into it with [`view`](Self::view), then
    /// [`ReflectedPass::finish`] it.
    pub fn begin_reflected_pass<'e>(
        self,
        encoder: &'e mut wgpu::CommandEncoder,
        timestamps: Option<PassTimestamps<'_>>,
    ) -> ReflectedPass<'e, 'a> {
        let chain = self.chain;
        let targets = &chain.frame.targets;
        let pass = color_pass(
            encoder,
            "glossy reflected scene",
            ColorTarget::clear(&targets.color, chain.frame.background),
            Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            chain.writes(timestamps.as_ref(), ReflectionPass::Reflected),
        );
        ReflectedPass {
            pass,
            next: ReflectedScene { chain },
        }
    }

    /// Records the whole reflection after the caller's main pass: the mirrored scene (drawn by
    /// `draw_scene` with [`view`](Self::view)), the model's passes and the composite, each in
    /// its own debug group (see [`DebugGroups`](crate::DebugGroups)). Errors, before recording
    /// anything, when `target.floor` is not the variant of the reflector's [`FloorMask`].
    pub fn record(
        self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        target: &CompositeTarget<'_>,
        timestamps: Option<PassTimestamps<'_>>,
        draw_scene: impl FnOnce(&mut wgpu::RenderPass<'_>, &ReflectedView),
    ) -> Result<(), ReflectError> {
        self.chain.check_floor(target)?;
        let reflector = self.chain.reflector;
        let mut scene = None;
        reflector.debug_group(encoder, "glossy reflected scene", |encoder| {
            let mut pass = self.begin_reflected_pass(encoder, timestamps);
            let view = *pass.view();
            draw_scene(&mut pass, &view);
            scene = Some(pass.finish());
        });
        let scene = scene.expect("the debug group runs its closure");
        scene
            .filter(encoder, timestamps)
            .composite(device, encoder, target, timestamps)
    }
}

/// The mirrored-scene pass, open: draw into it (it derefs to the [`wgpu::RenderPass`]), then
/// [`finish`](Self::finish) it for the next step.
#[derive(Debug)]
pub struct ReflectedPass<'e, 'a> {
    pass: wgpu::RenderPass<'e>,
    next: ReflectedScene<'a>,
}

impl<'e, 'a> ReflectedPass<'e, 'a> {
    /// The mirrored camera and clip state to draw the scene with.
    pub fn view(&self) -> &ReflectedView {
        &self.next.chain.view
    }

    /// Ends the pass.
    pub fn finish(self) -> ReflectedScene<'a> {
        drop(self.pass);
        self.next
    }
}

impl<'e> std::ops::Deref for ReflectedPass<'e, '_> {
    type Target = wgpu::RenderPass<'e>;
    fn deref(&self) -> &Self::Target {
        &self.pass
    }
}

impl std::ops::DerefMut for ReflectedPass<'_, '_> {
    fn deref_mut(&mut self) -> &mut Self::Target {
        &mut self.pass
    }
}

/// The mirrored scene, drawn: next, the model's passes.
#[derive(Debug)]
pub struct ReflectedScene<'a> {
    chain: Chain<'a>,
}

impl<'a> ReflectedScene<'a> {
    /// Records the model's passes on the mirrored scene: attenuation and blur (paper model), or
    /// the mip chain and the lobe filter (GGX model), those of
    /// [`PreparedFrame::recorded_passes`].
    pub fn filter(
        self,
        encoder: &mut wgpu::CommandEncoder,
        timestamps: Option<PassTimestamps<'_>>,
    ) -> FilteredReflection<'a> {
        let chain = &self.chain;
        for pass in &chain.recorded {
            match pass {
                ReflectionPass::Attenuation => chain.record_attenuation(encoder, timestamps),
                ReflectionPass::Blur => chain.record_blur(encoder, timestamps),
                ReflectionPass::MipChain => chain.record_mip_chain(encoder, timestamps),
                ReflectionPass::Filter => chain.record_filter(encoder, timestamps),
                ReflectionPass::Reflected | ReflectionPass::Composite => {}
            }
        }
        FilteredReflection { chain: self.chain }
    }
}

/// The reflection, filtered: last, the composite onto the floor.
#[derive(Debug)]
pub struct FilteredReflection<'a> {
    chain: Chain<'a>,
}

impl FilteredReflection<'_> {
    /// Adds the reflection onto `target.color` inside the floor's mask (the descriptor's
    /// [`FloorMask`]), resolving into `target.resolve_target` when one is given. Errors when
    /// `target.floor` is not the variant of that mask.
    pub fn composite(
        self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        target: &CompositeTarget<'_>,
        timestamps: Option<PassTimestamps<'_>>,
    ) -> Result<(), ReflectError> {
        self.chain
            .record_composite(device, encoder, target, timestamps)
    }
}

impl Chain<'_> {
    /// The timestamp writes of `pass`, at its place in [`recorded_passes`](Self::recorded_passes).
    fn writes<'q>(
        &self,
        timestamps: Option<&PassTimestamps<'q>>,
        pass: ReflectionPass,
    ) -> Option<wgpu::RenderPassTimestampWrites<'q>> {
        let timestamps = timestamps?;
        let k = self.recorded.iter().position(|p| *p == pass)? as u32;
        let index = timestamps.first_index + 2 * k;
        Some(wgpu::RenderPassTimestampWrites {
            query_set: timestamps.query_set,
            beginning_of_pass_write_index: Some(index),
            end_of_pass_write_index: Some(index + 1),
        })
    }

    /// Fades the reflection: attenuation planes (depth-tested against the mirrored scene) or
    /// the exact per-pixel attenuation (paper model, attenuation not `Off`).
    fn record_attenuation(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timestamps: Option<PassTimestamps<'_>>,
    ) {
        let (frame, reflector) = (self.frame, self.reflector);
        let targets = &frame.targets;
        let Some(paper) = frame.paper() else {
            return;
        };
        let timestamp_writes = self.writes(timestamps.as_ref(), ReflectionPass::Attenuation);
        let color = ColorTarget::load(&targets.color);
        match paper.attenuation {
            Attenuation::Off => {}
            Attenuation::Planes { count, .. } => {
                reflector.debug_group(encoder, "glossy attenuation planes", |encoder| {
                    let mut pass = color_pass(
                        encoder,
                        "glossy attenuation planes",
                        color,
                        Some(read_only_depth_stencil(&targets.depth)),
                        timestamp_writes,
                    );
                    pass.set_pipeline(&reflector.planes_pipeline);
                    pass.set_bind_group(0, &frame.planes_bind_group, &[]);
                    pass.set_vertex_buffer(0, frame.plane_instances.slice(..));
                    pass.draw(0..VERTICES_PER_PLANE, 0..count);
                });
            }
            Attenuation::Analytic => {
                reflector.debug_group(encoder, "glossy analytic attenuation", |encoder| {
                    let mut pass = color_pass(
                        encoder,
                        "glossy analytic attenuation",
                        color,
                        None,
                        timestamp_writes,
                    );
                    pass.set_pipeline(&reflector.analytic_pipeline);
                    pass.set_bind_group(0, &targets.analytic, &[]);
                    pass.draw(0..3, 0..1);
                });
            }
        }
    }

    /// Blurs the faded reflection with the 4x4 kernel (paper model with blur).
    fn record_blur(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timestamps: Option<PassTimestamps<'_>>,
    ) {
        let (frame, reflector) = (self.frame, self.reflector);
        let targets = &frame.targets;
        if !frame.paper().is_some_and(|paper| paper.blur) {
            return;
        }
        reflector.debug_group(encoder, "glossy blur", |encoder| {
            let mut pass = color_pass(
                encoder,
                "glossy blur 4x4",
                ColorTarget::clear(&targets.blurred, wgpu::Color::BLACK),
                None,
                self.writes(timestamps.as_ref(), ReflectionPass::Blur),
            );
            pass.set_pipeline(&reflector.blur_pipeline);
            pass.set_bind_group(0, &targets.blur_source, &[]);
            pass.draw(0..3, 0..1);
        });
    }

    /// Builds the coverage-premultiplied mip chain of the reflection (GGX model where its
    /// filter reads one), one 2x2 box level after the other.
    fn record_mip_chain(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timestamps: Option<PassTimestamps<'_>>,
    ) {
        let reflector = self.reflector;
        let targets = &self.frame.targets;
        if !records_mip_chain(self.frame) {
            return;
        }
        reflector.debug_group(encoder, "glossy ggx mip chain", |encoder| {
            let last = targets.mip_chain.len() - 1;
            for (i, (level, source)) in targets.mip_chain.iter().enumerate() {
                // One timed span over all levels: the first pass writes its beginning, the last
                // its end, the ones between write nothing (wgpu refuses a write with neither
                // index).
                let timestamp_writes = self
                    .writes(timestamps.as_ref(), ReflectionPass::MipChain)
                    .filter(|_| i == 0 || i == last)
                    .map(|mut writes| {
                        if i != 0 {
                            writes.beginning_of_pass_write_index = None;
                        }
                        if i != last {
                            writes.end_of_pass_write_index = None;
                        }
                        writes
                    });
                let mut pass = color_pass(
                    encoder,
                    "glossy ggx mip level",
                    ColorTarget::clear(level, wgpu::Color::TRANSPARENT),
                    None,
                    timestamp_writes,
                );
                pass.set_pipeline(&reflector.ggx.downsample_pipeline);
                pass.set_bind_group(0, source, &[]);
                pass.draw(0..3, 0..1);
            }
        });
    }

    /// Gathers the GGX lobe from the mip chain into the filtered target (GGX model).
    fn record_filter(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timestamps: Option<PassTimestamps<'_>>,
    ) {
        let (frame, reflector) = (self.frame, self.reflector);
        let targets = &frame.targets;
        let ReflectionModel::Ggx(ggx) = &frame.model else {
            return;
        };
        reflector.debug_group(encoder, "glossy ggx filter", |encoder| {
            let mut pass = color_pass(
                encoder,
                "glossy ggx filter",
                ColorTarget::clear(&targets.blurred, wgpu::Color::TRANSPARENT),
                None,
                self.writes(timestamps.as_ref(), ReflectionPass::Filter),
            );
            let environment = frame.environment.as_ref();
            let textures = frame
                .floor_textures
                .as_ref()
                .zip(frame.ggx.roughness.as_ref());
            let texturing = textures.map(|((_, texturing), _)| *texturing);
            pass.set_pipeline(
                reflector
                    .ggx
                    .filter_for(ggx, environment.is_some(), texturing),
            );
            pass.set_bind_group(0, &targets.ggx_filter, &[]);
            pass.set_bind_group(1, environment.unwrap_or(&reflector.ggx.no_environment), &[]);
            if let Some(((floor, _), table)) = textures {
                pass.set_bind_group(2, floor, &[]);
                pass.set_bind_group(3, &table.bind_group, &[]);
            }
            pass.draw(0..3, 0..1);
        });
    }

    /// Adds the reflection onto `target.color` inside the floor's mask (the descriptor's
    /// [`FloorMask`]), resolving into `target.resolve_target` when one is given. Errors when
    /// `target.floor` is not the variant of that mask.
    fn record_composite(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        target: &CompositeTarget<'_>,
        timestamps: Option<PassTimestamps<'_>>,
    ) -> Result<(), ReflectError> {
        let (frame, reflector) = (self.frame, self.reflector);
        let targets = &frame.targets;
        self.check_floor(target)?;
        let (stencil_view, sampled_view) = match target.floor {
            FloorDepth::Stencil(view) => (Some(view), None),
            FloorDepth::Sampled(view) => (None, Some(view)),
        };
        let composite_frame = composite_frame_group(device, frame, reflector, sampled_view);
        // Only the paper model's composite adds the environment: the GGX filter already did.
        let environment = frame
            .environment
            .as_ref()
            .filter(|_| frame.paper().is_some());
        reflector.debug_group(encoder, "glossy composite", |encoder| {
            let mut pass = color_pass(
                encoder,
                "glossy composite",
                ColorTarget {
                    resolve_target: target.resolve_target,
                    ..ColorTarget::load(target.color)
                },
                stencil_view.map(read_only_depth_stencil),
                self.writes(timestamps.as_ref(), ReflectionPass::Composite),
            );
            pass.set_pipeline(reflector.composite.pipeline(environment.is_some()));
            if stencil_view.is_some() {
                pass.set_stencil_reference(frame.stencil_reference);
            }
            let filtered = frame.paper().is_none_or(|paper| paper.blur);
            let source = if filtered {
                &targets.composite_blurred
            } else {
                &targets.composite_sharp
            };
            pass.set_bind_group(0, source, &[]);
            pass.set_bind_group(1, &composite_frame, &[]);
            pass.set_bind_group(2, environment.unwrap_or(&reflector.ggx.no_environment), &[]);
            pass.draw(0..3, 0..1);
        });
        Ok(())
    }

    /// Errors when `target.floor` is not the variant of the reflector's [`FloorMask`].
    fn check_floor(&self, target: &CompositeTarget<'_>) -> Result<(), ReflectError> {
        match (self.reflector.descriptor.floor_mask, target.floor) {
            (FloorMask::Stencil(_), FloorDepth::Stencil(_))
            | (FloorMask::Depth { .. }, FloorDepth::Sampled(_)) => Ok(()),
            (FloorMask::Stencil(_), given) => Err(ReflectError::FloorDepth {
                mask: "FloorMask::Stencil",
                given: given.name(),
            }),
            (FloorMask::Depth { .. }, given) => Err(ReflectError::FloorDepth {
                mask: "FloorMask::Depth",
                given: given.name(),
            }),
        }
    }
}
