//! The irradiance cache's settings, each declared once with its flag, scene key, default and
//! range (see [`irrgrad_math::settings`]). Sections (§) refer to `docs/irradiance-caching.md`.
use super::order::{OrderKind, PrepassOrder};
use irrgrad_math::declare_settings;
use irrgrad_math::settings::{Choice, Kind, Parameters, SettingError, Spec};

/// Whether the whole frame's irradiance comes from bounce rays instead of records (§3.11).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameFallback {
    /// As the frame's forecast predicts.
    Auto,
    On,
    Off,
}

impl Choice for FrameFallback {
    const NAMES: &'static [&'static str] = &["auto", "on", "off"];
    const VARIANTS: &'static [Self] = &[FrameFallback::Auto, FrameFallback::On, FrameFallback::Off];
}

/// How gather directions are chosen (§1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Hemisphere {
    /// Ward & Heckbert's M×N cosine-weighted strata (needed for gradients).
    Stratified,
    /// Unstratified cosine-weighted directions (comparison arm; no gradients).
    Cosine,
}

impl Choice for Hemisphere {
    const NAMES: &'static [&'static str] = &["stratified", "cosine"];
    const VARIANTS: &'static [Self] = &[Hemisphere::Stratified, Hemisphere::Cosine];
}

/// Which gradient terms the interpolation uses (§2.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Gradients {
    None,
    Rotation,
    Translation,
    Both,
}

impl Choice for Gradients {
    const NAMES: &'static [&'static str] = &["none", "rotation", "translation", "both"];
    const VARIANTS: &'static [Self] = &[Gradients::None, Gradients::Rotation, Gradients::Translation, Gradients::Both];
}

impl Gradients {
    pub fn rotation(self) -> bool {
        matches!(self, Gradients::Rotation | Gradients::Both)
    }
    pub fn translation(self) -> bool {
        matches!(self, Gradients::Translation | Gradients::Both)
    }
}

/// The raw record radius R_i before clamping (§1.3, §3.2.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RadiusMode {
    /// Harmonic mean of the gather distances (Ward 1988).
    Harmonic,
    /// Minimum distance over rays more than 10° above the tangent plane (Tabellion & Lamorlette 2004).
    MinDistance,
}

impl Choice for RadiusMode {
    const NAMES: &'static [&'static str] = &["harmonic", "min-distance"];
    const VARIANTS: &'static [Self] = &[RadiusMode::Harmonic, RadiusMode::MinDistance];
}

/// How record radii are made (§3.2, §3.7).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorControl {
    /// Ward's split sphere: harmonic-mean distance, gradient limit, clamps, neighbour clamping.
    Ward,
    /// Schwarzhaupt et al. 2012: elliptical radii from the irradiance Hessian of the gather.
    Hessian,
}

impl Choice for ErrorControl {
    const NAMES: &'static [&'static str] = &["ward", "hessian"];
    const VARIANTS: &'static [Self] = &[ErrorControl::Ward, ErrorControl::Hessian];
}

const fn float(min: f64, max: f64, min_open: bool) -> Kind {
    Kind::Float { min, max, min_open }
}

