//! What only the irradiance cache integrator can fail at; the general [`IntegratorError`]
//! wraps it in one variant.
use crate::cache::CacheError;
#[cfg(doc)]
use crate::integrator::IntegratorError;

/// Why the irradiance cache could not start from its files, run its fill order, or split and
/// put together a farm render.
#[derive(Debug, thiserror::Error)]
pub enum CacheIntegratorError {
    /// A cache file (`cache_in`, a farm step's cache) that does not decode for this render.
    #[error(transparent)]
    CacheFile(#[from] CacheError),
    #[error("{path}: cannot read the cache file: {source}")]
    CacheRead { path: String, source: std::io::Error },
    /// A fill order whose passes do not shade every pixel once.
    #[error("fill order {order}: {message}")]
    FillOrder { order: &'static str, message: String },
    /// A render `irrgrad farm` cannot split, or a farm file that is not what it should be.
    #[error("{0}")]
    Farm(String),
}
