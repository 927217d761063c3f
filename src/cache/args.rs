//! Command-line flags of the irradiance cache, merged with the scene file's integrator
//! parameters (flags win). Scene parameter names are given in brackets.
use super::{CacheSettings, Gradients, Hemisphere, RadiusMode};
use crate::scene::IntegratorDesc;
use std::path::PathBuf;

/// `on` / `off` for a switchable feature.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Switch {
    On,
    Off,
}

impl Switch {
    pub fn on(self) -> bool {
        self == Switch::On
    }
}

/// Irradiance-cache flags (`#[command(flatten)]` into the render command).
#[derive(clap::Args, Clone, Debug, Default)]
pub struct CacheArgs {
    /// Error threshold a: record i is used where its Ward weight exceeds 1/a [scene: maxerror; default 0.1]
    #[arg(long = "error", value_name = "A")]
    pub error: Option<f32>,
    /// Gather rays per record, M·N with N ≈ πM [scene: nsamples; default 512]
    #[arg(long, value_name = "N")]
    pub gather_rays: Option<u32>,
    /// Hemisphere sampling; cosine turns gradients off [scene: hemisphere; default stratified]
    #[arg(long, value_enum)]
    pub hemisphere: Option<Hemisphere>,
    /// Gradient terms used in interpolation [scene: gradients; default both]
    #[arg(long, value_enum)]
    pub gradients: Option<Gradients>,
    /// Minimum validity radius a·R in pixels [scene: minpixelspacing; default 4]
    #[arg(long, value_name = "PIXELS")]
    pub min_pixel_spacing: Option<f32>,
    /// Maximum validity radius a·R in pixels (inf = off) [scene: maxpixelspacing; default 15]
    #[arg(long, value_name = "PIXELS")]
    pub max_pixel_spacing: Option<f32>,
    /// Minimum record radius R in world units [scene: minradius; default 0]
    #[arg(long, value_name = "WORLD")]
    pub min_radius: Option<f32>,
    /// Maximum record radius R in world units; R never exceeds the scene diagonal [scene: maxradius; default inf]
    #[arg(long, value_name = "WORLD")]
    pub max_radius: Option<f32>,
    /// Neighbour clamping of record radii [scene: neighbourclamp; default on]
    #[arg(long, value_enum)]
    pub neighbour_clamp: Option<Switch>,
    /// Limit R to E/|translational gradient| [scene: gradientlimit; default on]
    #[arg(long, value_enum)]
    pub gradient_limit: Option<Switch>,
    /// Scale the translational gradient down when a minimum clamp enlarged R [scene: gradientcap; default on]
    #[arg(long, value_enum)]
    pub gradient_cap: Option<Switch>,
    /// Record radius before clamping [scene: radius; default harmonic]
    #[arg(long, value_enum)]
    pub radius: Option<RadiusMode>,
    /// Diffuse bounces carried by the cached irradiance [scene: bounces; default 1]
    #[arg(long, value_name = "N")]
    pub bounces: Option<u32>,
    /// Order in which pixels fill the cache; scanline looks up on one thread (its gathers use all
    /// threads), prepass/psr/random use all threads; all give the same image for any thread count
    /// [scene: order; default scanline]
    #[arg(long, value_enum)]
    pub order: Option<super::order::OrderKind>,
    /// Pixel order of the prepass of --order prepass [scene: prepassorder; default coarse-to-fine]
    #[arg(long, value_enum)]
    pub prepass_order: Option<super::order::PrepassOrder>,
    /// Threshold factor of the prepass, a_prepass = factor·a [default 0.75]
    #[arg(long, value_name = "FACTOR")]
    pub prepass_error_scale: Option<f32>,
    /// Do not interpolate: every camera sample gathers its own record (slow; a reference)
    #[arg(long)]
    pub no_interpolation: bool,
    /// Start from the records in this cache file
    #[arg(long, value_name = "FILE")]
    pub cache_in: Option<PathBuf>,
    /// Write every record to this cache file
    #[arg(long, value_name = "FILE")]
    pub cache_out: Option<PathBuf>,
    /// Write a PNG of the image with each record drawn as a red dot
    #[arg(long, value_name = "OUT.png")]
    pub show_records: Option<PathBuf>,
    /// Add the direct, indirect, irradiance, records and one_sidedness layers to the EXR
    #[arg(long)]
    pub aov: bool,
}

fn parse_enum<T: clap::ValueEnum>(what: &str, value: &str) -> Result<T, String> {
    T::from_str(value, true).map_err(|_| {
        let names: Vec<String> = T::value_variants()
            .iter()
            .filter_map(|v| v.to_possible_value())
            .map(|p| p.get_name().to_string())
            .collect();
        format!("{what}: unknown value \"{value}\" (expected one of {})", names.join(", "))
    })
}

