//! `irrgrad convert`: any loaded scene written as a pbrt-v4 file, its meshes as binary PLY and
//! its image textures as OpenEXR beside it, so a conversion (from Mitsuba XML, glTF, OBJ or an
//! older pbrt dialect) can be checked with pbrt itself.
//!
//! What pbrt-v4 cannot say is written as its nearest form and reported as a note: a mirror
//! becomes a smooth conductor of the same reflectance, pbrt-v3 plastic becomes `coateddiffuse`,
//! a glass with tinted `Kr`/`Kt` loses the tint, an area light's `nsamples` is dropped.
use crate::bsdf::Bsdf;
use crate::film::{Film, OutputError};
use crate::scene::{
    AlphaMask, AlphaRule, CameraDesc, Dialect, FilterDesc, FovAxis, Geometry, LightDesc, Material, SceneDescription,
    Shape, SpotFalloff, TriangleMesh,
};
use crate::texture::{Image, Texture, UvMapping};
use glam::{Mat4, Vec3};
use irrgrad_math::params::{ParamList, ParamValue};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A pbrt-v4 texture's type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum TextureType {
    Spectrum,
    Float,
}

/// What a conversion wrote and what it could only approximate.
#[derive(Debug, Default)]
pub struct Conversion {
    /// Every file written, the scene file first.
    pub files: Vec<PathBuf>,
    /// One line per approximation.
    pub notes: Vec<String>,
}

/// Writes `desc` as the pbrt-v4 file `out`, with meshes and textures in `OUT_STEM-files/`.
pub fn write_pbrt_v4(desc: &SceneDescription, out: &Path) -> Result<Conversion, OutputError> {
    let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scene".into());
    let folder_name = format!("{stem}-files");
    let folder = out.parent().unwrap_or(Path::new(".")).join(&folder_name);
    std::fs::create_dir_all(&folder).map_err(|e| OutputError::Write {
        path: folder.display().to_string(),
        message: crate::outfile::io_message(&e),
    })?;
    let mut w = Writer { folder, folder_name, text: String::new(), conversion: Conversion::default(), next_file: 0 };
    w.conversion.files.push(out.to_path_buf());
    w.scene(desc)?;
    crate::outfile::write_bytes(out, w.text.as_bytes())?;
    Ok(w.conversion)
}

struct Writer {
    /// Where meshes and textures go, and its name relative to the scene file.
    folder: PathBuf,
    folder_name: String,
    text: String,
    conversion: Conversion,
    next_file: usize,
}

/// Numbers as pbrt reads them: each float the shortest text that reads back to its bits.
fn numbers(values: impl IntoIterator<Item = f32>) -> String {
    values.into_iter().map(|v| v.to_string()).collect::<Vec<_>>().join(" ")
}

fn rgb(v: Vec3) -> String {
    format!("[{}]", numbers(v.to_array()))
}

fn matrix(m: &Mat4) -> String {
    format!("[{}]", numbers(m.to_cols_array()))
}

impl Writer {
    fn note(&mut self, line: String) {
        if !self.conversion.notes.contains(&line) {
            self.conversion.notes.push(line);
        }
    }

    /// A new file name in the folder, as the scene file names it and as a path.
    fn new_file(&mut self, kind: &str, ext: &str) -> (String, PathBuf) {
        self.next_file += 1;
        let name = format!("{kind}-{:05}.{ext}", self.next_file);
        let path = self.folder.join(&name);
        self.conversion.files.push(path.clone());
        (format!("{}/{name}", self.folder_name), path)
    }

