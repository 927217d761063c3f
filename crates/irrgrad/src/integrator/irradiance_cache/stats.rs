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
    /// Thread-seconds spent on gathers (tracing and making records; a gather split over
    /// several threads counts each thread's share).
    pub gather_seconds: f64,
    /// Gather rays traced (shadow rays included) per thread-second of gathering, in millions.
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
    /// Thread-seconds of the lookups (the gathers they start not included).
    pub lookup_seconds: f64,
    pub camera_seconds: f64,
    pub mean_record_radius: f64,
    /// Pixels interpolated by pixel selection instead of shaded (psr with selection only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub selected_pixels: Option<u64>,
    /// The frame's forecast and its decision (§3.11; absent when none was made).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub forecast: Option<super::forecast::Forecast>,
    /// How busy the render threads were, per phase (absent for a farm's assembled frame).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub utilisation: Option<Utilisation>,
}

/// Wall-clock time and busy thread time of one phase of a cache render, summed over the
/// phase's occurrences (every chunk and round of every pass). Where phases overlap (the blocks
/// of a snapshot pass run side by side, each through its own camera samples, lookups and
/// gathers), the section's wall is shared among its phases in proportion to their busy time:
/// the shares add up to the section's wall, and each phase reads the section's busy fraction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct PhaseTime {
    pub wall_seconds: f64,
    /// Thread-seconds the render threads spent working in the phase (waiting not counted).
    pub busy_thread_seconds: f64,
    /// busy thread-seconds ÷ (threads × wall seconds): 1 when every thread worked throughout
    /// (the busy spans time leaf work only, so they never overlap on a thread).
    pub busy_fraction: f64,
}

impl PhaseTime {
    fn new(PhaseSum { wall, busy }: PhaseSum, threads: usize) -> PhaseTime {
        let capacity = threads.max(1) as f64 * wall;
        PhaseTime {
            wall_seconds: wall,
            busy_thread_seconds: busy,
            busy_fraction: if capacity > 0.0 { busy / capacity } else { 0.0 },
        }
    }
}

/// The busy fraction of the render threads (busy thread-seconds ÷ threads × wall) per phase:
/// camera rays (the edge mask's corner rays included) and direct light, lookups, gathers, and
/// `other`: the rest, counted as one thread (frame set-up, merges, joining the blocks' results,
/// files). `render` is the whole render: all busy thread-seconds ÷ (threads × its wall).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Utilisation {
    pub threads: usize,
    pub camera: PhaseTime,
    pub lookups: PhaseTime,
    pub gathers: PhaseTime,
    pub other: PhaseTime,
    pub render: PhaseTime,
}

/// Wall and busy thread seconds of one phase, as the passes add them up.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseSum {
    pub wall: f64,
    pub busy: f64,
}

impl PhaseSum {
    pub fn add(&mut self, wall: f64, busy: f64) {
        self.wall += wall;
        self.busy += busy;
    }
}

/// The phases' sums of a render's passes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseSums {
    pub camera: PhaseSum,
    pub lookups: PhaseSum,
    pub gathers: PhaseSum,
}

impl PhaseSums {
    pub fn add(&mut self, o: &PhaseSums) {
        for (a, b) in [(&mut self.camera, o.camera), (&mut self.lookups, o.lookups), (&mut self.gathers, o.gathers)] {
            a.add(b.wall, b.busy);
        }
    }

    /// The utilisation of a render of `wall` seconds on `threads` threads: what the phases
    /// did not cover ran on one thread.
    pub fn utilisation(&self, threads: usize, wall: f64) -> Utilisation {
        let phases = self.camera.wall + self.lookups.wall + self.gathers.wall;
        let other = (wall - phases).max(0.0);
        let other = PhaseSum { wall: other, busy: other };
        let busy = self.camera.busy + self.lookups.busy + self.gathers.busy + other.busy;
        Utilisation {
            threads,
            camera: PhaseTime::new(self.camera, threads),
            lookups: PhaseTime::new(self.lookups, threads),
            gathers: PhaseTime::new(self.gathers, threads),
            other: PhaseTime::new(other, threads),
            render: PhaseTime::new(PhaseSum { wall, busy }, threads),
        }
    }
}

/// Whether a count is 0 (its `--stats` key is then left out).
fn is_zero(n: &u64) -> bool {
    *n == 0
}

/// A cache render with its figures typed ([`super::IrradianceCacheIntegrator::render_with_stats`]).
#[derive(Clone, Debug)]
pub struct CacheRender {
    /// The image and its cost; its `details` are empty (the figures are in `stats`).
    pub output: crate::integrator::RenderOutput,
    pub stats: CacheStats,
}

/// A cache render reads as its output (film, rays, time); its figures are `stats`.
impl std::ops::Deref for CacheRender {
    type Target = crate::integrator::RenderOutput;
    fn deref(&self) -> &crate::integrator::RenderOutput {
        &self.output
    }
}

impl CacheRender {
    /// The output with the figures as its `details`, as [`crate::integrator::Integrator::render`] returns it.
    pub fn into_output(self) -> crate::integrator::RenderOutput {
        let details = match serde_json::to_value(&self.stats) {
            Ok(serde_json::Value::Object(map)) => map,
            _ => Default::default(),
        };
        crate::integrator::RenderOutput { details, ..self.output }
    }
}
