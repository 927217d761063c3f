//! The options block's camera, film and sampler directives: what the image is and how many
//! samples it takes.
use super::params::{self, Want};
use super::{syntax, Exposure, SceneBuilder};
use crate::scene::entity::{CameraEntity, IntegratorEntity, OptionEntity, ParamSet};
use crate::scene::{CropRequest, FilterDesc, IntegratorDesc, SampleClamp, SceneError};

/// A camera's thin lens: `lensradius` (0, a pinhole) and `focaldistance` (10⁶), both in camera
/// space, as pbrt names them (a Mitsuba `thinlens` is handed over under the same names).
pub(super) fn lens(p: &ParamSet) -> Result<(f32, f32), String> {
    let radius = p.float("lensradius").unwrap_or(0.0);
    let focus = p.float("focaldistance").unwrap_or(1e6);
    if !(radius >= 0.0 && radius.is_finite()) {
        return Err(format!("Camera: lensradius {radius} must be a finite number >= 0"));
    }
    if !(focus > 0.0 && focus.is_finite()) {
        return Err(format!("Camera: focaldistance {focus} must be a positive number"));
    }
    Ok((radius as f32, focus as f32))
}

impl SceneBuilder {
    /// `Camera`: a pinhole or a thin lens at the inverse of `camera_from_world` (pbrt's camera
    /// space), with the `fov` of the shorter image axis and an optional `screenwindow`; other
    /// kinds warn.
    pub fn camera(&mut self, e: CameraEntity) -> Result<(), SceneError> {
        let loc = e.location.to_string();
        self.make_camera(&e.kind, &e.params, e.camera_from_world, &loc).map_err(|m| syntax(&e.location, m))
    }

    /// `Film`: resolution, output name, crop and exposure.
    pub fn film(&mut self, e: OptionEntity) -> Result<(), SceneError> {
        let loc = e.location.to_string();
        self.make_film(&e.kind, &e.params, &loc).map_err(|m| syntax(&e.location, m))
    }

    /// `PixelFilter`: box, gaussian, triangle, mitchell and sinc are sampled as they are
    /// ([`crate::pixel_filter`]); others warn and render with the one-pixel box.
    pub fn pixel_filter(&mut self, e: OptionEntity) -> Result<(), SceneError> {
        self.filter_named = true;
        let loc = e.location.to_string();
        self.make_pixel_filter(&e.kind, &e.params, &loc).map_err(|m| syntax(&e.location, m))
    }

    /// `Sampler`: the pixel samples.
    pub fn sampler(&mut self, e: OptionEntity) -> Result<(), SceneError> {
        self.make_sampler(&e.params).map_err(|m| syntax(&e.location, m))
    }

    /// `Integrator`: kept as its parameter list (the settings read it and report what they do
    /// not use).
    pub fn integrator(&mut self, e: IntegratorEntity) {
        let params = e.params.to_list();
        let location = e.location.to_string();
        self.scene.integrator = IntegratorDesc { name: e.kind, params, dialect: e.dialect, location };
    }

    fn make_camera(
        &mut self,
        kind: &str,
        p: &ParamSet,
        camera_from_world: glam::Mat4,
        loc: &str,
    ) -> Result<(), String> {
        let world_from_camera = camera_from_world.inverse();
        if !world_from_camera.is_finite() {
            return Err("Camera: the camera transform is singular".into());
        }
        if kind != "perspective" {
            self.warn(format!("{loc}: Camera \"{kind}\" not supported; using a perspective camera"));
        }
        let spec = [
            ("fov", Want::Num),
            ("screenwindow", Want::Nums),
            ("lensradius", Want::Num),
            ("focaldistance", Want::Num),
            ("frameaspectratio", Want::Num),
            ("shutteropen", Want::Num),
            ("shutterclose", Want::Num),
        ];
        params::check(p, &spec, "Camera", loc, &mut self.scene.warnings)?;
        let fov = p.float("fov").unwrap_or(90.0);
        if !(fov > 0.0 && fov < 180.0) {
            return Err(format!("Camera: fov {fov} must be between 0 and 180 degrees (exclusive)"));
        }
        let window = match p.numbers("screenwindow") {
            None => None,
            Some(v) if v.len() == 4 && v[0] < v[1] && v[2] < v[3] => Some(std::array::from_fn(|i| v[i] as f32)),
            Some(v) if v.len() == 4 => {
                return Err(format!(
                    "Camera: screenwindow [{} {} {} {}] is empty (xmin < xmax and ymin < ymax expected)",
                    v[0], v[1], v[2], v[3]
                ))
            }
            Some(v) => return Err(format!("Camera: screenwindow needs 4 numbers, found {}", v.len())),
        };
        let (lens_radius, focal_distance) = lens(p)?;
        let (open, close) = (p.float("shutteropen").unwrap_or(0.0), p.float("shutterclose").unwrap_or(1.0));
        if !(open.is_finite() && close.is_finite()) {
            return Err(format!("Camera: shutteropen {open} and shutterclose {close} must be finite"));
        }
        // pbrt-v4 swaps a shutter that closes before it opens.
        self.exposure.shutter_seconds = (close - open).abs();
        let cam = &mut self.scene.camera;
        cam.world_from_camera = world_from_camera;
        cam.fov_degrees = fov as f32;
        cam.screen_window = window;
        (cam.lens_radius, cam.focal_distance) = (lens_radius, focal_distance);
        Ok(())
    }

