//! Vertices and triangle meshes.

use glam::Vec3;

/// GPU-ready vertex; keep in sync with the renderer's scene.wgsl (location 0 position, 1 normal,
/// 2 uv, 3 colour).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    /// World-space position in metres.
    pub position: [f32; 3],
    /// World-space unit normal, pointing out of the front (counter-clockwise) face.
    pub normal: [f32; 3],
    /// Texture coordinate; the built-in scenes use roughly one unit per texture repeat, with the
    /// repeat sized in metres so texel density is uniform across surfaces.
    pub uv: [f32; 2],
    /// Linear RGBA multiplier of the base colour (glTF `COLOR_0`), 0..=65535 for 0..=1; white
    /// where a mesh has no vertex colours. 16 bits, not 8: linear dark tones band at 8 bits,
    /// and f32 would grow every vertex by half for what is usually white.
    pub color: [u16; 4],
}

// The renderer's vertex buffer layout hard-codes a 40-byte stride.
const _: () = assert!(std::mem::size_of::<Vertex>() == 40);

impl Vertex {
    /// [`Vertex::color`] of a vertex without colour: opaque white.
    pub const WHITE: [u16; 4] = [u16::MAX; 4];

    /// Builds a vertex from glam types.
    pub fn new(position: Vec3, normal: Vec3, uv: [f32; 2]) -> Self {
        Self {
            position: position.to_array(),
            normal: normal.to_array(),
            uv,
            color: Self::WHITE,
        }
    }

    /// The vertex colour as linear RGBA in [0, 1].
    pub fn color_linear(&self) -> [f32; 4] {
        self.color.map(|c| f32::from(c) / f32::from(u16::MAX))
    }

    /// Encodes linear RGBA in [0, 1] (clamped; NaN reads as 1) for [`Vertex::color`].
    pub fn encode_color(rgba: [f32; 4]) -> [u16; 4] {
        rgba.map(|c| {
            let c = if c.is_nan() { 1.0 } else { c.clamp(0.0, 1.0) };
            (c * f32::from(u16::MAX)).round() as u16
        })
    }

    /// The position as a [`Vec3`].
    pub fn position(&self) -> Vec3 {
        Vec3::from_array(self.position)
    }

    /// The normal as a [`Vec3`].
    pub fn normal(&self) -> Vec3 {
        Vec3::from_array(self.normal)
    }
}

/// An indexed triangle list in world space with one material; CCW front faces (right-handed, y up).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Mesh {
    /// Human-readable name, for debugging, statistics and error messages.
    pub name: String,
    /// The vertices, in world space.
    pub vertices: Vec<Vertex>,
    /// Three indices per triangle into [`Mesh::vertices`].
    pub indices: Vec<u32>,
    /// Index into [`crate::Scene::materials`].
    pub material: usize,
    /// Where each of the mesh's objects begins, as an offset into [`Mesh::indices`]
    /// (ascending multiples of 3, the first 0): the meaningful pieces (one column, one bay of
    /// vault) that a renderer culls one by one. Empty: the whole mesh is one object. Set with
    /// [`Mesh::begin_object`]; read with [`Mesh::objects`].
    pub object_starts: Vec<u32>,
}

impl Mesh {
    /// An empty mesh with the given name and material.
    pub fn new(name: impl Into<String>, material: usize) -> Self {
        Self {
            name: name.into(),
            material,
            ..Self::default()
        }
    }

