//! Per-pixel roughness and metalness of a GGX floor (docs/materials.md): a texture the engine
//! binds, in glTF's `metallicRoughnessTexture` layout, and the map from a world point on the
//! reflector to that texture's coordinates. With [`FloorTextures`] in
//! [`FrameInputs::floor_textures`](crate::FrameInputs::floor_textures), the GGX filter runs a
//! specialised entry point (`fs_textured` of ggx_filter.wgsl) that gives each reflection texel
//! its own lobe: footprint, mip level and directional albedo E(theta, a) from its own alpha,
//! read from a table of lobes over perceptual roughness ([`RoughnessTable`]).
//!
//! The GPU data is split by owner: group 2 is the engine's ([`FloorTextures`]: the texture
//! and its sampler, made once), group 3 the frame's ([`RoughnessTable`]: the factors and the
//! map as a uniform, and the lobe table, recomputed only when the index of refraction changes).

use crate::bindings::{sampler_entry, texture_entry, uniform_entry};
use crate::{GgxMaterial, ReflectError};
use glossy_optics::{GgxTable, GGX_THETA_BINS};

/// Perceptual roughness values the lobe table holds, evenly from 0 to 1. Between two rows the
/// filter interpolates linearly in alpha = roughness^2; with rows 1/32 apart the result is
/// within 1 to 3% of a lobe sigma of the exact table at every incidence (measured at
/// roughness 0.1, 0.3 and 0.6), the level of each table's own sampling error (about 1%,
/// docs/ggx.md). 17 rows gave up to 50% at roughness 0.1 (docs/materials.md).
pub const ROUGHNESS_ROWS: u32 = 33;
/// vec4 texels per theta bin in a row of the lobe table (as in the uniform table of ggx.rs).
const TEXELS_PER_BIN: u32 = 3;

/// Keep in sync with `FloorMaterialUniforms` in ggx_filter.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct FloorMaterialUniforms {
    /// Rows of the affine map from a world point to the texture's (u, v).
    uv_from_world_u: [f32; 4],
    uv_from_world_v: [f32; 4],
    /// Perceptual roughness factor, metallic factor, table rows - 1, unused.
    params: [f32; 4],
    /// Rows of the affine map from a world point to the normal map's (u, v).
    normal_uv_from_world_u: [f32; 4],
    normal_uv_from_world_v: [f32; 4],
    /// The normal map's scale (glTF `normalTexture.scale`), unused x3.
    normal_params: [f32; 4],
    /// The coat's factor and perceptual roughness, unused x2.
    coat: [f32; 4],
}
const _: () = assert!(size_of::<FloorMaterialUniforms>() == 112);

/// What [`FloorTextures::new`] binds.
#[derive(Clone, Copy, Debug)]
pub struct FloorTexturesDescriptor<'a> {
    /// Label of the bind group.
    pub label: &'a str,
    /// A linear (not sRGB) 2D texture in glTF's `metallicRoughnessTexture` layout: green is
    /// perceptual roughness, blue metalness, both multiplied by the material's factors
    /// ([`GgxMaterial::alpha`] as perceptual `sqrt(alpha)`, [`GgxMaterial::metallic`]). With
    /// mips, so a texel far away reads the mean over its footprint.
    pub metallic_roughness: &'a wgpu::TextureView,
    /// How it is sampled (the glTF sampler: wrap and filter).
    pub sampler: &'a wgpu::Sampler,
    /// The affine map from a world point on the reflector to the texture's coordinates, as
    /// two rows: `u = dot(rows[0], (p, 1))`, `v = dot(rows[1], (p, 1))` (the mesh's UVs and
    /// the texture transform folded together; a floor's UVs are affine in its plane).
    pub uv_from_world: [[f32; 4]; 2],
    /// The smallest and largest green value (perceptual roughness before the factor) the
    /// texture holds, in [0, 1]: the smoothest sizes the reflection buffer. `[0, 1]` when
    /// unknown, which sizes it for a mirror.
    pub roughness_range: [f32; 2],
    /// The smallest and largest blue value (metalness before the factor), in [0, 1]; `[0, 1]`
    /// when unknown. A texture constant in both channels (and no normal map) is the constant
    /// material it multiplies out to: the frame filters it exactly as that material, at no cost.
    pub metallic_range: [f32; 2],
    /// The floor's normal map, if it has one: the reflected direction of each texel follows
    /// the perturbed normal.
    pub normal: Option<FloorNormalMap<'a>>,
}

