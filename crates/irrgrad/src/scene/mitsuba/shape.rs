//! `<shape>`s: meshes from files (obj, ply, serialized), Mitsuba's canonical shapes (rectangle,
//! cube, disk, cylinder, sphere) moved by `to_world`, shape groups and their instances, each with
//! its BSDF and area emitter.
//!
//! Orientation is Mitsuba's: a triangle faces where (p1 − p0) × (p2 − p0) of its world-space
//! vertices points (so a mirroring `to_world` turns it round, unlike pbrt), `flip_normals`
//! reverses it; area emitters emit on that side only.
use super::build::{at, boolean, float, rgb, to_mat4, Builder, Key};
use super::props::Props;
use super::xml::Element;
use crate::scene::entity::{
    AreaLightEntity, InstanceEntity, MaterialEntity, MaterialId, MaterialRef, ObjectEntity, ObjectId, ParamSet,
    ShapeEntity,
};
use crate::scene::spectrum::SpectrumUse;
use crate::scene::{clip, tessellate, AlphaRule, SceneError, TriangleMesh};
use glam::{DMat4, DVec3, Vec2, Vec3};
use irrgrad_math::transform;

/// Mitsuba's `rectangle`: [-1, 1]² in the plane z = 0, facing +z.
fn rectangle() -> TriangleMesh {
    let positions = vec![
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(-1.0, 1.0, 0.0),
    ];
    let uvs = vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
    TriangleMesh { positions, indices: vec![[0, 1, 2], [0, 2, 3]], uvs: Some(uvs), ..Default::default() }
}

/// Mitsuba's `cube`: [-1, 1]³, each face two triangles facing out.
fn cube() -> TriangleMesh {
    let mut m = TriangleMesh { uvs: Some(Vec::new()), ..Default::default() };
    // (outward normal, u, v) with u × v = the normal.
    let faces = [
        (Vec3::X, Vec3::Y, Vec3::Z),
        (-Vec3::X, Vec3::Z, Vec3::Y),
        (Vec3::Y, Vec3::Z, Vec3::X),
        (-Vec3::Y, Vec3::X, Vec3::Z),
        (Vec3::Z, Vec3::X, Vec3::Y),
        (-Vec3::Z, Vec3::Y, Vec3::X),
    ];
    for (n, u, v) in faces {
        let base = m.positions.len() as u32;
        m.positions.extend([n - u - v, n + u - v, n + u + v, n - u + v]);
        if let Some(uvs) = &mut m.uvs {
            uvs.extend([Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y]);
        }
        m.indices.extend([[base, base + 1, base + 2], [base, base + 2, base + 3]]);
    }
    m
}

impl<'a> Builder<'a> {
    /// A `<shape>`, into the world or into shape group `object`.
    pub fn shape(&mut self, el: &'a Element, object: Option<ObjectId>) -> Result<(), SceneError> {
        let p = self.props(el)?;
        match p.plugin {
            // Made when an instance uses it.
            "shapegroup" if object.is_none() => return Ok(()),
            "shapegroup" | "instance" if object.is_some() => {
                self.out.warn(format!("{}: {} inside a shape group is not supported, ignored", p.location(), p.what()));
                return Ok(());
            }
            "instance" => {
                self.instance(&p)?;
                self.report_unused(&p);
                return Ok(());
            }
            _ => {}
        }
        let Some(mut shape) = self.geometry(&p)? else { return Ok(()) };
        if let Some(&b) = p.objects("bsdf").last() {
            let (material, opacity) = self.material(b)?;
            shape.material = MaterialRef::Id(material);
            if let Some(alpha) = opacity {
                shape.params.push(alpha);
                shape.alpha_rule = Some(AlphaRule::Stochastic);
            }
        }
        for e in p.objects("emitter") {
            let ep = self.props(e)?;
            if ep.plugin != "area" {
                self.out.warn(format!("{}: {} on a shape is not supported, ignored", ep.location(), ep.what()));
                continue;
            }
            if ep.get("radiance").is_none() {
                return Err(ep.location().error(format!("{}: \"radiance\" expected", ep.what())));
            }
            let radiance = self.colour(&ep, "radiance", SpectrumUse::Emission, 1.0)?;
            self.report_unused(&ep);
            self.attached.insert(e as Key);
            let l = at(ep.location());
            let params = ParamSet::new(vec![rgb("L", radiance, &l)]);
            shape.area_light = self.out.area_light(AreaLightEntity { kind: "diffuse".into(), params, location: l })?;
        }
        if shape.area_light.is_some() && p.objects("bsdf").is_empty() {
            // Mitsuba 3 gives an emitter without a BSDF a black one: it reflects nothing.
            shape.material = MaterialRef::Id(self.black_material(&p)?);
        }
        shape.object = object;
        self.out.shape(shape)?;
        self.report_unused(&p);
        Ok(())
    }

