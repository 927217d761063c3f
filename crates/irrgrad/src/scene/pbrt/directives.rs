//! Each pbrt directive: transforms, attributes and objects change the graphics state; options,
//! materials, textures, lights and shapes become entities for the builder, carrying the state
//! they need (the CTM, orientation, material, area light, object).
use super::{v3, Block, FileCtx, Loader, OpenObject, Saved};
use crate::scene::entity::{
    AreaLightEntity, CameraEntity, InstanceEntity, IntegratorEntity, LightEntity, MaterialEntity, MaterialRef,
    ObjectEntity, OptionEntity, ShapeEntity, TextureEntity,
};
use crate::scene::{clip, Dialect, SceneError};
use glam::Mat4;
use irrgrad_math::transform;

impl Loader {
    /// One directive, by its group.
    pub(super) fn directive_inner(
        &mut self,
        name: &str,
        line: u32,
        f: &mut FileCtx,
        depth: usize,
    ) -> Result<(), SceneError> {
        match name {
            "Identity" | "Translate" | "Scale" | "Rotate" | "LookAt" | "Transform" | "ConcatTransform"
            | "CoordinateSystem" | "CoordSysTransform" => self.transform_directive(name, line, f),
            "ReverseOrientation" | "AttributeBegin" | "AttributeEnd" | "TransformBegin" | "TransformEnd" => {
                self.attribute_directive(name, line, f)
            }
            "ObjectBegin" | "ObjectEnd" | "ObjectInstance" => self.object_directive(name, line, f),
            "Include" | "Import" => self.include(name, line, f, depth),
            "WorldBegin" => {
                self.block = Block::World;
                self.gs.ctm = Mat4::IDENTITY;
                self.coord_sys.insert("world".into(), Mat4::IDENTITY);
                Ok(())
            }
            "WorldEnd" => {
                self.block = Block::Ended;
                Ok(())
            }
            "Camera" | "Film" | "Sampler" | "PixelFilter" | "Accelerator" | "Integrator" | "SurfaceIntegrator" => {
                self.options_directive(name, line, f)
            }
            "Material" | "MakeNamedMaterial" | "NamedMaterial" | "Texture" => self.material_directive(name, line, f),
            "LightSource" | "AreaLightSource" | "Shape" => self.world_entity(name, line, f),
            "ActiveTransform" => {
                let _ = f.next()?;
                let loc = f.loc(line);
                self.warnings_push(format!("{loc}: ActiveTransform not supported (no motion blur), ignored"));
                Ok(())
            }
            _ => {
                if matches!(name, "ColorSpace" | "Option" | "Attribute") {
                    self.builder.mark_pbrt_v4();
                }
                f.skip_args(line)?;
                let loc = f.loc(line);
                self.warnings_push(format!("{loc}: unknown or unsupported directive \"{name}\" skipped"));
                Ok(())
            }
        }
    }

    fn post(&mut self, m: Mat4) {
        self.gs.ctm *= m;
    }

    /// `Translate`, `Scale`, `Rotate`, `LookAt`, `Transform`, `ConcatTransform`, `Identity` and
    /// named coordinate systems: the CTM.
    fn transform_directive(&mut self, name: &str, line: u32, f: &mut FileCtx) -> Result<(), SceneError> {
        match name {
            "Identity" => self.gs.ctm = Mat4::IDENTITY,
            "Translate" => {
                let n = f.numbers(3, line, name)?;
                self.post(Mat4::from_translation(v3(&n)));
            }
            "Scale" => {
                let n = f.numbers(3, line, name)?;
                self.post(Mat4::from_scale(v3(&n)));
            }
            "Rotate" => {
                let n = f.numbers(4, line, name)?;
                let axis = v3(&n[1..]);
                if axis.length_squared() == 0.0 {
                    return Err(f.err(line, "Rotate: a non-zero axis expected"));
                }
                self.post(transform::rotate(n[0] as f32, axis));
            }
            "LookAt" => {
                let n = f.numbers(9, line, name)?;
                let (eye, look, up) = (v3(&n), v3(&n[3..]), v3(&n[6..]));
                let m = transform::look_at(eye, look, up);
                if !m.is_finite() {
                    return Err(f.err(line, "LookAt: eye, target and up must not be degenerate"));
                }
                self.post(m);
            }
            "Transform" | "ConcatTransform" => {
                let n = f.numbers(16, line, name)?;
                let a: [f32; 16] = std::array::from_fn(|i| n[i] as f32);
                let m = transform::from_pbrt_numbers(&a);
                if name == "Transform" {
                    self.gs.ctm = m
                } else {
                    self.post(m)
                }
            }
            "CoordinateSystem" => {
                let s = f.string(line, name)?;
                self.coord_sys.insert(s, self.gs.ctm);
            }
            _ => {
                let s = f.string(line, name)?;
                match self.coord_sys.get(&s) {
                    Some(m) => self.gs.ctm = *m,
                    None => {
                        let loc = f.loc(line);
                        self.warnings_push(format!("{loc}: CoordSysTransform: unknown coordinate system \"{s}\""))
                    }
                }
            }
        }
        Ok(())
    }

