//! What `compare` produced, as the report files (HTML, Markdown, CSV, JSON) describe it: each
//! arm's metrics and images, the reference and its own error, the run's settings.
use super::progressive::Sizing;
use super::reference::ReferenceOrigin;
use irrgrad_math::metrics::ErrorMetrics;
use serde::Serialize;
use std::path::PathBuf;

/// Where an arm's indirect-only buffer came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum IndirectSource {
    /// The film's `indirect` layer.
    Layer,
    /// Image − `direct` layer (integrators that have a direct layer but no indirect one).
    ImageMinusDirect,
    /// Neither layer (or the reference has no indirect buffer): no indirect metrics.
    Absent,
}

/// PNGs written for an arm, as file names inside the output folder.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ArmImages {
    /// The arm's film with its layers (for scripts).
    pub exr: String,
    pub preview: String,
    /// The integrator's record overlay (`show_records`), when it wrote one.
    pub records: Option<String>,
    /// Heat map of the relative error of the heat-map buffer (see [`CompareSummary::heat_buffer`]).
    pub heat: String,
    /// The per-pixel one-sidedness index (scale 0..1), when the film has that layer.
    pub one_sidedness: Option<String>,
}

/// Metrics and costs of one arm. Absent statistics are `None` (JSON null, "n/a" in tables).
#[derive(Clone, Debug, Serialize)]
pub struct ArmResult {
    pub label: String,
    pub slug: String,
    pub series: String,
    pub order: String,
    pub gradients: String,
    pub error: f32,
    pub records: Option<u64>,
    pub gather_rays: Option<u64>,
    pub lookups: Option<u64>,
    pub lookup_hit_rate: Option<f64>,
    /// §6.3 item 4: mean one-sidedness index (0 = interpolation, 1 = extrapolation).
    pub mean_one_sidedness: Option<f64>,
    /// Render wall time (the world is built once for all arms).
    pub seconds: f64,
    pub rays: u64,
    pub full: ErrorMetrics,
    pub indirect: Option<ErrorMetrics>,
    pub indirect_source: IndirectSource,
    pub images: ArmImages,
}

/// The reference's own error beside the best arm's, in mean |rel| of the heat-map buffer.
#[derive(Clone, Debug, Serialize)]
pub struct ReferenceCheck {
    /// `indirect` or `full`.
    pub buffer: String,
    /// The reference's estimated error ([`super::reference::SelfError`]).
    pub estimate: f64,
    /// How the estimate was made, in words ([`super::reference::SelfError::method`]).
    pub method: String,
    /// The smallest error of any arm, and which arm.
    pub best_arm_error: f64,
    pub best_arm: String,
    /// estimate / best_arm_error.
    pub ratio: f64,
    /// ratio ≤ [`super::TRUSTWORTHY_RATIO`].
    pub trustworthy: bool,
}

/// The reference as the report describes it.
#[derive(Clone, Debug, Serialize)]
pub struct ReferenceInfo {
    /// `bruteforce`, `path` or `file`.
    pub kind: String,
    /// Brute force: bounce rays per camera sample (of every batch together).
    pub rays: Option<u32>,
    /// Its own error against the best arm's (`None` for a user file: unknown).
    pub check: Option<ReferenceCheck>,
    pub origin: ReferenceOrigin,
    /// True when this run reused the cached reference.
    pub cached: bool,
    pub path: String,
    pub spp: Option<u32>,
    pub max_bounces: Option<u32>,
    /// Render time of this run (0 when cached).
    pub seconds: Option<f64>,
    /// How a reference sized to the arms was sized (`None`: a fixed size or a user file).
    pub sizing: Option<Sizing>,
    pub has_indirect: bool,
    pub preview: String,
    pub indirect_preview: Option<String>,
}

/// Everything `compare` produced.
#[derive(Clone, Debug, Serialize)]
pub struct CompareSummary {
    pub scene: String,
    pub resolution: [u32; 2],
    pub spp: u32,
    pub bounces: u32,
    pub gather_rays: u32,
    pub threads: usize,
    pub sweep: bool,
    pub world_build_seconds: f64,
    pub reference: ReferenceInfo,
    /// `indirect` or `full`: which buffer the heat maps and the chart use.
    pub heat_buffer: String,
    /// Relative error shown as white in every heat map (99th percentile over all arms).
    pub heat_scale: f32,
    pub arms: Vec<ArmResult>,
    pub notes: Vec<String>,
    #[serde(skip)]
    pub files: ReportFiles,
}

/// The report files written.
#[derive(Clone, Debug, Default)]
pub struct ReportFiles {
    pub html: PathBuf,
    pub markdown: PathBuf,
    pub csv: PathBuf,
    pub json: PathBuf,
}
