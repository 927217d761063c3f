//! Accessors read with every bound checked before a byte is touched: the buffer view inside
//! its buffer, each element inside its view (with the view's stride), sparse indices and values
//! inside theirs and sparse indices below the accessor's count (glTF 2.0 spec §3.6.2
//! "Accessors", §3.6.2.3 "Sparse Accessors"). The gltf crate's own readers index slices
//! directly and can panic on such files; nothing here can.
use super::container::ViewSlice;
use super::{GltfError, Place};
use gltf::json;
use json::accessor::ComponentType;
use std::collections::HashMap;
use std::path::Path;

/// Where one accessor's elements lie in a buffer: element `i` starts at `offset + i * stride`
/// of `bytes`.
#[derive(Clone, Copy)]
struct Strided<'a> {
    bytes: &'a [u8],
    offset: usize,
    stride: usize,
}

/// The elements of one accessor, read on demand (nothing is copied until asked).
pub(super) struct Elements<'a> {
    pub count: usize,
    component: ComponentType,
    normalized: bool,
    /// The dense data; `None` = all zeros (a sparse accessor without a buffer view).
    base: Option<Strided<'a>>,
    /// Sparse substitutions: element index → index into `values`.
    sparse: HashMap<usize, usize>,
    values: Option<Strided<'a>>,
}

fn component_size(c: ComponentType) -> usize {
    match c {
        ComponentType::I8 | ComponentType::U8 => 1,
        ComponentType::I16 | ComponentType::U16 => 2,
        ComponentType::U32 | ComponentType::F32 => 4,
    }
}