    fn scene(&mut self, desc: &SceneDescription) -> Result<(), OutputError> {
        let t = &mut self.text;
        let _ = writeln!(t, "# pbrt-v4 scene converted by irrgrad from {}", desc.source.display());
        let camera_from_world = desc.camera.world_from_camera.inverse();
        let _ = writeln!(t, "Transform {}", matrix(&camera_from_world));
        let window =
            desc.camera.screen_window.map_or(String::new(), |w| format!(" \"float screenwindow\" [{}]", numbers(w)));
        let c = &desc.camera;
        let lens = if c.lens_radius > 0.0 {
            format!(" \"float lensradius\" [{}] \"float focaldistance\" [{}]", c.lens_radius, c.focal_distance)
        } else {
            String::new()
        };
        let _ = writeln!(t, "Camera \"perspective\" \"float fov\" [{}]{window}{lens}", pbrt_fov(desc));
        let film = &desc.film;
        let mut film_line =
            format!("Film \"rgb\" \"integer xresolution\" [{}] \"integer yresolution\" [{}]", film.width, film.height);
        if let Some(name) = &film.filename {
            let _ = write!(film_line, " \"string filename\" \"{name}\"");
        }
        match film.crop {
            Some(irrgrad_math::crop::CropRequest::Window(w)) => {
                let _ = write!(film_line, " \"float cropwindow\" [{}]", numbers(w.map(|v| v as f32)));
            }
            Some(irrgrad_math::crop::CropRequest::Pixels(b)) => {
                let _ = write!(film_line, " \"integer pixelbounds\" [{}]", numbers(b.map(|v| v as f32)));
            }
            None => {}
        }
        if film.clamp.max_component.is_finite() {
            let _ = write!(film_line, " \"float maxcomponentvalue\" [{}]", film.clamp.max_component);
        }
        let _ = writeln!(t, "{film_line}");
        if film.clamp.max_luminance.is_finite() {
            // Pushed once, so `note`'s check for repeats (which borrows all of `self`) is not needed.
            self.conversion.notes.push(format!(
                "the film's maxsampleluminance {} (pbrt-v3) has no pbrt-v4 form: dropped",
                film.clamp.max_luminance
            ));
        }
        // Always named: pbrt-v4's own default is a Gaussian.
        let radii = |r: glam::Vec2| format!("\"float xradius\" [{}] \"float yradius\" [{}]", r.x, r.y);
        let filter = match film.filter {
            FilterDesc::Box { radius } => format!("\"box\" {}", radii(radius)),
            FilterDesc::Tent { radius } => format!("\"triangle\" {}", radii(radius)),
            FilterDesc::Gaussian { radius, sigma } => {
                format!("\"gaussian\" {} \"float sigma\" [{sigma}]", radii(radius))
            }
            FilterDesc::Mitchell { radius, b, c } => {
                format!("\"mitchell\" {} \"float B\" [{b}] \"float C\" [{c}]", radii(radius))
            }
            FilterDesc::LanczosSinc { radius, tau } => format!("\"sinc\" {} \"float tau\" [{tau}]", radii(radius)),
        };
        let _ = writeln!(t, "PixelFilter {filter}");
        if let Some(spp) = desc.pixel_samples {
            let _ = writeln!(t, "Sampler \"zsobol\" \"integer pixelsamples\" [{spp}]");
        }
        let default = CameraDesc::default();
        if desc.camera.near_clip != default.near_clip || desc.camera.far_clip != default.far_clip {
            self.note("the camera's near and far clip are dropped (pbrt-v4's perspective camera has none)".into());
        }
        self.integrator(desc);
        self.text += "WorldBegin\n";
        for light in &desc.lights {
            self.light(light)?;
        }
        let names: Vec<String> = (0..desc.materials.len()).map(|i| format!("material-{i}")).collect();
        for (material, name) in desc.materials.iter().zip(&names) {
            self.material(material, name)?;
        }
        for shape in &desc.shapes {
            self.shape(shape, &names)?;
        }
        for object in &desc.objects {
            let _ = writeln!(self.text, "ObjectBegin \"{}\"", object.name.replace('"', "'"));
            for shape in &object.shapes {
                self.shape(shape, &names)?;
            }
            self.text += "ObjectEnd\n";
        }
        for instance in &desc.instances {
            let name = desc.objects[instance.object].name.replace('"', "'");
            let _ = writeln!(
                self.text,
                "AttributeBegin\n  Transform {}\n  ObjectInstance \"{name}\"\nAttributeEnd",
                matrix(&instance.world_from_object)
            );
        }
        Ok(())
    }

