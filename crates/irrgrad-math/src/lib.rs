//! irrgrad's maths and utilities, below the renderer: nothing here names a scene, a world or
//! an integrator, so each module can be read and tested on its own.
//!
//! [`sampler`] (the random `Stream`, strata) and [`warp`] (hemispheres, triangles, frames) make
//! the numbers an estimator draws; [`transform`] builds pbrt's matrices; [`params`] holds
//! parameter lists as scene files give them and [`settings`] the settings declared once
//! ([`declare_settings!`]); [`fingerprint`] hashes values for cache files and references;
//! [`crop`] resolves crop windows, [`message`] clips tokens for one-line errors and
//! [`metrics`] measures images against a reference.
#![forbid(unsafe_code)]

pub mod crop;
pub mod fingerprint;
pub mod message;
pub mod metrics;
pub mod params;
pub mod sampler;
pub mod settings;
pub mod transform;
pub mod warp;