/// A floor's tangent-space normal map (glTF's `normalTexture`: +X along the texture's u, +Y
/// along the normal crossed with it, as the Khronos sample viewer builds the frame without
/// tangents), for [`FloorTexturesDescriptor::normal`].
#[derive(Clone, Copy, Debug)]
pub struct FloorNormalMap<'a> {
    /// A linear 2D texture, RGB = normal * 0.5 + 0.5, with mips.
    pub view: &'a wgpu::TextureView,
    /// How it is sampled.
    pub sampler: &'a wgpu::Sampler,
    /// The affine map from a world point on the reflector to its coordinates (as
    /// [`FloorTexturesDescriptor::uv_from_world`]).
    pub uv_from_world: [[f32; 4]; 2],
    /// glTF's `scale` of the normal's X and Y.
    pub scale: f32,
}

/// A GGX floor's metallic-roughness texture, bound for the filter (group 2 of
/// `fs_textured`). Made once per texture; pass it in every frame's
/// [`FrameInputs::floor_textures`](crate::FrameInputs::floor_textures).
#[derive(Debug)]
pub struct FloorTextures {
    pub(crate) bind_group: wgpu::BindGroup,
    uv_from_world: [[f32; 4]; 2],
    roughness_range: [f32; 2],
    metallic_range: [f32; 2],
    /// The normal map's map and scale, if there is one.
    normal: Option<([[f32; 4]; 2], f32)>,
}

/// The layout of group 2 of `fs_textured`: the engine's texture and sampler.
pub(crate) fn floor_textures_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("glossy floor textures"),
        entries: &[
            texture_entry(0, true),
            sampler_entry(1),
            texture_entry(2, true),
            sampler_entry(3),
        ],
    })
}

/// A flat normal map (one texel pointing along the normal) and its sampler: what group 2
/// binds for a floor without one (its pipelines never read it).
fn flat_normal_map(device: &wgpu::Device) -> (wgpu::TextureView, wgpu::Sampler) {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("glossy flat normal map"),
        size: wgpu::Extent3d {
            width: 1,
            height: 1,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8Unorm,
        usage: wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    });
    let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("glossy flat normal map"),
        ..Default::default()
    });
    (
        texture.create_view(&wgpu::TextureViewDescriptor::default()),
        sampler,
    )
}

/// The layout of group 3 of `fs_textured`: the frame's uniform and lobe table.
pub(crate) fn roughness_table_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("glossy roughness table"),
        entries: &[
            uniform_entry(0, size_of::<FloorMaterialUniforms>()),
            texture_entry(1, false),
        ],
    })
}