declare_settings! {
    /// Settings of the irradiance cache: what the records are and how lookups use them.
    pub struct CacheSettings {
        /// Ward's error threshold a: record i is used where w_i > 1/a (§3.1).
        max_error: f32 = Spec {
            name: "error", scene_keys: &["maxerror"], kind: float(0.0, 10.0, true), default: "0.1",
            value_name: "A", help: "Error threshold a: record i is used where its Ward weight exceeds 1/a",
            binds_cache: true,
        },
        /// Gather rays per record (M·N ≈ this with N ≈ πM, §1.1). 1024 with 192 adaptive rays
        /// and an 8-pixel minimum spacing: on the write-up scene at 512² the error is gather
        /// noise, so fewer records with more rays each beat many noisy ones (§3.2.8).
        gather_rays: u32 = Spec {
            name: "gather-rays", scene_keys: &["nsamples"], kind: Kind::Count { min: 4, max: 1 << 24 },
            default: "1024", value_name: "N", help: "Gather rays per record, M·N with N ≈ πM", binds_cache: true,
        },
        /// Adaptive extra samples per record after the first M×N pass, spread over the strata whose
        /// neighbours differ most (Radiance's `-as`, §1.4); 0 = off. Adaptive rays beat the same
        /// rays spent on more strata (§3.2.7); 192 with 1024 strata rays is the best point of
        /// the sweep in §3.2.8.
        adaptive_rays: u32 = Spec {
            name: "adaptive-rays", scene_keys: &["adaptivesamples"], kind: Kind::Count { min: 0, max: 1 << 24 },
            default: "192", value_name: "N",
            help: "Extra gather rays per record for the strata whose neighbours differ most (Radiance's -as)",
            binds_cache: true,
        },
        hemisphere: Hemisphere = Spec {
            name: "hemisphere", scene_keys: &["hemisphere"], kind: Kind::Choice(Hemisphere::NAMES),
            default: "stratified", value_name: "KIND",
            help: "Hemisphere sampling; cosine has no strata and turns gradients off", binds_cache: true,
        },
        /// Gradient terms used at lookup; none with a cosine hemisphere.
        gradients: Gradients = Spec {
            name: "gradients", scene_keys: &["gradients"], kind: Kind::Choice(Gradients::NAMES), default: "both",
            value_name: "TERMS", help: "Gradient terms used in interpolation", binds_cache: false,
        },
        /// Minimum validity radius a·R_i in pixel footprints (pbrt-v2 `minpixelspacing`; 8: on
        /// the write-up scene at 512² gather noise dominates, so the records a smaller spacing
        /// adds cost more than they bring, §3.2.8).
        min_pixel_spacing: f32 = Spec {
            name: "min-pixel-spacing", scene_keys: &["minpixelspacing"], kind: float(0.0, f64::INFINITY, false),
            default: "8", value_name: "PIXELS", help: "Minimum validity radius a·R in pixels", binds_cache: true,
        },
        /// Maximum validity radius a·R_i in pixel footprints (pbrt-v2 `maxpixelspacing`).
        max_pixel_spacing: f32 = Spec {
            name: "max-pixel-spacing", scene_keys: &["maxpixelspacing"], kind: float(0.0, f64::INFINITY, true),
            default: "15", value_name: "PIXELS", help: "Maximum validity radius a·R in pixels (inf = off)",
            binds_cache: true,
        },
        /// Minimum record radius R_i in world units (0 = off).
        min_radius: f32 = Spec {
            name: "min-radius", scene_keys: &["minradius"], kind: float(0.0, f64::MAX, false), default: "0",
            value_name: "WORLD", help: "Minimum record radius R in world units", binds_cache: true,
        },
        /// Maximum record radius R_i in world units; R_i never exceeds the scene diagonal.
        max_radius: f32 = Spec {
            name: "max-radius", scene_keys: &["maxradius"], kind: float(0.0, f64::INFINITY, true), default: "inf",
            value_name: "WORLD", help: "Maximum record radius R in world units; R never exceeds the scene diagonal",
            binds_cache: true,
        },
        /// Křivánek's neighbour clamping (§3.2.5).
        neighbour_clamp: bool = Spec {
            name: "neighbour-clamp", scene_keys: &["neighbourclamp", "neighborclamp"], kind: Kind::Switch,
            default: "on", value_name: "on|off", help: "Neighbour clamping of record radii", binds_cache: true,
        },
        /// Gradient limit R_i ≤ E/|∇_t E| per channel (§3.2.2).
        gradient_limit: bool = Spec {
            name: "gradient-limit", scene_keys: &["gradientlimit"], kind: Kind::Switch, default: "on",
            value_name: "on|off", help: "Limit R to E/|translational gradient|", binds_cache: true,
        },
        /// The gradient limit never takes R_raw below the minimum clamp (§3.2.2): where the clamp
        /// binds, the limit cannot shrink R and would only shrink ∇_t through the cap (§3.2.6).
        gradient_limit_floor: bool = Spec {
            name: "gradient-limit-floor", scene_keys: &["gradientlimitfloor"], kind: Kind::Switch, default: "on",
            value_name: "on|off", help: "The gradient limit never takes R below the minimum clamp",
            binds_cache: true,
        },
        /// Scale ∇_t by R_raw/R when a minimum clamp enlarged R (§3.2.6).
        gradient_cap: bool = Spec {
            name: "gradient-cap", scene_keys: &["gradientcap"], kind: Kind::Switch, default: "on",
            value_name: "on|off", help: "Scale the translational gradient down when a minimum clamp enlarged R",
            binds_cache: false,
        },
        /// The minimum spacing bounds the records whatever the normal test says (§3.8): a lookup
        /// that no record passes, with at least this many records within a·R_min of it (same
        /// hemisphere, not in front), blends those rather than gathering one more, so dense or
        /// tiny geometry cannot make a record per sample. 0 = off.
        spacing_bound: u32 = Spec {
            name: "spacing-bound", scene_keys: &["spacingbound"], kind: Kind::Count { min: 0, max: 1024 },
            default: "8", value_name: "N",
            help: "Records within the minimum spacing that stop a gather whatever the normal test says (0 = off)",
            binds_cache: false,
        },
        /// Gather rays of a record whose footprint is small where reuse is failing (§3.9): when
        /// a lookup misses although records lie within its minimum spacing, a pilot gather of this
        /// many rays measures the split-sphere radius R; where a·R is below `footprint-pixels`
        /// pixels, the record gets max(this, (rays + adaptive rays) · (a·R / pixels)²) rays in all
        /// (the pilot plus adaptive extras). 32 (with `footprint-pixels` 4): the dense-instances
        /// bench row traces 30 % fewer rays than at 64 (with 1 pixel) at the same error; 16 saves
        /// 6 % more there but moves the tiny terrain's mean indirect light by 1.2 % (32: 0.3 %). 0 = off.
        footprint_rays: u32 = Spec {
            name: "footprint-rays", scene_keys: &["footprintrays"], kind: Kind::Count { min: 0, max: 1 << 24 },
            default: "32", value_name: "N",
            help: "Rays of a record whose footprint is below --footprint-pixels where lookups fail: a pilot of N \
                   rays, extras in proportion to its footprint area (0 = off)",
            binds_cache: true,
        },
        /// Validity radius a·R, in pixels, below which a record gets fewer rays (§3.9): the
        /// full count is reached at this many pixels, so a record gets rays in proportion to the
        /// area it can serve up to that disc. 4 (with a 32-ray pilot): on the dense-instances row
        /// 2.3 M → 1.6 M traced rays at the same error; on the write-up scene (128², 1 spp, psr
        /// and scanline) 7–8 % fewer gather rays for 1 % more indirect MARE, the same relMSE
        /// (1 pixel and 64 rays before).
        footprint_pixels: f32 = Spec {
            name: "footprint-pixels", scene_keys: &["footprintpixels"], kind: float(0.0, f64::INFINITY, false),
            default: "4", value_name: "PIXELS",
            help: "Validity radius a·R in pixels below which a record gets fewer gather rays (--footprint-rays)",
            binds_cache: true,
        },
        /// Per-region fallback to direct gathering (§3.10): a miss where records are predicted
        /// not to be reused (its refused neighbours within the minimum spacing were all sub-pixel
        /// records, or its pixel's samples all disagree in normal) makes no record; its
        /// irradiance is estimated from this many bounce rays for that sample alone, the path
        /// tracer's transport. 2: on the dense-instances scene 1, 2 and 4 rays cost about the
        /// same, 1 raises its error by 9 %, 4 lowers it by 2 % (§3.10). A bounce frame (§3.11)
        /// takes at most this many a sample. 0 = off.
        fallback_rays: u32 = Spec {
            name: "fallback-rays", scene_keys: &["fallbackrays"], kind: Kind::Count { min: 0, max: 1 << 16 },
            default: "2", value_name: "N",
            help: "Where neighbouring records are refused and were all sub-pixel, a miss makes no record and \
                   estimates its irradiance from N bounce rays; a frame forecast to bounce rays takes 1 to N a \
                   sample, as its pilot finds most efficient (0 = off)",
            binds_cache: true,
        },
        /// The frame's forecast (§3.11): a pilot of a few pixels predicts the records' cost and
        /// the path tracer's at the cache's error; `auto` renders the frame's irradiance from
        /// `fallback-rays` bounce rays per sample, with no records, where records would cost
        /// more; `on` always does, `off` never (nor forecasts).
        frame_fallback: FrameFallback = Spec {
            name: "frame-fallback", scene_keys: &["framefallback"], kind: Kind::Choice(FrameFallback::NAMES),
            default: "auto", value_name: "MODE",
            help: "Whole frame from bounce rays instead of records: auto (where a pilot predicts records cost more \
                   than the path tracer at equal error), on, off",
            binds_cache: false,
        },
        /// Record radii from Ward's split sphere or from the irradiance Hessian (§3.7).
        error_control: ErrorControl = Spec {
            name: "error-control", scene_keys: &["errorcontrol"], kind: Kind::Choice(ErrorControl::NAMES),
            default: "hessian", value_name: "MODE",
            help: "Record radii: ward (split sphere + clamps) or hessian (elliptical, from the irradiance Hessian)",
            binds_cache: true,
        },
        radius: RadiusMode = Spec {
            name: "radius", scene_keys: &["radius"], kind: Kind::Choice(RadiusMode::NAMES), default: "harmonic",
            value_name: "MODE", help: "Record radius before clamping", binds_cache: true,
        },
        /// Diffuse bounces the cache's irradiance carries (gather rays see bounces − 1 more).
        /// pbrt-v2's `maxindirectdepth` N means the same: its gather paths take direct light at
        /// N vertices (`IrradianceCacheIntegrator::pathL`); its default there is 3, here 1.
        bounces: u32 = Spec {
            name: "bounces", scene_keys: &["bounces", "maxindirectdepth"], kind: Kind::Count { min: 1, max: 64 }, default: "1",
            value_name: "N", help: "Diffuse bounces carried by the cached irradiance (Radiance's -ab)",
            binds_cache: true,
        },
        /// Non-diffuse vertices (mirror, glass, metal) a camera ray follows to the diffuse
        /// surface whose cached irradiance it shows (pbrt-v2's `maxspeculardepth`).
        max_specular_depth: u32 = Spec {
            name: "max-specular-depth", scene_keys: &["maxspeculardepth"], kind: Kind::Count { min: 0, max: 64 },
            default: "5", value_name: "N",
            help: "Mirror, glass and metal hits a camera ray follows to the next diffuse surface",
            binds_cache: false,
        },
        /// Order in which pixels fill the cache (§4).
        order: OrderKind = Spec {
            name: "order", scene_keys: &["order"], kind: Kind::Choice(OrderKind::NAMES), default: "psr",
            value_name: "ORDER",
            help: "Order in which pixels fill the cache; every order gives the same image for any thread count \
                   (shared-* are unsynchronised benchmark arms)",
            binds_cache: false,
        },
        /// Pixel order of the prepass (order prepass only).
        prepass_order: PrepassOrder = Spec {
            name: "prepass-order", scene_keys: &["prepassorder"], kind: Kind::Choice(PrepassOrder::NAMES),
            default: "coarse-to-fine", value_name: "ORDER", help: "Pixel order of the prepass of --order prepass",
            binds_cache: false,
        },
        /// Threshold factor of the prepass's lookups: a_prepass = factor·a (§4.4).
        prepass_error_scale: f32 = Spec {
            name: "prepass-error-scale", scene_keys: &["prepasserrorscale"], kind: float(0.0, 4.0, true),
            default: "0.75", value_name: "FACTOR", help: "Threshold factor of the prepass, a_prepass = factor·a",
            binds_cache: false,
        },
        /// Pixel selection for the psr order (Akimoto, Mase & Suenaga 1991): a pixel whose
        /// already-shaded neighbours at its level hit the same surface, agree within
        /// `pixel-tolerance` and whose own primary ray hits that surface too is interpolated
        /// from them instead of shaded.
        pixel_selection: bool = Spec {
            name: "pixel-selection", scene_keys: &["pixelselection"], kind: Kind::Switch, default: "off",
            value_name: "on|off",
            help: "psr order: interpolate pixels whose coarser neighbours agree (pixel-selected ray tracing)",
            binds_cache: false,
        },
        /// Largest relative luminance deviation of the neighbours from their mean for pixel
        /// selection (Radiance's `rpict -pt` plays the same role).
        pixel_tolerance: f32 = Spec {
            name: "pixel-tolerance", scene_keys: &["pixeltolerance"], kind: float(0.0, 1.0, false), default: "0.05",
            value_name: "T", help: "Pixel selection: relative luminance tolerance of the neighbours", binds_cache: false,
        },
        /// Interpolate between records. Off: every lookup misses and each camera sample gathers
        /// its own record, used for that sample only (the no-interpolation reference of §6.3 item 1,
        /// under which every order gives the same image).
        interpolate: bool = Spec {
            name: "interpolate", scene_keys: &["interpolate"], kind: Kind::Switch, default: "on",
            value_name: "on|off", help: "Interpolate between records (off: every camera sample gathers its own)",
            binds_cache: false,
        },
    }
}