    /// Number of triangles (index count / 3).
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Appends another mesh's geometry (its material is ignored), so many parts with one material
    /// become one draw call; its objects stay objects of their own.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.vertices.len() as u32;
        let offset = self.indices.len() as u32;
        for range in other.objects() {
            self.push_object_start(offset + range.start as u32);
        }
        self.vertices.extend_from_slice(&other.vertices);
        self.indices.extend(other.indices.iter().map(|&i| i + base));
    }

    /// Starts a new object at the next triangle: what was added before belongs to the previous
    /// object (see [`Mesh::object_starts`]).
    pub fn begin_object(&mut self) {
        self.push_object_start(self.indices.len() as u32);
    }

    fn push_object_start(&mut self, start: u32) {
        if self.object_starts.is_empty() && start > 0 {
            self.object_starts.push(0);
        }
        if self.object_starts.last() != Some(&start) {
            self.object_starts.push(start);
        }
    }

    /// The mesh's objects as ranges of [`Mesh::indices`], in order, none empty: one range over
    /// everything when the mesh has no [`Mesh::object_starts`]. Starts that are out of order or
    /// out of range (a hand-built mesh) are ignored, so the ranges always tile the indices.
    pub fn objects(&self) -> Vec<std::ops::Range<usize>> {
        let len = self.indices.len();
        let mut starts: Vec<usize> = vec![0];
        for &start in &self.object_starts {
            let start = (start as usize).min(len) / 3 * 3;
            if start > *starts.last().unwrap_or(&0) {
                starts.push(start);
            }
        }
        starts.push(len);
        starts
            .windows(2)
            .filter(|w| w[1] > w[0])
            .map(|w| w[0]..w[1])
            .collect()
    }

    /// Adds a vertex and returns its index.
    pub fn push_vertex(&mut self, position: Vec3, normal: Vec3, uv: [f32; 2]) -> u32 {
        self.vertices.push(Vertex::new(position, normal, uv));
        (self.vertices.len() - 1) as u32
    }

    /// Adds a triangle from three vertex indices, in the given (counter-clockwise) order.
    pub fn push_triangle(&mut self, a: u32, b: u32, c: u32) {
        self.indices.extend_from_slice(&[a, b, c]);
    }

    /// Adds a triangle whose winding is chosen so that its front face looks along `facing`; for
    /// builders whose vertex order is data-driven (strips along arbitrary curves).
    pub fn push_triangle_facing(&mut self, a: u32, b: u32, c: u32, facing: Vec3) {
        let [pa, pb, pc] = [a, b, c].map(|i| self.vertices[i as usize].position());
        if (pb - pa).cross(pc - pa).dot(facing) >= 0.0 {
            self.push_triangle(a, b, c);
        } else {
            self.push_triangle(a, c, b);
        }
    }

    /// Adds a regular (nu x nv)-quad grid of (nu + 1) x (nv + 1) vertices. `point(i, j)` with
    /// i in 0..=nu and j in 0..=nv returns position, unit normal and uv. The front face is the
    /// side `dP/di x dP/dj` points to, so the caller orients the parameters to match its normals.
    pub fn push_grid(
        &mut self,
        nu: u32,
        nv: u32,
        mut point: impl FnMut(u32, u32) -> (Vec3, Vec3, [f32; 2]),
    ) {
        let base = self.vertices.len() as u32;
        for j in 0..=nv {
            for i in 0..=nu {
                let (position, normal, uv) = point(i, j);
                self.push_vertex(position, normal, uv);
            }
        }
        let row = nu + 1;
        for j in 0..nv {
            for i in 0..nu {
                let p00 = base + j * row + i;
                let p10 = p00 + 1;
                let p01 = p00 + row;
                let p11 = p01 + 1;
                self.push_triangle(p00, p10, p11);
                self.push_triangle(p00, p11, p01);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn triangle(mesh: &mut Mesh) {
        let a = mesh.push_vertex(Vec3::ZERO, Vec3::Y, [0.0; 2]);
        mesh.push_triangle(a, a, a);
    }

    #[test]
    fn a_mesh_without_objects_is_one_object() {
        let mut mesh = Mesh::new("m", 0);
        assert!(mesh.objects().is_empty(), "no triangles, no object");
        triangle(&mut mesh);
        triangle(&mut mesh);
        assert_eq!(mesh.objects(), vec![0..6]);
    }

    #[test]
    fn objects_tile_the_indices() {
        let mut mesh = Mesh::new("m", 0);
        triangle(&mut mesh);
        mesh.begin_object();
        mesh.begin_object(); // an empty object is no object
        triangle(&mut mesh);
        triangle(&mut mesh);
        mesh.begin_object();
        triangle(&mut mesh);
        assert_eq!(mesh.objects(), vec![0..3, 3..9, 9..12]);
        let mut whole = Mesh::new("whole", 0);
        triangle(&mut whole);
        whole.append(&mesh);
        assert_eq!(whole.objects(), vec![0..3, 3..6, 6..12, 12..15]);
    }

    #[test]
    fn bad_object_starts_are_ignored() {
        let mut mesh = Mesh::new("m", 0);
        triangle(&mut mesh);
        triangle(&mut mesh);
        mesh.object_starts = vec![3, 1, 99];
        assert_eq!(mesh.objects(), vec![0..3, 3..6]);
    }
}