impl Elements<'_> {
    /// Component `c` of element `i` as stored (an integer converted exactly, or the float).
    fn raw(&self, i: usize, c: usize) -> f64 {
        let (view, i) = match self.sparse.get(&i) {
            Some(&k) => (self.values, k),
            None => (self.base, i),
        };
        let Some(v) = view else { return 0.0 };
        let size = component_size(self.component);
        let at = v.offset + i * v.stride + c * size;
        let b = &v.bytes[at..at + size];
        match self.component {
            ComponentType::I8 => b[0] as i8 as f64,
            ComponentType::U8 => b[0] as f64,
            ComponentType::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
            ComponentType::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
            ComponentType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            ComponentType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        }
    }

    /// Component `c` of element `i` as a float: normalized integers mapped to [0, 1] or
    /// [−1, 1] as the glTF 2.0 spec §3.11 ("Animations", the normalization table) says.
    pub fn float(&self, i: usize, c: usize) -> f32 {
        let x = self.raw(i, c);
        if !self.normalized {
            return x as f32;
        }
        (match self.component {
            ComponentType::I8 => (x / 127.0).max(-1.0),
            ComponentType::U8 => x / 255.0,
            ComponentType::I16 => (x / 32767.0).max(-1.0),
            ComponentType::U16 => x / 65535.0,
            ComponentType::U32 => x / 4294967295.0,
            ComponentType::F32 => x,
        }) as f32
    }

    /// Element `i` of a scalar unsigned-integer accessor (indices).
    pub fn uint(&self, i: usize) -> u32 {
        self.raw(i, 0) as u32
    }

    /// The dense data when it is plain `f32`s with no sparse substitutions (read in bulk).
    fn dense_f32(&self) -> Option<Strided<'_>> {
        match self.base {
            Some(b) if self.sparse.is_empty() && !self.normalized && self.component == ComponentType::F32 => Some(b),
            _ => None,
        }
    }

    /// The first `N` components (as [`Elements::float`] reads them) of elements `which`, in that
    /// order, or of every element when `which` is `None`, each passed through `make`. Plain
    /// `f32` data is read in bulk: the bounds were checked when the accessor was placed, so
    /// every element's bytes are there (`N` must not exceed the accessor's components).
    pub fn floats<const N: usize, T>(&self, which: Option<&[u32]>, make: impl Fn([f32; N]) -> T) -> Vec<T> {
        let Some(b) = self.dense_f32() else {
            let read = |i: usize| make(std::array::from_fn(|c| self.float(i, c)));
            return match which {
                Some(w) => w.iter().map(|&i| read(i as usize)).collect(),
                None => (0..self.count).map(read).collect(),
            };
        };
        let decode = |e: &[u8]| -> [f32; N] {
            std::array::from_fn(|c| f32::from_le_bytes([e[4 * c], e[4 * c + 1], e[4 * c + 2], e[4 * c + 3]]))
        };
        match which {
            Some(w) => w
                .iter()
                .map(|&i| {
                    let at = b.offset + i as usize * b.stride;
                    make(decode(&b.bytes[at..at + 4 * N]))
                })
                .collect(),
            None if b.stride == 4 * N => {
                b.bytes[b.offset..b.offset + self.count * 4 * N].chunks_exact(4 * N).map(|e| make(decode(e))).collect()
            }
            None => b.bytes[b.offset..].chunks(b.stride).take(self.count).map(|e| make(decode(e))).collect(),
        }
    }

    /// The elements of a scalar unsigned-integer accessor (indices) in groups of `K` (a last
    /// group that is not full is left out), read in bulk when dense.
    pub fn uint_groups<const K: usize>(&self) -> Vec<[u32; K]> {
        let size = component_size(self.component);
        let groups = self.count / K;
        let dense = match self.base {
            Some(b) if self.sparse.is_empty() && b.stride == size => {
                Some(&b.bytes[b.offset..b.offset + groups * K * size])
            }
            _ => None,
        };
        match (dense, self.component) {
            (Some(bytes), ComponentType::U8) => {
                bytes.chunks_exact(K).map(|g| std::array::from_fn(|k| g[k] as u32)).collect()
            }
            (Some(bytes), ComponentType::U16) => bytes
                .chunks_exact(2 * K)
                .map(|g| std::array::from_fn(|k| u16::from_le_bytes([g[2 * k], g[2 * k + 1]]) as u32))
                .collect(),
            (Some(bytes), ComponentType::U32) => bytes
                .chunks_exact(4 * K)
                .map(|g| {
                    std::array::from_fn(|k| u32::from_le_bytes([g[4 * k], g[4 * k + 1], g[4 * k + 2], g[4 * k + 3]]))
                })
                .collect(),
            _ => (0..groups).map(|g| std::array::from_fn(|k| self.uint(g * K + k))).collect(),
        }
    }

    /// Whether the accessor holds unsigned integers that are not normalized (what indices must be).
    pub fn is_unsigned_int(&self) -> bool {
        !self.normalized && matches!(self.component, ComponentType::U8 | ComponentType::U16 | ComponentType::U32)
    }

    /// Whether the components are floats, or normalized integers.
    pub fn is_float_like(&self) -> bool {
        self.normalized || self.component == ComponentType::F32
    }
}

/// Reads accessors of one document against its loaded buffers.
pub(super) struct Accessors<'a> {
    pub root: &'a json::Root,
    pub buffers: &'a [super::container::Buffer<'a>],
    pub path: &'a Path,
    /// Most elements an accessor without a buffer view (all zeros until its sparse values) may
    /// claim: bounded by the input's size, so a tiny file cannot ask for a huge allocation.
    pub max_zero_elements: u64,
}

impl<'a> Accessors<'a> {
    fn err(&self, at: &str, message: String) -> GltfError {
        GltfError::Invalid { path: self.path.display().to_string(), place: Place::Unknown, at: at.to_string(), message }
    }