impl FloorTextures {
    /// Binds the engine's texture. Errors name the descriptor field that is out of range.
    pub fn new(
        device: &wgpu::Device,
        descriptor: &FloorTexturesDescriptor<'_>,
    ) -> Result<Self, ReflectError> {
        let normal_map = descriptor.normal.map(|n| n.uv_from_world);
        let maps = std::iter::once(descriptor.uv_from_world).chain(normal_map);
        let scale = descriptor.normal.map_or(1.0, |n| n.scale);
        if !scale.is_finite() {
            return Err(ReflectError::OutOfRange {
                field: "FloorNormalMap::scale",
                value: scale.to_string(),
                range: "finite numbers".into(),
            });
        }
        if !maps
            .flat_map(|m| m.into_iter().flatten())
            .all(|v| v.is_finite())
        {
            return Err(ReflectError::OutOfRange {
                field: "FloorTexturesDescriptor::uv_from_world",
                value: format!("{:?}", descriptor.uv_from_world),
                range: "finite numbers".into(),
            });
        }
        for (field, [low, high]) in [
            (
                "FloorTexturesDescriptor::roughness_range",
                descriptor.roughness_range,
            ),
            (
                "FloorTexturesDescriptor::metallic_range",
                descriptor.metallic_range,
            ),
        ] {
            if !(0.0..=1.0).contains(&low) || !(low..=1.0).contains(&high) {
                return Err(ReflectError::OutOfRange {
                    field,
                    value: format!("{:?}", [low, high]),
                    range: "[low, high] with 0 <= low <= high <= 1".into(),
                });
            }
        }
        let layout = floor_textures_layout(device);
        let flat = descriptor.normal.is_none().then(|| flat_normal_map(device));
        let (normal_view, normal_sampler) = match (&descriptor.normal, &flat) {
            (Some(n), _) => (n.view, n.sampler),
            (None, Some((view, sampler))) => (view, sampler),
            (None, None) => unreachable!("a flat map is made where there is no normal map"),
        };
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(descriptor.label),
            layout: &layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(descriptor.metallic_roughness),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(descriptor.sampler),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(normal_view),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::Sampler(normal_sampler),
                },
            ],
        });
        Ok(Self {
            bind_group,
            uv_from_world: descriptor.uv_from_world,
            roughness_range: descriptor.roughness_range,
            metallic_range: descriptor.metallic_range,
            normal: descriptor.normal.map(|n| (n.uv_from_world, n.scale)),
        })
    }

    /// Whether the floor has a normal map (its filter runs the `NORMAL_MAP` pipelines).
    pub fn has_normal_map(&self) -> bool {
        self.normal.is_some()
    }

    /// The constant material a texture constant in both channels multiplies out to with
    /// `material`'s factors; `None` where the texture varies.
    pub fn constant_material(&self, material: &GgxMaterial) -> Option<GgxMaterial> {
        let [r_low, r_high] = self.roughness_range;
        let [m_low, m_high] = self.metallic_range;
        let constant = r_low == r_high && m_low == m_high && self.normal.is_none();
        constant.then_some(GgxMaterial {
            alpha: material.alpha * r_low * r_low,
            metallic: material.metallic * m_low,
            ..*material
        })
    }

    /// The smoothest GGX alpha the floor has with `material`'s factor: what sizes the
    /// reflection buffer under [`Resolution::Auto`](crate::Resolution::Auto).
    pub fn smoothest_alpha(&self, material: &GgxMaterial) -> f32 {
        material.alpha * self.roughness_range[0] * self.roughness_range[0]
    }
}

/// The frame's half of the textured filter: the factors and the map as a uniform, and the lobe
/// table over perceptual roughness for one index of refraction, bound as group 3.
#[derive(Debug)]
pub(crate) struct RoughnessTable {
    uniforms: wgpu::Buffer,
    table: wgpu::Texture,
    pub(crate) bind_group: wgpu::BindGroup,
    /// The ior of the table's contents, as bits so the key compares exactly.
    ior_key: Option<u32>,
}

