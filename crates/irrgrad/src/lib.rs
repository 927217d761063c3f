//! irrgrad: an offline renderer on Embree for large mesh scenes and irradiance-caching studies.
//!
//! Data flows one way: scene file → [`scene::SceneDescription`] → [`world::World`] (Embree
//! scene, materials, lights) → [`integrator`] (with the [`cache`]) → [`film::Film`] → EXR/PNG. Pixel
//! scheduling lives in [`exec`], apart from what is integrated; settings are declared once with
//! [`irrgrad_math::settings`]. The maths below the renderer is `irrgrad_math`; the commands and
//! the side-by-side studies are the `irrgrad-cli` package.
#![deny(unsafe_code)]

pub mod alpha;
pub mod bsdf;
pub mod cache;
pub mod camera;
#[allow(unsafe_code)]
pub mod embree;
pub mod environment;
pub mod exec;
pub mod film;
pub mod integrator;
pub mod light;
pub mod memory;
pub mod outfile;
pub mod pixel_filter;
pub mod sample_clamp;
pub mod scene;
pub mod spheres;
pub mod texture;
pub mod tile;
pub mod world;
