//! Mitsuba's `.serialized` meshes, format versions 3 and 4 (Mitsuba 0.4 to 3.x; the layout is
//! documented with Mitsuba 3's `serialized` plugin).
//!
//! A file is a sequence of meshes, each `u16 0x041C`, `u16 version`, then a zlib stream:
//! `u32 flags` (0x1 normals, 0x2 uvs, 0x8 colours, 0x10 face normals, 0x1000 single,
//! 0x2000 double precision), in version 4 a NUL-terminated name, `u64` vertex and triangle
//! counts, positions, normals, uvs and colours (3, 3, 2, 3 floats per vertex, those present),
//! and triangles as three `u32` indices (`u64` past 2³² vertices). The file ends with the
//! byte offset of each mesh (`u64` in version 4, `u32` in 3) and the mesh count (`u32`).
//! Everything is little-endian.
use crate::scene::{gunzip_limit, SceneError, TriangleMesh};
use glam::{Vec2, Vec3};
use std::io::Read;
use std::path::Path;

/// The first two bytes of every mesh.
pub const MAGIC: u16 = 0x041C;

/// Flag bits of a mesh's header.
pub mod flags {
    pub const NORMALS: u32 = 0x0001;
    pub const UVS: u32 = 0x0002;
    pub const COLOURS: u32 = 0x0008;
    pub const FACE_NORMALS: u32 = 0x0010;
    pub const SINGLE: u32 = 0x1000;
    pub const DOUBLE: u32 = 0x2000;
}

/// One mesh of a `.serialized` file.
#[derive(Clone, Debug, PartialEq)]
pub struct SerializedMesh {
    pub mesh: TriangleMesh,
    pub name: String,
    /// The file asks for face normals (flag 0x10).
    pub face_normals: bool,
}

/// Reads mesh `index` of the file `path`.
pub fn load(path: &Path, index: u32) -> Result<SerializedMesh, SceneError> {
    crate::scene::check_regular(path)?;
    let bytes = std::fs::read(path).map_err(|e| SceneError::io(path, e))?;
    parse(&bytes, index).map_err(|message| SceneError::Mesh { path: path.display().to_string(), message })
}

fn u16_at(b: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(b.get(at..at + 2)?.try_into().ok()?))
}
fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}
fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(b.get(at..at + 8)?.try_into().ok()?))
}

/// Where mesh `index` starts, from the end-of-file dictionary (mesh 0 starts at 0).
fn offset_of(bytes: &[u8], version: u16, index: u32) -> Result<usize, String> {
    if index == 0 {
        return Ok(0);
    }
    let count = bytes.len().checked_sub(4).and_then(|at| u32_at(bytes, at)).ok_or("no end-of-file dictionary")?;
    if index >= count {
        return Err(format!("shape_index {index} is out of range: the file has {count} meshes"));
    }
    let entry = if version == 4 { 8 } else { 4 };
    let at = (count - index) as usize * entry + 4;
    let at = bytes.len().checked_sub(at).ok_or("the end-of-file dictionary is cut short")?;
    let offset = if version == 4 { u64_at(bytes, at) } else { u32_at(bytes, at).map(u64::from) };
    offset
        .and_then(|o| usize::try_from(o).ok())
        .filter(|&o| o < bytes.len())
        .ok_or_else(|| format!("mesh {index}'s offset lies outside the file"))
}

