//! Turns parsed directives into scene descriptions: lights, area lights and shapes (materials
//! are in `material.rs`, textures in `texture.rs`).
use super::params::{self, color, non_negative, ColorCtx, Want};
use super::{FileCtx, Loader};
use crate::scene::{
    tessellate, to_world, AreaEmission, Geometry, LightDesc, ParamList, SceneError, Shape, SpotFalloff, TriangleMesh,
};
use glam::{Mat3, Mat4, Vec2, Vec3};
use irrgrad_math::transform;

/// The most light samples per camera sample an area light may ask for (`nsamples`).
const MAX_LIGHT_SAMPLES: u32 = 1024;

impl Loader {
    pub(super) fn cx<'a>(&'a mut self, loc: &'a str) -> ColorCtx<'a> {
        ColorCtx { textures: &self.textures, location: loc, warnings: &mut self.scene.warnings }
    }

    pub(super) fn warn_once(&mut self, kind: &str, loc: &str, msg: &str) {
        if self.warned.insert(kind.to_string()) {
            self.scene.warnings.push(format!("{loc}: material \"{kind}\" {msg}"));
        }
    }

    /// A warning given once per `key` (e.g. one kind of approximation).
    pub(super) fn note_once(&mut self, key: &str, text: String) {
        if self.warned.insert(key.to_string()) {
            self.scene.warnings.push(text);
        }
    }

    /// `LightSource`: point, spot, distant, infinite; positions and directions through the CTM.
    /// Negative intensities and parameters of the wrong type are errors.
    pub(super) fn light(&mut self, kind: &str, p: &ParamList, loc: &str) -> Result<(), String> {
        let ctm = self.gs.ctm;
        let what = format!("LightSource \"{}\"", crate::scene::clip(kind.as_bytes()));
        let mut cx = self.cx(loc);
        let scale = non_negative(color(p, "scale", &mut cx).unwrap_or(Vec3::ONE), &what, "scale")?;
        let emitted = |cx: &mut ColorCtx, name: &str| -> Result<Vec3, String> {
            Ok(non_negative(color(p, name, cx).unwrap_or(Vec3::ONE), &what, name)? * scale)
        };
        let point = |name: &str, d: Vec3| -> Result<Vec3, String> {
            match p.numbers(name) {
                None => Ok(d),
                Some(v) if v.len() == 3 => Ok(super::v3(v)),
                Some(v) => Err(format!("{what}: \"point3 {name}\" needs 3 numbers, found {}", v.len())),
            }
        };
        let (from, to) = (point("from", Vec3::ZERO)?, point("to", Vec3::Z)?);
        use Want::*;
        let light = match kind {
            "point" => {
                let i = emitted(&mut cx, "I")?;
                params::check(p, &[("I", Color), ("from", Nums), ("scale", Color)], &what, loc, cx.warnings)?;
                LightDesc::Point { position: ctm.transform_point3(from), intensity: i }
            }
            "spot" => {
                let i = emitted(&mut cx, "I")?;
                params::check(
                    p,
                    &[
                        ("I", Color),
                        ("from", Nums),
                        ("to", Nums),
                        ("scale", Color),
                        ("coneangle", Num),
                        ("conedeltaangle", Num),
                    ],
                    &what,
                    loc,
                    cx.warnings,
                )?;
                let cone = p.float("coneangle").unwrap_or(30.0);
                let delta = p.float("conedeltaangle").unwrap_or(5.0);
                if !(cone > 0.0 && cone <= 180.0) {
                    return Err(format!("{what}: coneangle {cone} must be in (0, 180] degrees"));
                }
                if from == to {
                    return Err(format!("{what}: \"from\" and \"to\" are the same point; no direction"));
                }
                LightDesc::Spot {
                    position: ctm.transform_point3(from),
                    direction: ctm.transform_vector3(to - from).normalize_or(Vec3::Z),
                    intensity: i,
                    cos_total: cone.to_radians().cos() as f32,
                    cos_falloff_start: (cone - delta).to_radians().cos() as f32,
                    falloff: SpotFalloff::Quartic,
                }
            }
            "distant" => {
                let l = emitted(&mut cx, "L")?;
                params::check(
                    p,
                    &[("L", Color), ("from", Nums), ("to", Nums), ("scale", Color)],
                    &what,
                    loc,
                    cx.warnings,
                )?;
                if from == to {
                    return Err(format!("{what}: \"from\" and \"to\" are the same point; no direction"));
                }
                LightDesc::Distant { direction: ctm.transform_vector3(to - from).normalize_or(Vec3::Z), irradiance: l }
            }
            "infinite" => {
                let l = emitted(&mut cx, "L")?;
                params::check(
                    p,
                    &[
                        ("L", Color),
                        ("scale", Color),
                        ("mapname", Str),
                        ("filename", Str),
                        ("samples", Num),
                        ("nsamples", Num),
                    ],
                    &what,
                    loc,
                    cx.warnings,
                )?;
                match p.string("mapname").or_else(|| p.string("filename")) {
                    Some(map) => self.environment_map(map, l, loc)?,
                    None => LightDesc::Infinite { radiance: l },
                }
            }
            _ => {
                cx.warnings.push(format!("{loc}: {what} not supported, ignored"));
                return Ok(());
            }
        };
        self.scene.lights.push(light);
        Ok(())
    }

