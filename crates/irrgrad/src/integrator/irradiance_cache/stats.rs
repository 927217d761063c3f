//! What a cache render did: the typed `--stats` figures.
use serde::Serialize;

/// Per pass: pixels visited, whether it shades, gathers made and records added.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PassStats {
    pub pixels: usize,
    pub shade: bool,
    pub gathers: u64,
    pub records: usize,
}

/// What a cache render did (the `--stats` keys of the README).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct CacheStats {
    pub order: &'static str,
    /// The prepass's pixel order (order prepass only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub prepass_order: Option<String>,
    pub interpolate: bool,
    pub passes: usize,
    pub records_per_pass: Vec<PassStats>,
    pub prepass_visits: u64,
    pub shading_visits: u64,
    /// Samples of a reshade pass that missed the frozen cache.
    pub shading_misses: u64,
    pub reshaded_pixels: u64,
    /// Mean one-sidedness over pixels with contributing records (§6.3 item 4).
    pub mean_one_sidedness: f64,
    pub records: usize,
    pub records_created: usize,
    pub records_loaded: usize,
    /// M×N of the gather (0×N unstratified).
    pub strata: String,
    pub gather_rays: u64,
    pub gather_rays_traced: u64,
    pub gather_seconds: f64,
    pub gather_mrays_per_second: f64,
    /// Records gathered with fewer rays, their footprint below the minimum spacing (§3.9).
    pub footprint_reduced_records: u64,
    /// Pilot directions set aside where the footprint called for the full gather (§3.9; in
    /// `gather_rays`).
    pub footprint_pilot_rays: u64,
    /// Camera samples whose irradiance came from `fallback-rays` bounce rays instead of a record
    /// (§3.10; absent when none did).
    #[serde(skip_serializing_if = "is_zero")]
    pub fallback_samples: u64,
    /// The bounce directions of those estimates (not in `gather_rays`; absent when none).
    #[serde(skip_serializing_if = "is_zero")]
    pub fallback_rays: u64,
    /// Misses with no refused record that §3.9's crowding sign (many objects within 5 × 5
    /// pixels) sent to the pilot gather (absent when none).
    #[serde(skip_serializing_if = "is_zero")]
    pub crowded_misses: u64,
    pub lookups: u64,
    pub lookup_hit_rate: f64,
    /// Share of lookups that only the spacing bound answered (no record passed the error test;
    /// records within the minimum spacing were used instead of a gather, cache §3.8).
    pub bounded_lookup_rate: f64,
    /// Records per shaded pixel (records / pixels).
    pub records_per_pixel: f64,
    pub lookup_seconds: f64,
    pub camera_seconds: f64,
    pub mean_record_radius: f64,
    /// Pixels interpolated by pixel selection instead of shaded (psr with selection only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub selected_pixels: Option<u64>,
}

/// Whether a count is 0 (its `--stats` key is then left out).
fn is_zero(n: &u64) -> bool {
    *n == 0
}