/// Parses mesh `index` of a `.serialized` file's bytes.
pub fn parse(bytes: &[u8], index: u32) -> Result<SerializedMesh, String> {
    let (Some(magic), Some(version)) = (u16_at(bytes, 0), u16_at(bytes, 2)) else {
        return Err("not a Mitsuba serialized mesh (shorter than its header)".into());
    };
    if magic != MAGIC {
        return Err(format!("not a Mitsuba serialized mesh (the file starts with 0x{magic:04X}, not 0x041C)"));
    }
    if version != 3 && version != 4 {
        return Err(format!("serialized format version {version} is not supported (3 and 4 are)"));
    }
    let start = offset_of(bytes, version, index)?;
    if u16_at(bytes, start) != Some(MAGIC) || u16_at(bytes, start + 2) != Some(version) {
        return Err(format!("mesh {index} does not start with the serialized header"));
    }
    let limit = gunzip_limit(bytes.len());
    let mut data = Vec::new();
    flate2::read::ZlibDecoder::new(&bytes[start + 4..])
        .take(limit + 1)
        .read_to_end(&mut data)
        .map_err(|e| format!("mesh {index}: not a valid zlib stream ({e})"))?;
    if data.len() as u64 > limit {
        return Err(format!("mesh {index} decompresses to more than {limit} bytes; refusing it"));
    }
    let mut r = Reader { data: &data, at: 0 };
    let flag = r.u32()?;
    let mut name = String::new();
    if version == 4 {
        let end = data[r.at..].iter().position(|&b| b == 0).ok_or("the mesh name has no end")?;
        name = String::from_utf8_lossy(&data[r.at..r.at + end]).into_owned();
        r.at += end + 1;
    }
    let (nv, nf) = (r.u64()?, r.u64()?);
    let float = if flag & flags::DOUBLE != 0 { 8u64 } else { 4 };
    let index_bytes = if nv > u32::MAX as u64 { 8u64 } else { 4 };
    let lanes = 3 + [flags::NORMALS, flags::UVS, flags::COLOURS]
        .iter()
        .zip([3u64, 2, 3])
        .filter(|(f, _)| flag & **f != 0)
        .map(|(_, n)| n)
        .sum::<u64>();
    let need = nv
        .checked_mul(lanes * float)
        .and_then(|v| nf.checked_mul(3 * index_bytes).and_then(|f| v.checked_add(f)))
        .ok_or("vertex and triangle counts overflow")?;
    if need > (data.len() - r.at) as u64 {
        return Err(format!("{nv} vertices and {nf} triangles need {need} bytes; the mesh has {}", data.len() - r.at));
    }
    let (nv, nf) = (nv as usize, nf as usize);
    let mut vectors = |n: usize, dims: usize| -> Result<Vec<[f32; 3]>, String> {
        (0..n)
            .map(|_| {
                let mut v = [0.0f32; 3];
                for c in v.iter_mut().take(dims) {
                    *c = if float == 8 { r.f64()? as f32 } else { r.f32()? };
                }
                Ok(v)
            })
            .collect()
    };
    let positions: Vec<Vec3> = vectors(nv, 3)?.into_iter().map(Vec3::from).collect();
    if positions.iter().any(|p| !p.is_finite()) {
        return Err("a vertex position is not finite".into());
    }
    let normals =
        if flag & flags::NORMALS != 0 { Some(vectors(nv, 3)?.into_iter().map(Vec3::from).collect()) } else { None };
    let uvs = if flag & flags::UVS != 0 {
        Some(vectors(nv, 2)?.into_iter().map(|v| Vec2::new(v[0], v[1])).collect())
    } else {
        None
    };
    if flag & flags::COLOURS != 0 {
        vectors(nv, 3)?;
    }
    let mut indices = Vec::with_capacity(nf);
    for _ in 0..nf {
        let mut t = [0u32; 3];
        for i in t.iter_mut() {
            let v = if index_bytes == 8 { r.u64()? } else { r.u32()? as u64 };
            if v >= nv as u64 {
                return Err(format!("vertex index {v} out of range (0..{nv})"));
            }
            *i = v as u32;
        }
        indices.push(t);
    }
    let mesh = TriangleMesh { positions, indices, normals, uvs, flip_orientation: false };
    Ok(SerializedMesh { mesh, name, face_normals: flag & flags::FACE_NORMALS != 0 })
}

/// Little-endian reads from decompressed data (its length is checked before).
struct Reader<'a> {
    data: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let b = self.data.get(self.at..self.at + N).ok_or("the mesh data is cut short")?;
        self.at += N;
        Ok(b.try_into().unwrap_or([0; N]))
    }
    fn u32(&mut self) -> Result<u32, String> {
        self.take::<4>().map(u32::from_le_bytes)
    }
    fn u64(&mut self) -> Result<u64, String> {
        self.take::<8>().map(u64::from_le_bytes)
    }
    fn f32(&mut self) -> Result<f32, String> {
        self.take::<4>().map(f32::from_le_bytes)
    }
    fn f64(&mut self) -> Result<f64, String> {
        self.take::<8>().map(f64::from_le_bytes)
    }
}