    /// An `infinite` light's map (linear for float formats, sRGB-decoded for 8-bit ones, as
    /// pbrt reads them), times `l`, oriented by the CTM: 2:1 lat-long (pbrt-v3) or square
    /// equal-area (pbrt-v4).
    fn environment_map(&mut self, map: &str, l: Vec3, loc: &str) -> Result<LightDesc, String> {
        let shown = crate::scene::clip(map.as_bytes());
        let dir = self.file_dir.clone();
        let image = self
            .image(&dir, map, crate::texture::Encoding::Srgb)
            .map_err(|e| format!("LightSource \"infinite\": map \"{shown}\": {e}"))?;
        let layout = crate::environment::MapLayout::of(&image);
        if layout == crate::environment::MapLayout::EqualArea && !self.v4 {
            self.scene.warnings.push(format!(
                "{loc}: infinite light map \"{shown}\" is square: read in pbrt-v4's equal-area layout (pbrt-v3 \
                 lat-long maps are 2:1)"
            ));
        }
        Ok(LightDesc::InfiniteMap {
            filename: map.to_string(),
            image,
            layout,
            scale: l,
            world_from_light: Mat3::from_mat4(self.gs.ctm),
        })
    }

    /// `AreaLightSource "diffuse"` (v2 `"area"`): emission for the shapes that follow, with its
    /// light samples per camera sample (`nsamples`).
    pub(super) fn area_light(&mut self, kind: &str, p: &ParamList, loc: &str) -> Result<(), String> {
        let what = format!("AreaLightSource \"{}\"", crate::scene::clip(kind.as_bytes()));
        if kind != "diffuse" && kind != "area" {
            self.scene.warnings.push(format!("{loc}: {what} not supported, ignored"));
            self.gs.area = None;
            return Ok(());
        }
        let mut cx = self.cx(loc);
        let scale = non_negative(color(p, "scale", &mut cx).unwrap_or(Vec3::ONE), &what, "scale")?;
        let radiance = non_negative(color(p, "L", &mut cx).unwrap_or(Vec3::ONE), &what, "L")? * scale;
        use Want::*;
        let spec = [("L", Color), ("twosided", Bool), ("scale", Color), ("nsamples", Num), ("samples", Num)];
        params::check(p, &spec, &what, loc, cx.warnings)?;
        // pbrt-v3 reads `nsamples`, pbrt-v2 `samples`: light samples per camera sample.
        let samples = p.float("nsamples").or_else(|| p.float("samples")).unwrap_or(1.0);
        if !(1.0..=MAX_LIGHT_SAMPLES as f64).contains(&samples) || samples.fract() != 0.0 {
            return Err(format!("{what}: nsamples {samples} must be a whole number in [1, {MAX_LIGHT_SAMPLES}]"));
        }
        let two_sided = p.bool("twosided").unwrap_or(false);
        self.gs.area = Some(AreaEmission { radiance, two_sided, samples: samples as u32 });
        Ok(())
    }