    fn integrator(&mut self, desc: &SceneDescription) {
        let i = &desc.integrator;
        if i.name.is_empty() {
            return;
        }
        let mut params = i.params.clone();
        // pbrt-v2's maxdepth counts bounces; v3 and v4 count path segments.
        if i.dialect == Dialect::V2 {
            for p in &mut params.0 {
                if let (true, ParamValue::Numbers(v)) = (p.name == "maxdepth", &mut p.value) {
                    v.iter_mut().for_each(|d| *d += 1.0);
                }
            }
        }
        let _ = writeln!(self.text, "Integrator \"{}\"{}", i.name, param_list(&params));
    }

    fn light(&mut self, light: &LightDesc) -> Result<(), OutputError> {
        let t = &mut self.text;
        match light {
            LightDesc::Point { position, intensity } => {
                let _ = writeln!(
                    t,
                    "LightSource \"point\" \"point3 from\" {} \"rgb I\" {}",
                    rgb(*position),
                    rgb(*intensity)
                );
            }
            LightDesc::Spot { position, direction, intensity, cos_total, cos_falloff_start, falloff } => {
                if *falloff == SpotFalloff::Quartic {
                    self.note("a spot light's pbrt-v3 quartic falloff is written as pbrt-v4's smoothstep".into());
                }
                let (total, start) = (cos_total.acos().to_degrees(), cos_falloff_start.acos().to_degrees());
                let _ = writeln!(
                    self.text,
                    "LightSource \"spot\" \"point3 from\" {} \"point3 to\" {} \"float coneangle\" [{total}] \
                     \"float conedeltaangle\" [{}] \"rgb I\" {}",
                    rgb(*position),
                    rgb(*position + *direction),
                    total - start,
                    rgb(*intensity)
                );
            }
            LightDesc::Distant { direction, irradiance } => {
                // pbrt's distant light shines from `from` towards `to`.
                let _ = writeln!(
                    t,
                    "LightSource \"distant\" \"point3 from\" [0 0 0] \"point3 to\" {} \"rgb L\" {}",
                    rgb(*direction),
                    rgb(*irradiance)
                );
            }
            LightDesc::Infinite { radiance } => {
                let _ = writeln!(t, "LightSource \"infinite\" \"rgb L\" {}", rgb(*radiance));
            }
            LightDesc::InfiniteMap { image, scale, world_from_light, layout, .. } => {
                if *layout == crate::environment::MapLayout::LatLong {
                    self.note(
                        "a lat-long environment map is written as it is; pbrt-v4 reads only equal-area maps \
                         (convert it with pbrt's `imgtool makeequiarea`)"
                            .into(),
                    );
                }
                let file = self.image(image)?;
                if scale.x != scale.y || scale.y != scale.z {
                    self.note("an environment map's coloured scale is written as its mean".into());
                }
                let m = Mat4::from_mat3(*world_from_light);
                let _ = writeln!(
                    self.text,
                    "AttributeBegin\n  Transform {}\n  LightSource \"infinite\" \"string filename\" \"{file}\" \
                     \"float scale\" [{}]\nAttributeEnd",
                    matrix(&m),
                    (scale.x + scale.y + scale.z) / 3.0
                );
            }
        }
        Ok(())
    }

    /// Writes `image` as a linear OpenEXR file and returns its name as the scene file gives it.
    fn image(&mut self, image: &Image) -> Result<String, OutputError> {
        let (name, path) = self.new_file("texture", "exr");
        Film::from_pixels(image.width, image.height, image.texels().to_vec()).write_exr(&path)?;
        Ok(name)
    }

