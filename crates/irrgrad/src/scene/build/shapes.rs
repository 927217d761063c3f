//! Shapes: inline meshes, PLY files, bulk meshes and quadrics (full spheres kept exact,
//! the rest tessellated), moved by their world-from-object transform with their orientation.
use super::params::{self, Want};
use super::textures::texture_param;
use super::{syntax, SceneBuilder};
use crate::scene::entity::{MaterialRef, ParamSet, ShapeEntity};
use crate::scene::subdivision::{self, SubdivisionError};
use crate::scene::{tessellate, to_world, AlphaMask, AlphaRule, Geometry, SceneError, Shape, TriangleMesh};
use glam::{Mat3, Mat4, Vec2, Vec3};
use irrgrad_math::transform;

impl SceneBuilder {
    /// A shape: meshes and quadrics, moved to world space (or its object's space) by
    /// `world_from_object`, in its object if it has one. Types not supported are warned about
    /// and skipped.
    pub fn shape(&mut self, mut e: ShapeEntity) -> Result<(), SceneError> {
        let mut bulk = e.mesh.take();
        let loc = e.location.to_string();
        let (kind, p) = (e.kind.as_str(), &e.params);
        let ctm = e.world_from_object;
        let flip = e.reverse_orientation ^ transform::swaps_handedness(&ctm);
        let what = format!("Shape \"{}\"", crate::scene::clip(kind.as_bytes()));
        let err = |m: String| syntax(&e.location, m);
        use Want::*;
        let spec: &[(&str, Want)] = match kind {
            "mesh" if bulk.is_some() => &[("facenormals", Bool), ("creaseangle", Num), ("alpha", Any)],
            "trianglemesh" | "loopsubdiv" | "bilinearmesh" => &[
                ("P", Nums),
                ("indices", Nums),
                ("N", Nums),
                ("uv", Nums),
                ("st", Nums),
                ("S", Nums),
                ("levels", Num),
                ("nlevels", Num),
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
        // An alpha that keeps every hit is the opaque surface; one that keeps none, no surface.
        let alpha = self.alpha_mask(p, e.alpha_rule, e.area_light.is_some(), &loc, &what);
        // An emitter that keeps nothing still lights the scene, unseen (pbrt-v4).
        if alpha.as_ref().is_some_and(AlphaMask::keeps_nothing) && e.area_light.is_none() {
            return Ok(());
        }
        if p.located("shadowalpha").is_some() && p.peek_numbers("shadowalpha") != Some(&[1.0][..]) {
            self.note_once(
                "shadowalpha",
                format!("{loc}: {what}: \"shadowalpha\": a cut-out of shadow rays alone is not applied (warned once)"),
            );
        }
        if p.located("displacement").is_some() {
            self.note_once("displacement", format!("{loc}: {what}: \"displacement\" is not applied (warned once)"));
        }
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
                let Some(mut mesh) = inline_mesh(p, kind == "bilinearmesh").map_err(err)? else {
                    self.scene.warnings.push(format!("{loc}: {kind} without \"indices\" (and not 3 vertices) skipped"));
                    return Ok(());
                };
                if kind == "loopsubdiv" {
                    mesh = self.subdivided(mesh, p, &loc).map_err(err)?;
                }
                Geometry::Triangles(self.with_normals(to_world(mesh, &ctm, flip), p, &what).map_err(err)?)
            }
            "plymesh" => {
                let Some(name) = p.string("filename") else {
                    return Err(err("plymesh: \"string filename\" expected".into()));
                };
                let shown = crate::scene::clip(name.as_bytes());
                if !self.files {
                    return Err(err(format!("plymesh \"{shown}\": file access is disabled")));
                }
                let path = e.location.dir().join(name);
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
            "mesh" => {
                let mesh = bulk.take().unwrap_or_default();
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
        if alpha.is_some() && matches!(geometry, Geometry::Sphere { .. }) {
            self.note_once(
                "sphere alpha",
                format!("{loc}: {what}: alpha cut-outs of full spheres are not applied (opaque; warned once)"),
            );
        }
        let alpha = alpha.filter(|_| matches!(geometry, Geometry::Triangles(_)));
        self.place(&e, geometry, alpha, &loc, &what)
    }

    /// The shape's `"alpha"` (a float or a float texture) as a mask under `rule` (the
    /// entity's: another format's), else pbrt-v2/v3's until `finish` knows the file is
    /// pbrt-v4; `None` where it keeps every hit, or on an area light unless it keeps nothing
    /// (warned: the emitter stays opaque and visible).
    fn alpha_mask(
        &mut self,
        p: &ParamSet,
        rule: Option<AlphaRule>,
        emits: bool,
        loc: &str,
        what: &str,
    ) -> Option<AlphaMask> {
        p.get("alpha")?;
        let mut cx = self.cx(loc);
        let texture = texture_param(p, "alpha", &mut cx)?;
        let mask = AlphaMask { texture, rule: rule.unwrap_or(AlphaRule::ZeroCuts) };
        // pbrt's constant α below 1 is kept until its version (its rule) is known.
        let solid = match rule {
            Some(_) => mask.keeps_everything(),
            None => mask.texture.constant().is_some_and(|c| c.x >= 1.0),
        };
        if solid {
            return None;
        }
        // An area light of α 0 is pbrt-v4's invisible one: met by no ray, it lights the scene
        // through its samples. Other masks of area lights are not applied.
        if emits && !mask.keeps_nothing() {
            self.note_once(
                "emitter alpha",
                format!("{loc}: {what}: alpha cut-outs of area lights are not applied (the emitter is opaque and seen; warned once)"),
            );
            return None;
        }
        Some(mask)
    }

    /// A built shape with its material and emission, into its object or the world; zero area
    /// is warned about.
    fn place(
        &mut self,
        e: &ShapeEntity,
        geometry: Geometry,
        alpha: Option<AlphaMask>,
        loc: &str,
        what: &str,
    ) -> Result<(), SceneError> {
        let area = match &geometry {
            Geometry::Triangles(m) => crate::scene::mesh_area(m),
            Geometry::Sphere { radius, .. } => *radius,
        };
        if area == 0.0 {
            let n = match &geometry {
                Geometry::Triangles(m) => m.indices.len(),
                Geometry::Sphere { .. } => 0,
            };
            let light = if e.area_light.is_some() { " (an area light: it emits nothing)" } else { "" };
            self.scene.warnings.push(format!("{loc}: {what}: zero area, all {n} triangles degenerate{light}"));
        }
        let material = match &e.material {
            MaterialRef::Id(id) => id.0,
            MaterialRef::Name(name) => match self.find_material(name) {
                Some(id) => id.0,
                None => {
                    let shown = crate::scene::clip(name.as_bytes());
                    self.scene.warnings.push(format!("{loc}: {what}: unknown material \"{shown}\"; using the default"));
                    0
                }
            },
        };
        let emission = e.area_light.and_then(|a| self.area_lights.get(a.0).copied());
        let shape = Shape { geometry, material, emission, alpha };
        match e.object.and_then(|o| self.open_objects.get_mut(o.0)).and_then(Option::as_mut) {
            Some(o) => o.shapes.push(shape),
            None if e.object.is_some() => {
                return Err(syntax(&e.location, "a shape in an object not begun or already ended".into()))
            }
            None => self.scene.shapes.push(shape),
        }
        Ok(())
    }
}

impl SceneBuilder {
    /// Computed vertex normals for a loaded mesh without any (`crate::scene::normals`), as the
    /// scene's options say unless the shape overrides them: `"bool facenormals" [true]` keeps
    /// face normals, `"float creaseangle" [deg]` sets the crease angle.
    /// A `loopsubdiv` control mesh subdivided `levels` times (pbrt-v4's name; v2/v3 say
    /// `nlevels`; 3 by default) to its limit surface ([`subdivision::loop_subdivide`]); a mesh
    /// Loop's rules cannot read is rendered as it is, with a warning.
    fn subdivided(&mut self, mesh: TriangleMesh, p: &ParamSet, loc: &str) -> Result<TriangleMesh, String> {
        let levels = p.float("levels").or_else(|| p.float("nlevels")).unwrap_or(3.0);
        if !(0.0..=u32::MAX as f64).contains(&levels) || levels.fract() != 0.0 {
            return Err(format!("loopsubdiv: \"integer levels\" must be a whole number >= 0, got {levels}"));
        }
        if mesh.normals.is_some() || mesh.uvs.is_some() {
            self.scene
                .warnings
                .push(format!("{loc}: loopsubdiv: \"N\" and \"uv\" are not carried through subdivision, ignored"));
        }
        match subdivision::loop_subdivide(&mesh, levels as u32, self.max_subdivided_triangles) {
            Ok(refined) => Ok(refined),
            Err(e @ SubdivisionError::TooLarge { .. }) => Err(format!("loopsubdiv: {e}; lower \"levels\"")),
            Err(e @ SubdivisionError::NotManifold(_)) => {
                self.scene.warnings.push(format!("{loc}: loopsubdiv: {e}; rendering the control mesh unsubdivided"));
                Ok(mesh)
            }
        }
    }

    fn with_normals(&mut self, mut mesh: TriangleMesh, p: &ParamSet, what: &str) -> Result<TriangleMesh, String> {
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

fn v3(n: &[f64]) -> Vec3 {
    Vec3::new(n[0] as f32, n[1] as f32, n[2] as f32)
}

/// The uniform scale of a similarity transform (rotation × uniform scale × translation), or
/// `None` when it shears or scales unevenly (then a sphere must be tessellated).
pub fn similarity_scale(m: &Mat4) -> Option<f32> {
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
fn inline_mesh(p: &ParamSet, quads: bool) -> Result<Option<TriangleMesh>, String> {
    let pos = p.numbers("P").ok_or_else(|| "a mesh needs \"point P\"".to_string())?;
    if pos.len() % 3 != 0 {
        return Err(format!("\"point P\" needs a multiple of 3 numbers, found {}", pos.len()));
    }
    let positions: Vec<Vec3> = pos.chunks_exact(3).map(v3).collect();
    let nv = positions.len();
    let raw: Vec<f64> = match p.numbers("indices") {
        Some(i) => i.to_vec(),
        None if nv == 3 && !quads => vec![0.0, 1.0, 2.0],
        None if nv == 4 && quads => vec![0.0, 1.0, 2.0, 3.0],
        None => return Ok(None),
    };
    let per = if quads { 4 } else { 3 };
    if raw.len() % per != 0 {
        return Err(format!("\"integer indices\" needs a multiple of {per} values, found {}", raw.len()));
    }
    let mut idx = Vec::with_capacity(raw.len());
    for &i in &raw {
        if i < 0.0 || i >= nv as f64 || i.fract() != 0.0 {
            return Err(format!("vertex index {i} out of range (0..{nv})"));
        }
        idx.push(i as u32);
    }
    let indices = if quads {
        idx.chunks_exact(4).flat_map(|q| [[q[0], q[1], q[3]], [q[0], q[3], q[2]]]).collect()
    } else {
        idx.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect()
    };
    let normals = match p.numbers("N") {
        Some(n) if n.len() == pos.len() => Some(n.chunks_exact(3).map(v3).collect()),
        Some(n) => return Err(format!("\"normal N\" needs {} numbers (one per vertex), found {}", pos.len(), n.len())),
        None => None,
    };
    // pbrt-v3 "float uv" / "point2 uv", older "st".
    let uvs = match p.numbers("uv").or_else(|| p.numbers("st")) {
        Some(t) if t.len() == 2 * nv => Some(t.chunks_exact(2).map(|c| Vec2::new(c[0] as f32, c[1] as f32)).collect()),
        Some(t) => return Err(format!("\"uv\" needs {} numbers (two per vertex), found {}", 2 * nv, t.len())),
        None => None,
    };
    Ok(Some(TriangleMesh { positions, indices, normals, uvs, flip_orientation: false }))
}