    /// `Shape`: meshes and quadrics, moved to world space (or the object's space) by the CTM.
    pub(super) fn shape(&mut self, kind: &str, p: &ParamList, f: &FileCtx, line: u32) -> Result<(), SceneError> {
        let loc = f.loc(line);
        let ctm = self.gs.ctm;
        let flip = self.gs.reverse ^ transform::swaps_handedness(&ctm);
        let what = format!("Shape \"{}\"", crate::scene::clip(kind.as_bytes()));
        let err = |m: String| f.err(line, m);
        use Want::*;
        let spec: &[(&str, Want)] = match kind {
            "trianglemesh" | "loopsubdiv" | "bilinearmesh" => &[
                ("P", Nums),
                ("indices", Nums),
                ("N", Nums),
                ("uv", Nums),
                ("st", Nums),
                ("S", Nums),
                ("levels", Num),
                ("alpha", Any),
                ("shadowalpha", Any),
                ("faceIndices", Nums),
                ("facenormals", Bool),
                ("creaseangle", Num),
            ],
            "plymesh" => &[
                ("filename", Str),
                ("alpha", Any),
                ("shadowalpha", Any),
                ("displacement", Any),
                ("edgelength", Num),
                ("facenormals", Bool),
                ("creaseangle", Num),
            ],
            "sphere" | "cylinder" => &[("radius", Num), ("zmin", Num), ("zmax", Num), ("phimax", Num)],
            "disk" => &[("height", Num), ("radius", Num), ("innerradius", Num), ("phimax", Num)],
            _ => {
                self.scene.warnings.push(format!("{loc}: {what} not supported, skipped"));
                return Ok(());
            }
        };
        params::check(p, spec, &what, &loc, &mut self.scene.warnings).map_err(err)?;
        let det = Mat3::from_mat4(ctm).determinant();
        if det == 0.0 || !det.is_finite() {
            self.scene.warnings.push(format!(
                "{loc}: {what}: the current transform is singular (e.g. Scale 0 0 0); the shape is flat or empty, skipped"
            ));
            return Ok(());
        }
        let phimax = p.float("phimax").unwrap_or(360.0);
        if matches!(kind, "sphere" | "disk" | "cylinder") && phimax <= 0.0 {
            self.scene.warnings.push(format!("{loc}: {what}: phimax {phimax} <= 0 leaves nothing, skipped"));
            return Ok(());
        }
        let radius = p.float("radius").unwrap_or(1.0);
        if matches!(kind, "sphere" | "disk" | "cylinder") {
            if radius < 0.0 {
                return Err(err(format!("{what}: radius {radius} is negative")));
            }
            if radius == 0.0 {
                self.scene.warnings.push(format!("{loc}: {what}: radius 0 leaves nothing, skipped"));
                return Ok(());
            }
        }
        let geometry = match kind {
            "trianglemesh" | "loopsubdiv" | "bilinearmesh" => {
                if kind == "loopsubdiv" {
                    self.scene.warnings.push(format!("{loc}: loopsubdiv: rendering the control mesh unsubdivided"));
                }
                let Some(mesh) = inline_mesh(p, kind == "bilinearmesh", f, line)? else {
                    self.scene.warnings.push(format!("{loc}: {kind} without \"indices\" (and not 3 vertices) skipped"));
                    return Ok(());
                };
                Geometry::Triangles(self.with_normals(to_world(mesh, &ctm, flip), p, &what).map_err(err)?)
            }
            "plymesh" => {
                let Some(name) = p.string("filename") else {
                    return Err(f.err(line, "plymesh: \"string filename\" expected"));
                };
                let shown = crate::scene::clip(name.as_bytes());
                if !self.files {
                    return Err(err(format!("plymesh \"{shown}\": file access is disabled")));
                }
                let path = f.dir.join(name);
                self.scene.inputs.push(path.clone());
                let (mesh, notes) = crate::scene::ply::load_with_warnings(&path)
                    .map_err(|e| err(format!("plymesh \"{shown}\": {}", e.cause())))?;
                self.scene.warnings.extend(notes.into_iter().map(|n| format!("{loc}: {n}")));
                if mesh.indices.is_empty() {
                    self.scene.warnings.push(format!("{loc}: plymesh \"{shown}\" has no triangles, skipped"));
                    return Ok(());
                }
                Geometry::Triangles(self.with_normals(to_world(mesh, &ctm, flip), p, &what).map_err(err)?)
            }
            "sphere" => {
                let r = radius;
                let (zmin, zmax, phimax) =
                    (p.float("zmin").unwrap_or(-r), p.float("zmax").unwrap_or(r), p.float("phimax").unwrap_or(360.0));
                let full = zmin <= -r.abs() && zmax >= r.abs() && phimax >= 360.0;
                match similarity_scale(&ctm) {
                    Some(s) if full => Geometry::Sphere {
                        center: ctm.transform_point3(Vec3::ZERO),
                        radius: (r.abs() as f32) * s,
                        flip_orientation: flip,
                    },
                    _ => Geometry::Triangles(to_world(tessellate::sphere(r, zmin, zmax, phimax), &ctm, flip)),
                }
            }
            "disk" => {
                let inner = p.float("innerradius").unwrap_or(0.0);
                if inner < 0.0 || inner >= radius {
                    return Err(err(format!("{what}: innerradius {inner} must be >= 0 and below the radius {radius}")));
                }
                let m = tessellate::disk(p.float("height").unwrap_or(0.0), radius, inner, phimax);
                Geometry::Triangles(to_world(m, &ctm, flip))
            }
            _ => {
                let (zmin, zmax) = (p.float("zmin").unwrap_or(-1.0), p.float("zmax").unwrap_or(1.0));
                if zmin == zmax {
                    self.scene.warnings.push(format!("{loc}: {what}: zmin = zmax = {zmin} leaves nothing, skipped"));
                    return Ok(());
                }
                let m = tessellate::cylinder(radius, zmin, zmax, phimax);
                Geometry::Triangles(to_world(m, &ctm, flip))
            }
        };
        let area = match &geometry {
            Geometry::Triangles(m) => crate::scene::mesh_area(m),
            Geometry::Sphere { radius, .. } => *radius,
        };
        if area == 0.0 {
            let n = match &geometry {
                Geometry::Triangles(m) => m.indices.len(),
                Geometry::Sphere { .. } => 0,
            };
            let light = if self.gs.area.is_some() { " (an area light: it emits nothing)" } else { "" };
            self.scene.warnings.push(format!("{loc}: {what}: zero area, all {n} triangles degenerate{light}"));
        }
        let shape = Shape { geometry, material: self.gs.material, emission: self.gs.area };
        match &mut self.object {
            Some(o) => o.shapes.push(shape),
            None => self.scene.shapes.push(shape),
        }
        Ok(())
    }
}