    /// `Film`: resolution, output name, a crop (`pixelbounds` wins over `cropwindow`) and the
    /// exposure: pbrt-v4's `iso` on its sensor films, any film's `scale` (pbrt-v3's `image`);
    /// the clamp of bright samples (v4's `maxcomponentvalue`, v3's `maxsampleluminance`).
    /// What the film would do to colour (a camera sensor's curves, white balance) is warned
    /// about and not applied.
    fn make_film(&mut self, kind: &str, p: &ParamSet, loc: &str) -> Result<(), String> {
        let spec = [
            ("xresolution", Want::Num),
            ("yresolution", Want::Num),
            ("filename", Want::Str),
            ("cropwindow", Want::Nums),
            ("pixelbounds", Want::Nums),
            ("iso", Want::Num),
            ("scale", Want::Num),
            ("sensor", Want::Str),
            ("whitebalance", Want::Num),
            ("maxcomponentvalue", Want::Num),
            ("maxsampleluminance", Want::Num),
            ("savefp16", Want::Bool),
            ("diagonal", Want::Num),
        ];
        params::check(p, &spec, "Film", loc, &mut self.scene.warnings)?;
        let sensor = matches!(kind, "rgb" | "gbuffer" | "spectral");
        let iso = p.float("iso").unwrap_or(100.0);
        if !(iso > 0.0 && iso.is_finite()) {
            return Err(format!("Film: iso {iso} must be a positive number"));
        }
        if p.float("iso").is_some() && !sensor {
            self.warn(format!(
                "{loc}: Film \"{kind}\": \"iso\" is read by pbrt-v4's films (rgb, gbuffer, spectral), ignored"
            ));
        }
        let scale = p.float("scale").unwrap_or(1.0);
        if !(scale >= 0.0 && scale.is_finite()) {
            return Err(format!("Film: scale {scale} must be a finite number >= 0"));
        }
        self.exposure = Exposure { iso, film_scale: scale, sensor, ..self.exposure };
        let sensor_name = p.string("sensor").unwrap_or("cie1931");
        if sensor_name != "cie1931" || p.float("whitebalance").is_some_and(|t| t != 0.0) {
            self.warn(format!(
                "{loc}: Film: the sensor \"{sensor_name}\" and white balance are not applied (colours as the CIE 1931 observer sees them, not balanced)"
            ));
        }
        let limit = |key: &str| -> Result<f32, String> {
            match p.float(key) {
                None => Ok(f32::INFINITY),
                Some(v) if v > 0.0 => Ok(v as f32),
                Some(v) => Err(format!("Film: {key} {v} must be a positive number")),
            }
        };
        let clamp =
            SampleClamp { max_component: limit("maxcomponentvalue")?, max_luminance: limit("maxsampleluminance")? };
        let size = |key: &str, default: u32| -> Result<u32, String> {
            match p.float(key) {
                None => Ok(default),
                Some(v) if v >= 1.0 => Ok(v as u32),
                Some(v) => Err(format!("Film: {key} {v} must be at least 1")),
            }
        };
        let (width, height) = (size("xresolution", 640)?, size("yresolution", 480)?);
        let four = |key: &str| -> Result<Option<[f64; 4]>, String> {
            match p.numbers(key) {
                None => Ok(None),
                Some(&[a, b, c, d]) => Ok(Some([a, b, c, d])),
                Some(v) => Err(format!("Film: {key} needs 4 values [x0 x1 y0 y1], got {}", v.len())),
            }
        };
        let crop = match (four("cropwindow")?, four("pixelbounds")?) {
            (_, Some(b)) => Some(CropRequest::Pixels(b)),
            (Some(w), None) => Some(CropRequest::Window(w)),
            (None, None) => None,
        };
        let film = &mut self.scene.film;
        film.width = width;
        film.height = height;
        film.filename = p.string("filename").map(str::to_string);
        film.crop = crop;
        film.clamp = clamp;
        Ok(())
    }