    /// A spectrum texture parameter: `"rgb NAME" [..]` for a constant, else a named texture
    /// defined first.
    fn texture_parameter(&mut self, texture: &Texture, param: &str, owner: &str) -> Result<String, OutputError> {
        self.typed_texture_parameter(texture, param, owner, TextureType::Spectrum)
    }

    /// [`Self::texture_parameter`] of either type (a float's constant is its first channel).
    fn typed_texture_parameter(
        &mut self,
        texture: &Texture,
        param: &str,
        owner: &str,
        ty: TextureType,
    ) -> Result<String, OutputError> {
        Ok(match (texture, ty) {
            (Texture::Constant(c), TextureType::Spectrum) => format!("\"rgb {param}\" {}", rgb(*c)),
            (Texture::Constant(c), TextureType::Float) => format!("\"float {param}\" [{}]", c.x),
            _ => {
                let name = format!("{owner}-{param}");
                self.typed_texture(texture, &name, ty)?;
                format!("\"texture {param}\" \"{name}\"")
            }
        })
    }

    fn mapping(m: &UvMapping) -> String {
        format!(
            "\"float uscale\" [{}] \"float vscale\" [{}] \"float udelta\" [{}] \"float vdelta\" [{}]",
            m.su, m.sv, m.du, m.dv
        )
    }

    /// The named texture `name` of type `ty`; its sub-textures are of the same type.
    fn typed_texture(&mut self, texture: &Texture, name: &str, ty: TextureType) -> Result<(), OutputError> {
        let kind = match ty {
            TextureType::Spectrum => "spectrum",
            TextureType::Float => "float",
        };
        let param = |w: &mut Self, t: &Texture, p: &str| w.typed_texture_parameter(t, p, name, ty);
        match texture {
            Texture::Constant(_) => {
                let value = param(self, texture, "value")?;
                let _ = writeln!(self.text, "Texture \"{name}\" \"{kind}\" \"constant\" {value}");
            }
            Texture::Image { image, mapping, scale, invert, grey } => {
                if *grey && ty == TextureType::Spectrum {
                    self.note("a float image texture is written as a spectrum texture of its channels".into());
                }
                let file = self.image(image)?;
                let _ = writeln!(
                    self.text,
                    "Texture \"{name}\" \"{kind}\" \"imagemap\" \"string filename\" \"{file}\" \"float scale\" [{scale}] \
                     \"bool invert\" [{invert}] {}",
                    Self::mapping(mapping)
                );
            }
            Texture::Checkerboard { mapping, tex1, tex2 } => {
                let one = param(self, tex1, "tex1")?;
                let two = param(self, tex2, "tex2")?;
                let _ = writeln!(
                    self.text,
                    "Texture \"{name}\" \"{kind}\" \"checkerboard\" \"integer dimension\" [2] {one} {two} {}",
                    Self::mapping(mapping)
                );
            }
            Texture::Scale(a, b) => {
                let one = param(self, a, "tex")?;
                let two = param(self, b, "scale")?;
                let _ = writeln!(self.text, "Texture \"{name}\" \"{kind}\" \"scale\" {one} {two}");
            }
            Texture::Mix { tex1, tex2, amount } => {
                let one = param(self, tex1, "tex1")?;
                let two = param(self, tex2, "tex2")?;
                // pbrt's mix amount is a float texture: the first channel of ours.
                let amount = match amount.as_ref() {
                    Texture::Constant(c) => format!("\"float amount\" [{}]", c.x),
                    other => {
                        if ty == TextureType::Spectrum {
                            self.note("a mix's textured amount is written as a spectrum texture".into());
                        }
                        param(self, other, "amount")?
                    }
                };
                let _ = writeln!(self.text, "Texture \"{name}\" \"{kind}\" \"mix\" {one} {two} {amount}");
            }
        }
        Ok(())
    }