    /// `ReverseOrientation` and the attribute and transform stacks.
    fn attribute_directive(&mut self, name: &str, line: u32, f: &mut FileCtx) -> Result<(), SceneError> {
        let loc = f.loc(line);
        match name {
            "ReverseOrientation" => self.gs.reverse = !self.gs.reverse,
            "AttributeBegin" => self.attr_stack.push(Saved { gs: self.gs.clone(), loc, object: false }),
            "AttributeEnd" => match self.attr_stack.pop() {
                Some(s) if !s.object => self.gs = s.gs,
                Some(_) => {
                    return Err(f.err(line, "AttributeEnd inside an ObjectBegin block without its AttributeBegin"))
                }
                None => self.warnings_push(format!("{loc}: unmatched AttributeEnd ignored")),
            },
            "TransformBegin" => self.xform_stack.push(self.gs.ctm),
            _ => match self.xform_stack.pop() {
                Some(m) => self.gs.ctm = m,
                None => self.warnings_push(format!("{loc}: unmatched TransformEnd ignored")),
            },
        }
        Ok(())
    }

    /// `ObjectBegin`, `ObjectEnd`, `ObjectInstance`: objects by name.
    fn object_directive(&mut self, name: &str, line: u32, f: &mut FileCtx) -> Result<(), SceneError> {
        let loc = f.loc(line);
        match name {
            "ObjectBegin" => {
                let s = f.string(line, name)?;
                if self.object.is_some() {
                    return Err(f.err(line, "ObjectBegin inside another ObjectBegin: ObjectEnd expected first"));
                }
                if self.object_index.contains_key(&s) {
                    let shown = clip(s.as_bytes());
                    self.warnings_push(format!(
                        "{loc}: ObjectBegin \"{shown}\" redefines an earlier object of that name; the later one is used"
                    ));
                }
                self.attr_stack.push(Saved { gs: self.gs.clone(), loc, object: true });
                let id = self.builder.begin_object(ObjectEntity { name: s.clone(), location: f.at(line) });
                self.object = Some(OpenObject { id, name: s });
            }
            "ObjectEnd" => match self.object.take() {
                Some(o) => {
                    self.builder.end_object(o.id);
                    self.object_index.insert(o.name, o.id);
                    match self.attr_stack.pop() {
                        Some(s) if s.object => self.gs = s.gs,
                        _ => return Err(f.err(line, "ObjectEnd inside an AttributeBegin block opened in the object")),
                    }
                }
                None => self.warnings_push(format!("{loc}: ObjectEnd without ObjectBegin ignored")),
            },
            _ => {
                let s = f.string(line, name)?;
                match self.object_index.get(&s) {
                    Some(_) if self.object.is_some() => {
                        return Err(f.err(line, "ObjectInstance inside an ObjectBegin block (nested instancing)"))
                    }
                    Some(&object) => self.builder.instance(InstanceEntity {
                        object,
                        world_from_object: self.gs.ctm,
                        location: f.at(line),
                    })?,
                    None => self.warnings_push(format!(
                        "{loc}: ObjectInstance: unknown object \"{}\" ignored",
                        clip(s.as_bytes())
                    )),
                }
            }
        }
        Ok(())
    }

    /// `Include` / `Import`: another file read here, with the same graphics state.
    fn include(&mut self, name: &str, line: u32, f: &mut FileCtx, depth: usize) -> Result<(), SceneError> {
        let s = f.string(line, name)?;
        let shown = clip(s.as_bytes());
        if !self.files {
            return Err(f.err(line, format!("{name} \"{shown}\": file access is disabled")));
        }
        let path = f.dir.join(&s);
        if depth > 32 {
            return Err(f.err(line, format!("{name} \"{shown}\": includes nested too deeply")));
        }
        let bytes =
            crate::scene::read_input(&path).map_err(|e| f.err(line, format!("{name} \"{shown}\": {}", e.cause())))?;
        self.builder.input(path.clone());
        self.parse_file(&bytes, &path, depth + 1)
    }

