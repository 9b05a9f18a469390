//! Writes a large binary glTF for scale tests: a square field of distinct UV spheres (one mesh
//! and node each, indexed u32 triangles with normals and texture coordinates) resting on y = 0.

use std::io::Write;

/// Triangles of one sphere with `segments` around and `rings` from pole to pole.
pub fn sphere_triangles(segments: u32, rings: u32) -> u64 {
    2 * u64::from(segments) * u64::from(rings)
}

/// Writes `count` spheres of `segments` x `rings` quads to `path`; returns the triangle count.
pub fn write_sphere_field(
    path: &std::path::Path,
    count: u32,
    segments: u32,
    rings: u32,
) -> std::io::Result<u64> {
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut meshes = Vec::new();
    let mut nodes = Vec::new();
    let side = (f64::from(count).sqrt().ceil() as u32).max(1);
    let mut push_view = |bin: &mut Vec<u8>, bytes: &[u8]| {
        let offset = bin.len();
        bin.extend_from_slice(bytes);
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        views.push(format!(
            r#"{{"buffer":0,"byteOffset":{offset},"byteLength":{}}}"#,
            bytes.len()
        ));
        views.len() - 1
    };
    for i in 0..count {
        let (mut positions, mut normals, mut uvs, mut indices) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for r in 0..=rings {
            let theta = std::f32::consts::PI * r as f32 / rings as f32;
            for s in 0..=segments {
                let phi = std::f32::consts::TAU * s as f32 / segments as f32;
                let n = [
                    theta.sin() * phi.cos(),
                    theta.cos(),
                    -theta.sin() * phi.sin(),
                ];
                positions.extend(n.map(|c| 0.45 * c));
                normals.extend(n);
                uvs.extend([s as f32 / segments as f32, r as f32 / rings as f32]);
            }
        }
        let row = segments + 1;
        for r in 0..rings {
            for s in 0..segments {
                let a = r * row + s;
                let (b, c, d) = (a + 1, a + row, a + row + 1);
                indices.extend([a, c, b, b, c, d]);
            }
        }
        let vertex_count = positions.len() / 3;
        let base = accessors.len();
        let p = push_view(&mut bin, bytemuck_f32(&positions));
        let n = push_view(&mut bin, bytemuck_f32(&normals));
        let t = push_view(&mut bin, bytemuck_f32(&uvs));
        let x = push_view(
            &mut bin,
            &indices
                .iter()
                .flat_map(|i| i.to_le_bytes())
                .collect::<Vec<_>>(),
        );
        accessors.push(format!(r#"{{"bufferView":{p},"componentType":5126,"count":{vertex_count},"type":"VEC3","min":[-0.45,-0.45,-0.45],"max":[0.45,0.45,0.45]}}"#));
        accessors.push(format!(
            r#"{{"bufferView":{n},"componentType":5126,"count":{vertex_count},"type":"VEC3"}}"#
        ));
        accessors.push(format!(
            r#"{{"bufferView":{t},"componentType":5126,"count":{vertex_count},"type":"VEC2"}}"#
        ));
        accessors.push(format!(
            r#"{{"bufferView":{x},"componentType":5125,"count":{},"type":"SCALAR"}}"#,
            indices.len()
        ));
        meshes.push(format!(
            r#"{{"primitives":[{{"attributes":{{"POSITION":{},"NORMAL":{},"TEXCOORD_0":{}}},"indices":{},"material":0}}]}}"#,
            base,
            base + 1,
            base + 2,
            base + 3
        ));
        let (gx, gz) = (i % side, i / side);
        nodes.push(format!(
            r#"{{"mesh":{i},"translation":[{},0.45,{}]}}"#,
            gx as f32 - side as f32 / 2.0,
            gz as f32 - side as f32 / 2.0
        ));
    }
    let node_list: Vec<String> = (0..count).map(|i| i.to_string()).collect();
    let json = format!(
        r#"{{"asset":{{"version":"2.0","generator":"glossy sphere_field"}},"scene":0,"scenes":[{{"nodes":[{}]}}],"nodes":[{}],"meshes":[{}],"materials":[{{"pbrMetallicRoughness":{{"baseColorFactor":[0.8,0.3,0.2,1]}}}}],"accessors":[{}],"bufferViews":[{}],"buffers":[{{"byteLength":{}}}]}}"#,
        node_list.join(","),
        nodes.join(","),
        meshes.join(","),
        accessors.join(","),
        views.join(","),
        bin.len()
    );
    let mut json = json.into_bytes();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut file = std::io::BufWriter::new(std::fs::File::create(path)?);
    file.write_all(b"glTF")?;
    file.write_all(&2u32.to_le_bytes())?;
    file.write_all(&(total as u32).to_le_bytes())?;
    file.write_all(&(json.len() as u32).to_le_bytes())?;
    file.write_all(b"JSON")?;
    file.write_all(&json)?;
    file.write_all(&(bin.len() as u32).to_le_bytes())?;
    file.write_all(b"BIN\0")?;
    file.write_all(&bin)?;
    file.flush()?;
    Ok(u64::from(count) * sphere_triangles(segments, rings))
}

fn bytemuck_f32(values: &[f32]) -> &[u8] {
    bytemuck::cast_slice(values)
}
