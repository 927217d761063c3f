//! Ward's irradiance cache with Ward & Heckbert gradients (stub; being written).

/// Settings of the irradiance cache (stub).
#[derive(Clone, Debug, Default)]
pub struct CacheSettings {}