impl Loader {
    /// Computed vertex normals for a loaded mesh without any (`crate::scene::normals`), as the
    /// scene's options say unless the shape overrides them: `"bool facenormals" [true]` keeps
    /// face normals, `"float creaseangle" [deg]` sets the crease angle.
    fn with_normals(&mut self, mut mesh: TriangleMesh, p: &ParamList, what: &str) -> Result<TriangleMesh, String> {
        use crate::scene::normals::{self, NormalMode};
        let mut opts = self.scene.normal_options;
        match p.bool("facenormals") {
            Some(true) => opts.mode = NormalMode::Face,
            Some(false) => opts.mode = NormalMode::Smooth,
            None => {}
        }
        if let Some(deg) = p.float("creaseangle") {
            opts.crease_degrees = deg as f32;
            opts.check().map_err(|e| format!("{what}: \"float creaseangle\": {e}"))?;
        }
        if normals::complete(&mut mesh, &opts) {
            self.scene.computed_normals += 1;
        }
        Ok(mesh)
    }
}

/// The uniform scale of a similarity transform (rotation × uniform scale × translation), or
/// `None` when it shears or scales unevenly (then a sphere must be tessellated).
pub(crate) fn similarity_scale(m: &Mat4) -> Option<f32> {
    let a = Mat3::from_mat4(*m);
    let (c0, c1, c2) = (a.x_axis, a.y_axis, a.z_axis);
    let (l0, l1, l2) = (c0.length(), c1.length(), c2.length());
    let tol = 1e-4 * l0 * l0;
    let even = (l0 * l0 - l1 * l1).abs() <= tol && (l0 * l0 - l2 * l2).abs() <= tol;
    let orthogonal = c0.dot(c1).abs() <= tol && c0.dot(c2).abs() <= tol && c1.dot(c2).abs() <= tol;
    (l0 > 0.0 && even && orthogonal).then_some(l0)
}