impl CacheSettings {
    /// The spec of the setting called `name` (a name from [`CacheSettings::SPECS`]).
    pub fn spec(name: &str) -> &'static Spec {
        Self::SPECS.iter().find(|s| s.name == name).expect("a cache setting of that name")
    }

    /// Settings from `params`, checked; with a cosine hemisphere the gradients are turned off
    /// and the returned warning says so.
    pub fn read(params: &Parameters) -> Result<(CacheSettings, Option<String>), SettingError> {
        let mut s = CacheSettings::from_parameters(params)?;
        s.validate()?;
        let mut warning = None;
        if s.hemisphere == Hemisphere::Cosine && s.gradients != Gradients::None {
            warning = Some("cosine hemisphere sampling has no strata: interpolating without gradients".to_string());
            s.gradients = Gradients::None;
        }
        Ok((s, warning))
    }

    /// Checks each setting's range and the pairs that must be ordered; the message names the
    /// offending setting.
    pub fn validate(&self) -> Result<(), SettingError> {
        let mut result = Ok(());
        self.for_each_setting(|spec, text| {
            if result.is_ok() {
                result = spec.check(&text);
            }
        });
        result?;
        let pair = |name: &str, lo: f32, hi: f32| {
            if lo > hi {
                return Err(SettingError {
                    origin: format!("--min-{name}"),
                    message: format!("must not exceed --max-{name} ({lo} > {hi})"),
                });
            }
            Ok(())
        };
        pair("pixel-spacing", self.min_pixel_spacing, self.max_pixel_spacing)?;
        pair("radius", self.min_radius, self.max_radius)
    }

    /// The fill order these settings select.
    pub fn fill_order(&self) -> Box<dyn super::order::FillOrder> {
        self.order.with_prepass(self.prepass_order, self.prepass_error_scale)
    }

    /// The gradient terms actually used (none with a cosine hemisphere).
    pub fn effective_gradients(&self) -> Gradients {
        match self.hemisphere {
            Hemisphere::Cosine => Gradients::None,
            Hemisphere::Stratified => self.gradients,
        }
    }

    /// `(name, value)` of every setting whose change makes a record wrong: what cache files
    /// are bound to.
    pub fn binding(&self) -> Vec<(String, String)> {
        let mut out = Vec::new();
        self.for_each_setting(|spec, text| {
            if spec.binds_cache {
                out.push((spec.name.to_string(), text));
            }
        });
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_match_their_specs_and_validate() {
        let s = CacheSettings::default();
        assert_eq!((s.max_error, s.gather_rays, s.bounces, s.adaptive_rays), (0.1, 1024, 1, 192));
        assert_eq!((s.min_pixel_spacing, s.max_pixel_spacing, s.max_radius), (8.0, 15.0, f32::INFINITY));
        assert_eq!((s.order, s.prepass_error_scale), (OrderKind::Psr, 0.75));
        assert!(s.validate().is_ok());
        s.for_each_setting(|spec, text| {
            let parsed = CacheSettings::from_parameters(&Parameters::flags(&[(spec.name.into(), text.clone())]));
            assert_eq!(parsed.as_ref(), Ok(&s), "{} = {text} does not read back", spec.name);
        });
    }

    #[test]
    fn out_of_range_and_unordered_settings_are_refused() {
        let mut s = CacheSettings { gather_rays: 2, ..Default::default() };
        assert!(s.validate().unwrap_err().to_string().starts_with("--gather-rays"));
        s.gather_rays = 512;
        s.min_radius = 2.0;
        s.max_radius = 1.0;
        assert!(s.validate().unwrap_err().to_string().starts_with("--min-radius"));
        let flags = [("hemisphere".to_string(), "cosine".to_string())];
        let (s, warning) = CacheSettings::read(&Parameters::flags(&flags)).unwrap();
        assert_eq!((s.gradients, warning.is_some()), (Gradients::None, true));
    }

    #[test]
    fn the_binding_changes_with_binding_settings_only() {
        let a = CacheSettings::default();
        // The fill order decides where records go, not what they hold.
        let b =
            CacheSettings { gradients: Gradients::None, interpolate: false, order: OrderKind::Scanline, ..a.clone() };
        let c = CacheSettings { gather_rays: 256, ..a.clone() };
        assert_eq!(a.binding(), b.binding());
        assert_ne!(a.binding(), c.binding());
        assert!(a.binding().iter().any(|(k, v)| k == "gather-rays" && v == "1024"));
    }
}
