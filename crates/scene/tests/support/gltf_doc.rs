//! A small glTF writer for tests: accessors over one binary buffer, and the document's JSON
//! built with `serde_json` from the parts a test gives. Shared by the importer's feature tests
//! and the command line's render tests (`#[path]`-included there).

#![allow(dead_code)]

use serde_json::{json, Value};
use std::path::Path;

/// A glTF document under construction.
#[derive(Default)]
pub struct Doc {
    /// The binary buffer.
    pub bin: Vec<u8>,
    pub views: Vec<Value>,
    pub accessors: Vec<Value>,
    pub meshes: Vec<Value>,
    pub materials: Vec<Value>,
    pub textures: Vec<Value>,
    pub images: Vec<Value>,
    pub samplers: Vec<Value>,
    pub nodes: Vec<Value>,
    pub cameras: Vec<Value>,
    pub extensions_used: Vec<String>,
    pub extensions_required: Vec<String>,
}

impl Doc {
    /// Appends `bytes` as a buffer view (4-byte aligned) and an accessor over it.
    fn accessor(
        &mut self,
        bytes: &[u8],
        component_type: u32,
        ty: &str,
        count: usize,
        normalized: bool,
        extra: Value,
    ) -> usize {
        self.bin.resize(self.bin.len().next_multiple_of(4), 0);
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.views.push(json!({
            "buffer": 0, "byteOffset": offset, "byteLength": bytes.len()
        }));
        let mut accessor = json!({
            "bufferView": self.views.len() - 1,
            "componentType": component_type,
            "count": count,
            "type": ty,
        });
        if normalized {
            accessor["normalized"] = json!(true);
        }
        if let (Value::Object(a), Value::Object(e)) = (&mut accessor, extra) {
            a.extend(e);
        }
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    /// VEC3 float positions (with the min/max glTF requires).
    pub fn positions(&mut self, points: &[[f32; 3]]) -> usize {
        let mut min = [f32::INFINITY; 3];
        let mut max = [f32::NEG_INFINITY; 3];
        for p in points {
            for k in 0..3 {
                min[k] = min[k].min(p[k]);
                max[k] = max[k].max(p[k]);
            }
        }
        let bytes: Vec<u8> = points
            .iter()
            .flatten()
            .flat_map(|f| f.to_le_bytes())
            .collect();
        self.accessor(
            &bytes,
            5126,
            "VEC3",
            points.len(),
            false,
            json!({"min": min, "max": max}),
        )
    }

    /// Float accessor of `ty` (`VEC2`, `VEC3`, `VEC4`) with `n` components per element.
    pub fn floats(&mut self, values: &[f32], ty: &str, n: usize) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|f| f.to_le_bytes()).collect();
        self.accessor(&bytes, 5126, ty, values.len() / n, false, json!({}))
    }

    /// Normalized unsigned byte accessor.
    pub fn unorm8(&mut self, values: &[u8], ty: &str, n: usize) -> usize {
        self.accessor(values, 5121, ty, values.len() / n, true, json!({}))
    }

    /// Normalized unsigned short accessor.
    pub fn unorm16(&mut self, values: &[u16], ty: &str, n: usize) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.accessor(&bytes, 5123, ty, values.len() / n, true, json!({}))
    }

    /// u16 triangle indices.
    pub fn indices(&mut self, indices: &[u16]) -> usize {
        let bytes: Vec<u8> = indices.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.accessor(&bytes, 5123, "SCALAR", indices.len(), false, json!({}))
    }

    /// A quad (two triangles) with corners `corners` (counter-clockwise seen from its front),
    /// uvs per corner, as one primitive with `material`; `extra` attributes are merged in.
    pub fn quad(
        &mut self,
        corners: [[f32; 3]; 4],
        uvs: [[f32; 2]; 4],
        material: Option<usize>,
        extra_attributes: Value,
    ) -> usize {
        let position = self.positions(&corners);
        let uv: Vec<f32> = uvs.iter().flatten().copied().collect();
        let uv = self.floats(&uv, "VEC2", 2);
        let indices = self.indices(&[0, 1, 2, 0, 2, 3]);
        let mut attributes = json!({"POSITION": position, "TEXCOORD_0": uv});
        if let (Value::Object(a), Value::Object(e)) = (&mut attributes, extra_attributes) {
            a.extend(e);
        }
        let mut primitive = json!({"attributes": attributes, "indices": indices});
        if let Some(m) = material {
            primitive["material"] = json!(m);
        }
        self.meshes.push(json!({"primitives": [primitive]}));
        let mesh = self.meshes.len() - 1;
        self.nodes.push(json!({"mesh": mesh}));
        self.nodes.len() - 1
    }

    /// A material; returns its index.
    pub fn material(&mut self, material: Value) -> usize {
        self.materials.push(material);
        self.materials.len() - 1
    }

    /// An image from `uri`, a texture over it with an optional sampler; returns the texture.
    pub fn texture(&mut self, uri: &str, sampler: Option<Value>) -> usize {
        self.images.push(json!({"uri": uri}));
        let mut texture = json!({"source": self.images.len() - 1});
        if let Some(sampler) = sampler {
            self.samplers.push(sampler);
            texture["sampler"] = json!(self.samplers.len() - 1);
        }
        self.textures.push(texture);
        self.textures.len() - 1
    }

    /// The document, its buffer at `bin_uri`.
    pub fn json(&self, bin_uri: &str) -> String {
        let mut root = json!({
            "asset": {"version": "2.0"},
            "scene": 0,
            "scenes": [{"nodes": (0..self.nodes.len()).collect::<Vec<_>>()}],
            "nodes": self.nodes,
            "meshes": self.meshes,
            "accessors": self.accessors,
            "bufferViews": self.views,
            "buffers": [{"byteLength": self.bin.len(), "uri": bin_uri}],
        });
        for (key, list) in [
            ("materials", &self.materials),
            ("textures", &self.textures),
            ("images", &self.images),
            ("samplers", &self.samplers),
            ("cameras", &self.cameras),
        ] {
            if !list.is_empty() {
                root[key] = json!(list);
            }
        }
        if !self.extensions_used.is_empty() {
            root["extensionsUsed"] = json!(self.extensions_used);
        }
        if !self.extensions_required.is_empty() {
            root["extensionsRequired"] = json!(self.extensions_required);
        }
        serde_json::to_string_pretty(&root).unwrap()
    }

    /// Writes `dir/NAME.gltf` and `dir/NAME.bin`; returns the glTF path.
    pub fn write(&self, dir: &Path, name: &str) -> std::path::PathBuf {
        std::fs::write(dir.join(format!("{name}.bin")), &self.bin).unwrap();
        let path = dir.join(format!("{name}.gltf"));
        std::fs::write(&path, self.json(&format!("{name}.bin"))).unwrap();
        path
    }
}

/// Writes an RGBA8 PNG of `width x height` texels (row-major) to `path`.
pub fn write_png(path: &Path, width: u32, height: u32, rgba: &[[u8; 4]]) {
    let bytes: Vec<u8> = rgba.iter().flatten().copied().collect();
    image::RgbaImage::from_raw(width, height, bytes)
        .unwrap()
        .save_with_format(path, image::ImageFormat::Png)
        .unwrap();
}
