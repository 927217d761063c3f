//! The `irrgrad` command line and the lab, above the renderer (`irrgrad`).
//!
//! [`app`] holds the `render`, `info` and `convert` commands the binary calls; [`compare`] and
//! [`mod@bench`] are the side-by-side studies, with the peer renderers in [`peers`]; [`farm`]
//! splits a render into steps for a cluster; [`procedural`] makes the terrain meshes of the
//! benchmark; [`fuzzing`] holds the fuzz targets' entry points; [`dirs`] says where the lab finds
//! its scenes. Argument parsing (clap) lives only in the binary.
#![forbid(unsafe_code)]

pub mod app;
pub mod bench;
pub mod compare;
pub mod dirs;
pub mod farm;
pub mod fuzzing;
pub mod peers;
pub mod procedural;