    fn view(&self, index: usize, at: &str) -> Result<ViewSlice<'a>, GltfError> {
        super::container::buffer_view(self.root, self.buffers, index)
            .map_err(|e| self.err(e.at.as_deref().unwrap_or(at), e.message))
    }

    /// Accessor `index` with `comps` components per element (one of `allowed`), every byte it
    /// reaches checked. `at` names the accessor's use (e.g. `meshes[0].primitives[1].indices`).
    pub fn elements(&self, index: usize, allowed: &[usize], at: &str) -> Result<Elements<'a>, GltfError> {
        let at = format!("{at} (accessors[{index}])");
        let a = self.root.accessors.get(index).ok_or_else(|| self.err(&at, "the accessor does not exist".into()))?;
        let (json::validation::Checked::Valid(ty), json::validation::Checked::Valid(component)) =
            (a.type_, a.component_type)
        else {
            return Err(self.err(&at, "the accessor's type or componentType is invalid".into()));
        };
        let component = component.0;
        let comps = ty.multiplicity();
        if !allowed.contains(&comps) {
            let want: Vec<String> =
                allowed.iter().map(|n| if *n == 1 { "SCALAR".to_string() } else { format!("VEC{n}") }).collect();
            return Err(self.err(&at, format!("type {ty:?} where {} is expected", want.join(" or "))));
        }
        let count = usize::try_from(a.count.0).map_err(|_| self.err(&at, "count too large".into()))?;
        let size = component_size(component);
        let element = size * comps;
        let base = match a.buffer_view {
            Some(v) => {
                let view = self.view(v.value(), &at)?;
                let stride = view.stride.unwrap_or(element);
                if stride < element {
                    return Err(self.err(
                        &at,
                        format!(
                            "bufferViews[{}] byteStride {stride} is less than one element ({element} bytes)",
                            v.value()
                        ),
                    ));
                }
                let offset = a.byte_offset.map_or(0, |o| o.0);
                let needed = match count {
                    0 => 0,
                    n => offset as u128 + stride as u128 * (n as u128 - 1) + element as u128,
                };
                if needed > view.bytes.len() as u128 {
                    return Err(self.err(
                        &at,
                        format!(
                            "{count} elements of {element} bytes (stride {stride}) from byte {offset} need {needed} bytes; \
                             bufferViews[{}] has {}",
                            v.value(),
                            view.bytes.len()
                        ),
                    ));
                }
                Some(Strided { bytes: view.bytes, offset: offset as usize, stride })
            }
            None => {
                if a.count.0 > self.max_zero_elements {
                    return Err(self.err(
                        &at,
                        format!(
                            "{} elements without a bufferView: more than the {} this file's size allows",
                            a.count.0, self.max_zero_elements
                        ),
                    ));
                }
                None
            }
        };
        let mut out =
            Elements { count, component, normalized: a.normalized, base, sparse: HashMap::new(), values: None };
        if let Some(sparse) = &a.sparse {
            self.sparse(sparse, &mut out, element, &at)?;
        }
        Ok(out)
    }

    /// Reads a sparse accessor's indices and values (tightly packed, glTF 2.0 spec §3.6.2.3).
    fn sparse(
        &self,
        sparse: &json::accessor::sparse::Sparse,
        out: &mut Elements<'a>,
        element: usize,
        at: &str,
    ) -> Result<(), GltfError> {
        let n = sparse.count.0;
        if n > out.count as u64 {
            return Err(self.err(at, format!("sparse.count {n} exceeds the accessor's count {}", out.count)));
        }
        let n = n as usize;
        let json::validation::Checked::Valid(ic) = sparse.indices.component_type else {
            return Err(self.err(at, "sparse.indices.componentType is invalid".into()));
        };
        let index_size = component_size(ic.0);
        let place = |view: usize, offset: u64, each: usize, what: &str| -> Result<Strided<'a>, GltfError> {
            let v = self.view(view, at)?;
            if offset as u128 + (n as u128) * each as u128 > v.bytes.len() as u128 {
                return Err(self.err(
                    at,
                    format!(
                        "sparse.{what}: {n} elements of {each} bytes from byte {offset} run past bufferViews[{view}]"
                    ),
                ));
            }
            Ok(Strided { bytes: v.bytes, offset: offset as usize, stride: each })
        };
        let indices = place(sparse.indices.buffer_view.value(), sparse.indices.byte_offset.0, index_size, "indices")?;
        let values = place(sparse.values.buffer_view.value(), sparse.values.byte_offset.0, element, "values")?;
        let reader = Elements {
            count: n,
            component: ic.0,
            normalized: false,
            base: Some(indices),
            sparse: HashMap::new(),
            values: None,
        };
        out.sparse.reserve(n);
        for k in 0..n {
            let i = reader.uint(k) as usize;
            if i >= out.count {
                return Err(self.err(
                    at,
                    format!("sparse index {i} (entry {k}) is out of range for the accessor's {} elements", out.count),
                ));
            }
            out.sparse.insert(i, k);
        }
        out.values = Some(values);
        Ok(())
    }
}
