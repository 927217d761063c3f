//! irrgrad: an offline renderer on Embree for large mesh scenes and irradiance-caching studies.
//!
//! Data flows one way: scene file → [`scene::SceneDescription`] → [`world::World`] (Embree scene
//! + materials + lights) → integrator (+ irradiance cache) → [`film::Film`] → EXR/PNG.
pub mod app;
pub mod bench;
pub mod cache;
pub mod camera;
pub mod compare;
pub mod embree;
pub mod film;
pub mod integrator;
pub mod light;
pub mod metrics;
pub mod outfile;
pub mod procedural;
pub mod render;
pub mod sampler;
pub mod scene;
pub mod transform;
pub mod world;