    /// The options block: camera (its CTM also names the `camera` coordinate system), film,
    /// sampler, integrator; pixel filters and accelerators are read and skipped.
    fn options_directive(&mut self, name: &str, line: u32, f: &mut FileCtx) -> Result<(), SceneError> {
        let kind = f.string(line, name)?;
        if name == "Film" && matches!(kind.as_str(), "rgb" | "gbuffer" | "spectral") {
            self.builder.mark_pbrt_v4();
        }
        let params = self.params(f)?;
        let location = f.at(line);
        match name {
            "Camera" => {
                let camera_from_world = self.gs.ctm;
                self.builder.camera(CameraEntity { kind, params, camera_from_world, location })?;
                self.coord_sys.insert("camera".into(), camera_from_world.inverse());
            }
            "Film" => self.builder.film(OptionEntity { kind, params, location })?,
            "Sampler" => self.builder.sampler(OptionEntity { kind, params, location })?,
            "PixelFilter" => self.builder.pixel_filter(OptionEntity { kind, params, location })?,
            "Integrator" | "SurfaceIntegrator" => {
                let dialect = if name == "SurfaceIntegrator" { Dialect::V2 } else { Dialect::V3 };
                self.builder.integrator(IntegratorEntity { kind, params, dialect, location });
            }
            _ => {}
        }
        Ok(())
    }

    /// `Material`, `MakeNamedMaterial`, `NamedMaterial`, `Texture`.
    fn material_directive(&mut self, name: &str, line: u32, f: &mut FileCtx) -> Result<(), SceneError> {
        let loc = f.loc(line);
        match name {
            "Material" => {
                let kind = f.string(line, name)?;
                let params = self.params(f)?;
                self.gs.material = self.builder.material(MaterialEntity { kind, params, location: f.at(line) })?;
            }
            "MakeNamedMaterial" => {
                let s = f.string(line, name)?;
                let params = self.params(f)?;
                let kind = match params.string("type") {
                    Some(kind) => kind.to_string(),
                    None => {
                        self.warnings_push(format!(
                            "{loc}: MakeNamedMaterial \"{s}\" without \"string type\"; using matte"
                        ));
                        "matte".into()
                    }
                };
                let entity = MaterialEntity { kind, params, location: f.at(line) };
                let (_, before) = self.builder.named_material(&s, entity)?;
                if before.is_some() {
                    let shown = clip(s.as_bytes());
                    self.warnings_push(format!(
                        "{loc}: MakeNamedMaterial \"{shown}\" redefines an earlier material of that name; the later one \
                         is used"
                    ));
                }
            }
            "NamedMaterial" => {
                let s = f.string(line, name)?;
                match self.builder.find_material(&s) {
                    Some(id) => self.gs.material = id,
                    None => self.warnings_push(format!(
                        "{loc}: NamedMaterial: unknown material \"{}\"; keeping the current one",
                        clip(s.as_bytes())
                    )),
                }
            }
            _ => {
                let tex = f.string(line, name)?;
                let ty = f.string(line, name)?;
                let class = f.string(line, name)?;
                let params = self.params(f)?;
                let grey = ty == "float";
                let entity = TextureEntity { name: tex, class, grey, params, embedded: None, location: f.at(line) };
                self.builder.texture(entity)?;
            }
        }
        Ok(())
    }

    /// `LightSource`, `AreaLightSource` (the area light of the shapes that follow) and `Shape`.
    fn world_entity(&mut self, name: &str, line: u32, f: &mut FileCtx) -> Result<(), SceneError> {
        let kind = f.string(line, name)?;
        let params = self.params(f)?;
        let location = f.at(line);
        match name {
            "LightSource" => {
                let world_from_light = self.gs.ctm;
                self.builder.light(LightEntity { kind, params, world_from_light, location })?;
            }
            "AreaLightSource" => self.gs.area = self.builder.area_light(AreaLightEntity { kind, params, location })?,
            _ => {
                let shape = ShapeEntity {
                    world_from_object: self.gs.ctm,
                    reverse_orientation: self.gs.reverse,
                    material: MaterialRef::Id(self.gs.material),
                    area_light: self.gs.area,
                    object: self.object.as_ref().map(|o| o.id),
                    ..ShapeEntity::new(&kind, params, location)
                };
                self.builder.shape(shape)?;
            }
        }
        Ok(())
    }
}