    /// The black diffuse material (made once).
    fn black_material(&mut self, p: &Props<'a>) -> Result<MaterialId, SceneError> {
        if let Some(id) = self.black {
            return Ok(id);
        }
        let l = at(p.location());
        let params = ParamSet::new(vec![rgb("reflectance", Vec3::ZERO, &l)]);
        let id = self.out.material(MaterialEntity { kind: "diffuse".into(), params, location: l })?;
        self.black = Some(id);
        Ok(id)
    }

    /// `<shape type="instance">`: its shape group placed by `to_world`.
    fn instance(&mut self, p: &Props<'a>) -> Result<(), SceneError> {
        let groups = p.objects("shape");
        let Some(&group) = groups.iter().find(|g| g.attr("type") == Some("shapegroup")) else {
            return Err(p.location().error(format!("{}: a <ref> to a shapegroup expected", p.what())));
        };
        let object = match self.objects.get(&(group as Key)) {
            Some(&o) => o,
            None => {
                let name = group.attr("id").unwrap_or_default().to_string();
                let o = self.out.begin_object(ObjectEntity { name, location: at(&group.location) });
                self.objects.insert(group as Key, o);
                let gp = self.props(group)?;
                for &s in &gp.objects("shape") {
                    self.shape(s, Some(o))?;
                }
                self.report_unused(&gp);
                self.out.end_object(o);
                o
            }
        };
        let world_from_object = to_mat4(p.transform("to_world")?, p, "\"to_world\"")?;
        self.out.instance(InstanceEntity { object, world_from_object, location: at(p.location()) })
    }