    fn material(&mut self, m: &Material, name: &str) -> Result<(), OutputError> {
        // pbrt-v4 roughness with `remaproughness false` is the microfacet alpha itself.
        let alpha = |a: glam::Vec2| {
            format!("\"float uroughness\" [{}] \"float vroughness\" [{}] \"bool remaproughness\" [false]", a.x, a.y)
        };
        let body = match m.bsdf {
            Bsdf::Diffuse => {
                format!("\"string type\" \"diffuse\" {}", self.texture_parameter(&m.reflectance, "reflectance", name)?)
            }
            Bsdf::Mirror { reflectance } => {
                self.note(
                    "a mirror is written as a smooth conductor of its reflectance (pbrt-v4 has no mirror)".into(),
                );
                format!(
                    "\"string type\" \"conductor\" \"rgb reflectance\" {} \"float roughness\" [0]",
                    rgb(reflectance)
                )
            }
            Bsdf::Dielectric { eta, reflect, transmit } => {
                if reflect != Vec3::ONE || transmit != Vec3::ONE {
                    self.note("a glass's Kr and Kt tints are dropped (pbrt-v4's dielectric has none)".into());
                }
                format!("\"string type\" \"dielectric\" \"float eta\" [{eta}]")
            }
            Bsdf::Conductor { eta, k, alpha: a } => {
                format!("\"string type\" \"conductor\" \"rgb eta\" {} \"rgb k\" {} {}", rgb(eta), rgb(k), alpha(a))
            }
            Bsdf::Plastic { specular, alpha: a, eta } => {
                self.note(
                    "pbrt-v3 plastic is written as pbrt-v4's coateddiffuse (a layered, not an added, coat)".into(),
                );
                if specular != Vec3::ONE {
                    self.note("plastic's Ks is dropped (coateddiffuse has no specular scale)".into());
                }
                let reflectance = self.texture_parameter(&m.reflectance, "reflectance", name)?;
                format!("\"string type\" \"coateddiffuse\" {reflectance} \"float eta\" [{eta}] {}", alpha(a))
            }
        };
        let _ = writeln!(self.text, "MakeNamedMaterial \"{name}\" {body}");
        Ok(())
    }

    fn shape(&mut self, shape: &Shape, materials: &[String]) -> Result<(), OutputError> {
        self.text += "AttributeBegin\n";
        let _ = writeln!(self.text, "  NamedMaterial \"{}\"", materials[shape.material]);
        if let Some(e) = &shape.emission {
            if e.samples > 1 {
                self.note("an area light's nsamples is dropped (pbrt-v4 has none)".into());
            }
            let _ = writeln!(
                self.text,
                "  AreaLightSource \"diffuse\" \"rgb L\" {} \"bool twosided\" [{}]",
                rgb(e.radiance),
                e.two_sided
            );
        }
        match &shape.geometry {
            Geometry::Triangles(mesh) => {
                let (name, path) = self.new_file("mesh", "ply");
                crate::outfile::write_bytes(&path, &ply_bytes(mesh))?;
                if mesh.flip_orientation {
                    self.text += "  ReverseOrientation\n";
                }
                let alpha = match &shape.alpha {
                    None => String::new(),
                    Some(mask) => self.alpha_parameter(mask)?,
                };
                let _ = writeln!(self.text, "  Shape \"plymesh\" \"string filename\" \"{name}\"{alpha}");
            }
            Geometry::Sphere { center, radius, flip_orientation } => {
                let _ = writeln!(self.text, "  Translate {}", numbers(center.to_array()));
                if *flip_orientation {
                    self.text += "  ReverseOrientation\n";
                }
                let _ = writeln!(self.text, "  Shape \"sphere\" \"float radius\" [{radius}]");
            }
        }
        self.text += "AttributeEnd\n";
        Ok(())
    }
}