impl RoughnessTable {
    pub(crate) fn new(device: &wgpu::Device) -> Self {
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("glossy floor material uniforms"),
            size: size_of::<FloorMaterialUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let table = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("glossy roughness lobe table"),
            size: wgpu::Extent3d {
                width: GGX_THETA_BINS as u32 * TEXELS_PER_BIN,
                height: ROUGHNESS_ROWS,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let view = table.create_view(&wgpu::TextureViewDescriptor::default());
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("glossy roughness table"),
            layout: &roughness_table_layout(device),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniforms.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&view),
                },
            ],
        });
        Self {
            uniforms,
            table,
            bind_group,
            ior_key: None,
        }
    }

    /// Uploads this frame's factors and map, and recomputes the lobe table when the index of
    /// refraction changed. Returns the table's CPU time in milliseconds when it was recomputed.
    pub(crate) fn prepare(
        &mut self,
        queue: &wgpu::Queue,
        textures: &FloorTextures,
        material: &GgxMaterial,
    ) -> Result<Option<f64>, ReflectError> {
        let mut table_ms = None;
        if self.ior_key != Some(material.ior.to_bits()) {
            let start = web_time::Instant::now();
            let texels = table_texels(material.ior)?;
            table_ms = Some(start.elapsed().as_secs_f64() * 1e3);
            let width = GGX_THETA_BINS as u32 * TEXELS_PER_BIN;
            queue.write_texture(
                self.table.as_image_copy(),
                bytemuck::cast_slice(&texels),
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(width * 16),
                    rows_per_image: Some(ROUGHNESS_ROWS),
                },
                self.table.size(),
            );
            self.ior_key = Some(material.ior.to_bits());
        }
        let [u_row, v_row] = textures.uv_from_world;
        let ([normal_u, normal_v], scale) = textures.normal.unwrap_or(([[0.0; 4]; 2], 0.0));
        let uniforms = FloorMaterialUniforms {
            uv_from_world_u: u_row,
            uv_from_world_v: v_row,
            params: [
                material.alpha.sqrt(),
                material.metallic,
                (ROUGHNESS_ROWS - 1) as f32,
                0.0,
            ],
            normal_uv_from_world_u: normal_u,
            normal_uv_from_world_v: normal_v,
            normal_params: [scale, 0.0, 0.0, 0.0],
            coat: [material.coat.factor, material.coat.alpha.sqrt(), 0.0, 0.0],
        };
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&uniforms));
        Ok(table_ms)
    }
}

/// The lobe table's texels: row j is the [`GgxTable`] of perceptual roughness
/// j / (ROUGHNESS_ROWS - 1), packed per theta bin as the uniform table of ggx.rs packs it.
fn table_texels(ior: f32) -> Result<Vec<[f32; 4]>, ReflectError> {
    let mut texels = Vec::with_capacity((ROUGHNESS_ROWS as usize) * GGX_THETA_BINS * 3);
    for j in 0..ROUGHNESS_ROWS {
        let roughness = f64::from(j) / f64::from(ROUGHNESS_ROWS - 1);
        let table = GgxTable::compute(roughness * roughness, f64::from(ior))?;
        texels.extend(crate::ggx::pack_rows(&table));
    }
    Ok(texels)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniforms_match_their_wgsl() {
        use crate::layout_check::assert_uniform_layout;
        assert_uniform_layout!(
            FloorMaterialUniforms,
            crate::shaders::GGX_FILTER,
            "FloorMaterialUniforms",
            [
                uv_from_world_u,
                uv_from_world_v,
                params,
                normal_uv_from_world_u,
                normal_uv_from_world_v,
                normal_params,
                coat
            ]
        );
    }

    #[test]
    fn the_table_holds_one_row_of_lobes_per_roughness() {
        let texels = table_texels(1.5).expect("table");
        let row = GGX_THETA_BINS * TEXELS_PER_BIN as usize;
        assert_eq!(texels.len(), row * ROUGHNESS_ROWS as usize);
        // Row 0 is the mirror: no spread. The spread grows with roughness up to alpha 0.25
        // (row 16, roughness 0.5); rougher lobes saturate, clipped by the horizon.
        let along_sigma = |j: usize| texels[j * row + 2][3];
        assert_eq!(along_sigma(0), 0.0);
        for j in 1..=16 {
            assert!(along_sigma(j) > along_sigma(j - 1), "row {j}");
        }
        // A middle row equals the uniform table of its alpha.
        let table = GgxTable::compute(0.25, 1.5).expect("table");
        assert_eq!(
            &texels[16 * row..17 * row],
            &crate::ggx::pack_rows(&table)[..]
        );
    }
}