    /// The surface of a shape as a shape entity in the world (or its group's space), Mitsuba's
    /// orientation kept: `None` (warned) when there is nothing to draw. Meshes read from files
    /// and Mitsuba's canonical shapes are bulk `mesh` entities; a sphere a similarity places is
    /// a `sphere`.
    fn geometry(&mut self, p: &Props<'a>) -> Result<Option<ShapeEntity>, SceneError> {
        let what = p.what();
        let l = at(p.location());
        let to_world = p.transform("to_world")?;
        let flip = p.boolean("flip_normals")?.unwrap_or(false);
        let face = p.boolean("face_normals")?.unwrap_or(false);
        let (mut mesh, m, face) = match p.plugin {
            "obj" | "ply" | "serialized" => {
                let name = p
                    .string("filename")?
                    .ok_or_else(|| p.location().error(format!("{what}: \"filename\" expected")))?;
                let path = self.file(name, p)?;
                let cause =
                    |e: SceneError| p.location().error(format!("{what}: \"{}\": {}", clip(name.as_bytes()), e.cause()));
                let (mut mesh, notes, face) = match p.plugin {
                    "obj" => {
                        let (mut mesh, notes) = crate::scene::obj::load_with_warnings(&path).map_err(cause)?;
                        // Mitsuba flips OBJ texture coordinates (v = 0 at the image's top row).
                        if p.boolean("flip_tex_coords")?.unwrap_or(true) {
                            for uv in mesh.uvs.iter_mut().flatten() {
                                uv.y = 1.0 - uv.y;
                            }
                        }
                        (mesh, notes, face)
                    }
                    "ply" => {
                        let (mesh, notes) = crate::scene::ply::load_with_warnings(&path).map_err(cause)?;
                        (mesh, notes, face)
                    }
                    _ => {
                        let index = p.integer("shape_index")?.unwrap_or(0);
                        let index = u32::try_from(index).map_err(|_| {
                            p.location().error(format!("{what}: shape_index {index} must be non-negative"))
                        })?;
                        let m = super::serialized::load(&path, index).map_err(cause)?;
                        (m.mesh, Vec::new(), face || m.face_normals)
                    }
                };
                let loc = p.location();
                for n in notes {
                    self.out.warn(format!("{loc}: {n}"));
                }
                if mesh.indices.is_empty() {
                    self.out.warn(format!("{loc}: {what}: \"{}\" has no triangles, skipped", clip(name.as_bytes())));
                    return Ok(None);
                }
                if face {
                    mesh.normals = None;
                }
                (mesh, to_world, face)
            }
            "rectangle" => (rectangle(), to_world, true),
            "cube" => (cube(), to_world, true),
            "disk" => (tessellate::disk(0.0, 1.0, 0.0, 360.0), to_world, true),
            "cylinder" => {
                let p0 = p.vector("p0")?.unwrap_or(DVec3::ZERO);
                let p1 = p.vector("p1")?.unwrap_or(DVec3::Z);
                let r = p.float_or("radius", 1.0)?;
                let d = p1 - p0;
                if !(r > 0.0 && r.is_finite()) || d.length() == 0.0 {
                    return Err(p.location().error(format!("{what}: radius {r} must be positive and p0, p1 distinct")));
                }
                let (mut a, mut b) = d.normalize().any_orthonormal_pair();
                if a.cross(b).dot(d) < 0.0 {
                    std::mem::swap(&mut a, &mut b);
                }
                let frame = DMat4::from_cols((a * r).extend(0.0), (b * r).extend(0.0), d.extend(0.0), p0.extend(1.0));
                (tessellate::cylinder(1.0, 0.0, 1.0, 360.0), to_world * frame, face)
            }
            "sphere" => {
                let center = p.vector("center")?.unwrap_or(DVec3::ZERO);
                let r = p.float_or("radius", 1.0)?;
                if !(r > 0.0 && r.is_finite()) {
                    return Err(p.location().error(format!("{what}: radius {r} must be positive")));
                }
                let m = to_world * DMat4::from_translation(center) * DMat4::from_scale(DVec3::splat(r));
                let mf = to_mat4(m, p, "the sphere's transform")?;
                if crate::scene::build::similarity_scale(&mf).is_some() {
                    // The builder's unit sphere by this transform: its centre and scale exactly.
                    let mut s = ShapeEntity::new("sphere", ParamSet::new(vec![float("radius", 1.0, &l)]), l);
                    s.world_from_object = mf;
                    s.reverse_orientation = flip ^ transform::swaps_handedness(&mf);
                    return Ok(Some(s));
                }
                (tessellate::sphere(1.0, -1.0, 1.0, 360.0), m, face)
            }
            other => {
                self.out.warn(format!(
                    "{}: <shape type=\"{}\"> is not supported, skipped",
                    p.location(),
                    clip(other.as_bytes())
                ));
                return Ok(None);
            }
        };
        let m = to_mat4(m, p, "\"to_world\"")?;
        // `flip_normals` turns the shading normals round too (negated before the transform:
        // the same bits as after it).
        if flip {
            for n in mesh.normals.iter_mut().flatten() {
                *n = -*n;
            }
        }
        let params = if face { vec![boolean("facenormals", true, &l)] } else { Vec::new() };
        let mut s = ShapeEntity::new("mesh", ParamSet::new(params), l);
        // Mitsuba's triangles face by their world-space winding: the builder's flip for a
        // mirroring transform is undone.
        s.reverse_orientation = flip ^ transform::swaps_handedness(&m);
        s.world_from_object = m;
        s.mesh = Some(mesh);
        Ok(Some(s))
    }
}
