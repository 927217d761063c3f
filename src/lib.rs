//! irrgrad: an offline renderer on Embree for large mesh scenes and irradiance-caching studies.
//!
//! Data flows one way: scene file → [`scene::SceneDescription`] → [`world::World`] (Embree
//! scene, materials, lights) → [`integrator`] (with the [`cache`]) → [`film::Film`] → EXR/PNG. Pixel
//! scheduling lives in [`exec`], apart from what is integrated; settings are declared once in
//! [`settings`]. [`app`] holds the commands the binary calls; [`compare`] and [`mod@bench`] are
//! the side-by-side studies.
#![deny(unsafe_code)]

pub mod app;
pub mod bench;
pub mod bsdf;
pub mod cache;
pub mod camera;
pub mod compare;
pub mod crop;
#[allow(unsafe_code)]
pub mod embree;
pub mod environment;
pub mod exec;
pub mod farm;
pub mod film;
pub mod fingerprint;
pub mod fuzzing;
pub mod integrator;
pub mod light;
pub mod memory;
pub mod message;
pub mod metrics;
pub mod outfile;
pub mod params;
pub mod peers;
pub mod procedural;
pub mod sampler;
pub mod scene;
pub mod settings;
pub mod texture;
pub mod tile;
pub mod transform;
pub mod warp;
pub mod world;