/// Builds an object-space mesh from `P`, `indices` (optional for exactly 3 vertices) and `N`.
/// `quads` reads v4 bilinear patches (4 indices each: p00 p10 p01 p11) as two triangles.
fn inline_mesh(p: &ParamList, quads: bool, f: &FileCtx, line: u32) -> Result<Option<TriangleMesh>, SceneError> {
    let pos = p.numbers("P").ok_or_else(|| f.err(line, "a mesh needs \"point P\""))?;
    if pos.len() % 3 != 0 {
        return Err(f.err(line, format!("\"point P\" needs a multiple of 3 numbers, found {}", pos.len())));
    }
    let positions: Vec<Vec3> = pos.chunks_exact(3).map(super::v3).collect();
    let nv = positions.len();
    let raw: Vec<f64> = match p.numbers("indices") {
        Some(i) => i.to_vec(),
        None if nv == 3 && !quads => vec![0.0, 1.0, 2.0],
        None if nv == 4 && quads => vec![0.0, 1.0, 2.0, 3.0],
        None => return Ok(None),
    };
    let per = if quads { 4 } else { 3 };
    if raw.len() % per != 0 {
        return Err(f.err(line, format!("\"integer indices\" needs a multiple of {per} values, found {}", raw.len())));
    }
    let mut idx = Vec::with_capacity(raw.len());
    for &i in &raw {
        if i < 0.0 || i >= nv as f64 || i.fract() != 0.0 {
            return Err(f.err(line, format!("vertex index {i} out of range (0..{nv})")));
        }
        idx.push(i as u32);
    }
    let indices = if quads {
        idx.chunks_exact(4).flat_map(|q| [[q[0], q[1], q[3]], [q[0], q[3], q[2]]]).collect()
    } else {
        idx.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect()
    };
    let normals = match p.numbers("N") {
        Some(n) if n.len() == pos.len() => Some(n.chunks_exact(3).map(super::v3).collect()),
        Some(n) => {
            return Err(
                f.err(line, format!("\"normal N\" needs {} numbers (one per vertex), found {}", pos.len(), n.len()))
            )
        }
        None => None,
    };
    // pbrt-v3 "float uv" / "point2 uv", older "st".
    let uvs = match p.numbers("uv").or_else(|| p.numbers("st")) {
        Some(t) if t.len() == 2 * nv => Some(t.chunks_exact(2).map(|c| Vec2::new(c[0] as f32, c[1] as f32)).collect()),
        Some(t) => {
            return Err(f.err(line, format!("\"uv\" needs {} numbers (two per vertex), found {}", 2 * nv, t.len())))
        }
        None => None,
    };
    Ok(Some(TriangleMesh { positions, indices, normals, uvs, flip_orientation: false }))
}