impl Writer {
    /// A mesh's alpha as pbrt-v4's `alpha` parameter (with a leading space; empty where the
    /// mask cuts nothing). pbrt-v4 keeps a hit with probability α; pbrt-v3 only cuts where α is
    /// 0 and glTF below its cutoff: a constant α those keep is dropped, their textures noted.
    fn alpha_parameter(&mut self, mask: &AlphaMask) -> Result<String, OutputError> {
        if mask.keeps_everything() {
            return Ok(String::new());
        }
        if mask.texture.constant().is_none() {
            match mask.rule {
                AlphaRule::Stochastic => {}
                AlphaRule::ZeroCuts => self.note(
                    "a pbrt-v3 alpha texture is written as pbrt-v4's, which also lets rays through where α is between 0 and 1"
                        .into(),
                ),
                AlphaRule::Cutoff(_) => self.note(
                    "a glTF alpha cutoff is written as pbrt-v4's alpha, which lets rays through in proportion to α instead"
                        .into(),
                ),
            }
        }
        let name = format!("alpha-{}", self.next_file);
        Ok(format!(" {}", self.typed_texture_parameter(&mask.texture, "alpha", &name, TextureType::Float)?))
    }
}

/// The field of view pbrt means (that of the shorter image side) for a camera whose `fov_axis`
/// may be another (Mitsuba's): the same screen window, as [`crate::camera::Camera::new`] makes it.
fn pbrt_fov(desc: &SceneDescription) -> f32 {
    let camera = &desc.camera;
    let aspect = desc.film.width as f32 / desc.film.height.max(1) as f32;
    let base = camera.screen_window.unwrap_or(if aspect >= 1.0 {
        [-aspect, aspect, -1.0, 1.0]
    } else {
        [-1.0, 1.0, -1.0 / aspect, 1.0 / aspect]
    });
    let (hx, hy) = (base[1], base[3]);
    let spanned = match camera.fov_axis {
        FovAxis::Smaller => return camera.fov_degrees,
        FovAxis::X => hx,
        FovAxis::Y => hy,
        FovAxis::Diagonal => hx.hypot(hy),
        FovAxis::Larger => hx.max(hy),
    };
    2.0 * ((camera.fov_degrees.to_radians() * 0.5).tan() / spanned).atan().to_degrees()
}

/// A parameter list as pbrt text (` "type name" [values]`, one leading space each).
fn param_list(params: &ParamList) -> String {
    let mut out = String::new();
    for p in &params.0 {
        let values = match &p.value {
            ParamValue::Numbers(v) => v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(" "),
            ParamValue::Strings(v) => {
                v.iter().map(|s| format!("\"{}\"", s.replace('"', "'"))).collect::<Vec<_>>().join(" ")
            }
            ParamValue::Bools(v) => v.iter().map(|b| b.to_string()).collect::<Vec<_>>().join(" "),
        };
        let _ = write!(out, " \"{} {}\" [{values}]", p.ty, p.name);
    }
    out
}

/// A mesh as binary little-endian PLY: positions, normals and uvs when present, triangles.
pub fn ply_bytes(mesh: &TriangleMesh) -> Vec<u8> {
    let mut header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment written by irrgrad\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\n",
        mesh.positions.len()
    );
    if mesh.normals.is_some() {
        header += "property float nx\nproperty float ny\nproperty float nz\n";
    }
    if mesh.uvs.is_some() {
        header += "property float u\nproperty float v\n";
    }
    let _ =
        write!(header, "element face {}\nproperty list uchar uint vertex_indices\nend_header\n", mesh.indices.len());
    let mut out = header.into_bytes();
    let floats = |out: &mut Vec<u8>, vs: &[f32]| vs.iter().for_each(|v| out.extend_from_slice(&v.to_le_bytes()));
    for (i, p) in mesh.positions.iter().enumerate() {
        floats(&mut out, &p.to_array());
        if let Some(n) = &mesh.normals {
            floats(&mut out, &n[i].to_array());
        }
        if let Some(uv) = &mesh.uvs {
            floats(&mut out, &uv[i].to_array());
        }
    }
    for t in &mesh.indices {
        out.push(3);
        t.iter().for_each(|i| out.extend_from_slice(&i.to_le_bytes()));
    }
    out
}