fn positive_integer(what: &str, v: f64) -> Result<u32, String> {
    if v.fract() != 0.0 || v < 0.0 || v > u32::MAX as f64 {
        return Err(format!("{what}: expected a non-negative integer, got {v}"));
    }
    Ok(v as u32)
}

impl CacheArgs {
    /// Settings from the scene file's `Integrator "irradiancecache"` parameters (read only when
    /// the scene names that integrator) overridden by the flags given. Validates the result.
    /// With a cosine hemisphere and gradients requested, gradients are turned off and
    /// `warnings` says so.
    pub fn settings(&self, scene: &IntegratorDesc) -> Result<CacheSettings, String> {
        let mut s = CacheSettings::default();
        if scene.name.eq_ignore_ascii_case("irradiancecache") {
            let p = &scene.params;
            if let Some(v) = p.float("maxerror") {
                s.max_error = v as f32;
            }
            if let Some(v) = p.float("nsamples") {
                s.gather_rays = positive_integer("nsamples", v)?;
            }
            if let Some(v) = p.string("hemisphere") {
                s.hemisphere = parse_enum("hemisphere", v)?;
            }
            if let Some(v) = p.string("gradients") {
                s.gradients = parse_enum("gradients", v)?;
            }
            if let Some(v) = p.float("minpixelspacing") {
                s.min_pixel_spacing = v as f32;
            }
            if let Some(v) = p.float("maxpixelspacing") {
                s.max_pixel_spacing = v as f32;
            }
            if let Some(v) = p.float("minradius") {
                s.min_radius = v as f32;
            }
            if let Some(v) = p.float("maxradius") {
                s.max_radius = v as f32;
            }
            if let Some(v) = p.bool("neighbourclamp").or_else(|| p.bool("neighborclamp")) {
                s.neighbour_clamp = v;
            }
            if let Some(v) = p.bool("gradientlimit") {
                s.gradient_limit = v;
            }
            if let Some(v) = p.bool("gradientcap") {
                s.gradient_cap = v;
            }
            if let Some(v) = p.string("radius") {
                s.radius = parse_enum("radius", v)?;
            }
            if let Some(v) = p.string("order") {
                s.order = parse_enum("order", v)?;
            }
            if let Some(v) = p.string("prepassorder") {
                s.prepass_order = parse_enum("prepassorder", v)?;
            }
            if let Some(v) = p.float("bounces") {
                s.bounces = positive_integer("bounces", v)?;
            }
        }
        let gradients_asked = self.gradients.is_some();
        if let Some(v) = self.error {
            s.max_error = v;
        }
        if let Some(v) = self.gather_rays {
            s.gather_rays = v;
        }
        if let Some(v) = self.hemisphere {
            s.hemisphere = v;
        }
        if let Some(v) = self.gradients {
            s.gradients = v;
        }
        if let Some(v) = self.min_pixel_spacing {
            s.min_pixel_spacing = v;
        }
        if let Some(v) = self.max_pixel_spacing {
            s.max_pixel_spacing = v;
        }
        if let Some(v) = self.min_radius {
            s.min_radius = v;
        }
        if let Some(v) = self.max_radius {
            s.max_radius = v;
        }
        if let Some(v) = self.neighbour_clamp {
            s.neighbour_clamp = v.on();
        }
        if let Some(v) = self.gradient_limit {
            s.gradient_limit = v.on();
        }
        if let Some(v) = self.gradient_cap {
            s.gradient_cap = v.on();
        }
        if let Some(v) = self.radius {
            s.radius = v;
        }
        if let Some(v) = self.bounces {
            s.bounces = v;
        }
        if let Some(v) = self.order {
            s.order = v;
        }
        if let Some(v) = self.prepass_order {
            s.prepass_order = v;
        }
        if let Some(v) = self.prepass_error_scale {
            s.prepass_error_scale = v;
        }
        if self.no_interpolation {
            s.interpolate = false;
        }
        s.cache_in = self.cache_in.clone();
        s.cache_out = self.cache_out.clone();
        s.show_records = self.show_records.clone();
        s.aov = self.aov;
        if s.hemisphere == Hemisphere::Cosine && s.gradients != Gradients::None {
            let how = if gradients_asked { "--gradients is ignored" } else { "gradients are off" };
            s.warnings
                .push(format!("cosine hemisphere sampling has no strata: {how}, interpolating without gradients"));
            s.gradients = Gradients::None;
        }
        s.validate()?;
        Ok(s)
    }
}