    /// The filter of a `PixelFilter` directive: radii from pbrt-v4's `xradius`/`yradius` or
    /// pbrt-v2/v3's `xwidth`/`ywidth` (the same half-widths), the Gaussian's width from v4's
    /// `sigma` or v3's `alpha` (e^(−αx²), so σ = 1/√(2α)). Defaults as pbrt's: box ½; triangle
    /// 2; gaussian radius 1.5 and σ ½ in v4, radius 2 and α 2 (σ ½) before (the version is
    /// known once the whole file is read: [`SceneBuilder::finish`]).
    fn make_pixel_filter(&mut self, kind: &str, p: &ParamSet, loc: &str) -> Result<(), String> {
        let what = format!("PixelFilter \"{}\"", crate::scene::clip(kind.as_bytes()));
        // The Gaussian's default radius is v3's here; `finish` gives it v4's in a v4 file.
        let default_radius = match kind {
            "box" => 0.5,
            "triangle" | "gaussian" | "mitchell" => 2.0,
            "sinc" => 4.0,
            _ => {
                self.scene.warnings.push(format!("{loc}: {what}: irrgrad filters with a box"));
                self.scene.film.filter = FilterDesc::default();
                return Ok(());
            }
        };
        let mut spec =
            vec![("xradius", Want::Num), ("yradius", Want::Num), ("xwidth", Want::Num), ("ywidth", Want::Num)];
        match kind {
            "gaussian" => spec.extend([("sigma", Want::Num), ("alpha", Want::Num)]),
            "mitchell" => spec.extend([("B", Want::Num), ("C", Want::Num)]),
            "sinc" => spec.push(("tau", Want::Num)),
            _ => {}
        }
        params::check(p, &spec, &what, loc, &mut self.scene.warnings)?;
        let positive = |key: &str, default: f64| -> Result<f32, String> {
            match p.float(key) {
                None => Ok(default as f32),
                Some(v) if (1e-3..=1e4).contains(&v) => Ok(v as f32),
                Some(v) => Err(format!("{what}: {key} {v} must be in [0.001, 10000]")),
            }
        };
        let radius = |v4: &str, v3: &str| -> Result<f32, String> {
            match p.float(v4) {
                Some(_) => positive(v4, default_radius),
                None => positive(v3, default_radius),
            }
        };
        let radius = glam::Vec2::new(radius("xradius", "xwidth")?, radius("yradius", "ywidth")?);
        let defaulted = |v4: &str, v3: &str| p.float(v4).is_none() && p.float(v3).is_none();
        self.gaussian_default_radius = if kind == "gaussian" {
            (defaulted("xradius", "xwidth"), defaulted("yradius", "ywidth"))
        } else {
            (false, false)
        };
        // Mitchell's B and C: any finite values (1/3 each unless given; pbrt takes them as they are).
        let cubic = |key: &str| -> Result<f32, String> {
            match p.float(key) {
                None => Ok(1.0 / 3.0),
                Some(v) if v.is_finite() && v.abs() <= 1e4 => Ok(v as f32),
                Some(v) => Err(format!("{what}: {key} {v} must be finite, within ±10000")),
            }
        };
        self.scene.film.filter = match kind {
            "box" => FilterDesc::Box { radius },
            "triangle" => FilterDesc::Tent { radius },
            "mitchell" => FilterDesc::Mitchell { radius, b: cubic("B")?, c: cubic("C")? },
            "sinc" => FilterDesc::LanczosSinc { radius, tau: positive("tau", 3.0)? },
            _ => {
                let sigma = match p.float("sigma") {
                    Some(_) => positive("sigma", 0.5)?,
                    None => (1.0 / (2.0 * positive("alpha", 2.0)? as f64).sqrt()) as f32,
                };
                FilterDesc::Gaussian { radius, sigma }
            }
        };
        // Samples are weighted by the filter's sign over ∫f/∫|f| (`crate::pixel_filter`): lobes
        // that (nearly) cancel the rest leave nothing to normalise by.
        let ratio = crate::pixel_filter::PixelFilter::new(&self.scene.film.filter).mass_ratio();
        if !(0.999..=1000.0).contains(&ratio) {
            return Err(format!(
                "{what}: its negative lobes nearly cancel its mass (∫|f| / ∫f = {ratio}, at most 1000)"
            ));
        }
        Ok(())
    }

    /// `Sampler`: only `pixelsamples` is read (`--sampler` chooses the numbers).
    fn make_sampler(&mut self, p: &ParamSet) -> Result<(), String> {
        params::check_types(p, &[("pixelsamples", Want::Num)], "Sampler")?;
        self.scene.pixel_samples = match p.float("pixelsamples") {
            None => None,
            Some(v) if v >= 1.0 => Some(v as u32),
            Some(v) => return Err(format!("Sampler: pixelsamples {v} must be at least 1")),
        };
        Ok(())
    }
}
