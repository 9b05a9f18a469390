//! The binary glTF container (GLB): a 12-byte header, a JSON chunk and an optional BIN chunk.
//! Parsed here with checked lengths rather than with the `gltf` crate's reader, whose length
//! arithmetic underflows on truncated headers.

/// `glTF` in little-endian ASCII.
const MAGIC: u32 = 0x4654_6C67;
/// Chunk type `JSON`.
const CHUNK_JSON: u32 = 0x4E4F_534A;
/// Chunk type `BIN\0`.
const CHUNK_BIN: u32 = 0x004E_4942;
const HEADER_BYTES: usize = 12;
const CHUNK_HEADER_BYTES: usize = 8;

/// The chunks of a GLB file.
#[derive(Debug)]
pub(super) struct Glb<'a> {
    /// The JSON chunk.
    pub json: &'a [u8],
    /// The BIN chunk, if any.
    pub bin: Option<&'a [u8]>,
    /// Harmless oddities (unknown chunks, trailing bytes).
    pub warnings: Vec<String>,
}

/// Whether `bytes` start like a GLB file (rather than JSON).
pub(super) fn is_glb(bytes: &[u8]) -> bool {
    bytes.starts_with(b"glTF")
}

fn read_u32(bytes: &[u8], at: usize) -> Option<u32> {
    let word = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([word[0], word[1], word[2], word[3]]))
}

/// Splits a GLB file into its chunks; the error says what is malformed.
pub(super) fn parse(bytes: &[u8]) -> Result<Glb<'_>, String> {
    let magic = read_u32(bytes, 0).ok_or("file is shorter than the 12-byte GLB header")?;
    if magic != MAGIC {
        return Err("does not start with the GLB magic `glTF`".into());
    }
    let version = read_u32(bytes, 4).ok_or("file is shorter than the 12-byte GLB header")?;
    if version != 2 {
        return Err(format!("GLB version {version} is not 2"));
    }
    let length = read_u32(bytes, 8).ok_or("file is shorter than the 12-byte GLB header")? as usize;
    if length < HEADER_BYTES {
        return Err(format!(
            "header length {length} is smaller than the header itself"
        ));
    }
    if length > bytes.len() {
        return Err(format!(
            "header says {length} bytes but the file has {}",
            bytes.len()
        ));
    }
    let mut warnings = Vec::new();
    if length < bytes.len() {
        warnings.push(format!(
            "{} bytes after the end of the GLB data are ignored",
            bytes.len() - length
        ));
    }
    let body = &bytes[..length];
    let mut at = HEADER_BYTES;
    let mut json = None;
    let mut bin = None;
    let mut index = 0usize;
    while at < body.len() {
        let chunk_length = read_u32(body, at)
            .ok_or_else(|| format!("chunk {index} header is cut off at byte {at}"))?
            as usize;
        let chunk_type = read_u32(body, at + 4)
            .ok_or_else(|| format!("chunk {index} header is cut off at byte {at}"))?;
        let start = at + CHUNK_HEADER_BYTES;
        let end = start
            .checked_add(chunk_length)
            .filter(|&end| end <= body.len())
            .ok_or_else(|| {
                format!(
                    "chunk {index} declares {chunk_length} bytes but only {} remain",
                    body.len().saturating_sub(start)
                )
            })?;
        let data = &body[start..end];
        match chunk_type {
            CHUNK_JSON if index == 0 => json = Some(data),
            CHUNK_JSON => return Err(format!("chunk {index} is a second JSON chunk")),
            _ if index == 0 => return Err("the first chunk is not the JSON chunk".into()),
            CHUNK_BIN if index == 1 => bin = Some(data),
            CHUNK_BIN => {
                return Err(format!(
                    "chunk {index} is a BIN chunk; only the second chunk may be BIN"
                ))
            }
            other => warnings.push(format!(
                "unknown GLB chunk type 0x{other:08x} (chunk {index}) ignored"
            )),
        }
        // Chunks are 4-byte aligned; a final unpadded chunk simply ends the file.
        at = end.next_multiple_of(4);
        index += 1;
    }
    let json = json.ok_or("there is no JSON chunk")?;
    if json.is_empty() {
        return Err("the JSON chunk is empty".into());
    }
    Ok(Glb {
        json,
        bin,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn glb(chunks: &[(u32, &[u8])]) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(&MAGIC.to_le_bytes());
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&0u32.to_le_bytes());
        for (kind, data) in chunks {
            let padded = data.len().next_multiple_of(4);
            out.extend_from_slice(&(padded as u32).to_le_bytes());
            out.extend_from_slice(&kind.to_le_bytes());
            out.extend_from_slice(data);
            out.resize(out.len() + padded - data.len(), b' ');
        }
        let length = out.len() as u32;
        out[8..12].copy_from_slice(&length.to_le_bytes());
        out
    }

    #[test]
    fn json_and_bin_chunks_are_split() {
        let bytes = glb(&[(CHUNK_JSON, b"{}"), (CHUNK_BIN, &[1, 2, 3, 4])]);
        let parsed = parse(&bytes).unwrap();
        assert_eq!(parsed.json, b"{}  ");
        assert_eq!(parsed.bin, Some(&[1u8, 2, 3, 4][..]));
        assert!(parsed.warnings.is_empty());
    }

    #[test]
    fn malformed_containers_are_errors_not_panics() {
        let good = glb(&[(CHUNK_JSON, b"{}"), (CHUNK_BIN, &[0; 8])]);
        for cut in 0..good.len() {
            // Every truncation is an error (the header length no longer matches).
            assert!(parse(&good[..cut]).is_err(), "cut at {cut}");
        }
        let mut zero_length = good.clone();
        zero_length[8..12].copy_from_slice(&0u32.to_le_bytes());
        assert!(parse(&zero_length)
            .unwrap_err()
            .contains("smaller than the header"));
        let mut huge_chunk = good.clone();
        huge_chunk[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(parse(&huge_chunk).unwrap_err().contains("declares"));
        assert!(parse(&glb(&[(CHUNK_BIN, &[0; 4])])).is_err());
        assert!(parse(&glb(&[(CHUNK_JSON, b"{}"), (CHUNK_JSON, b"{}")])).is_err());
        assert!(parse(&glb(&[(CHUNK_JSON, b"")])).is_err());
    }
}
