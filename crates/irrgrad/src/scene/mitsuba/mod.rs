//! Mitsuba 3 XML scenes → [`SceneDescription`] (world space), as Mitsuba 3's `scalar_rgb`
//! variant reads them.
//!
//! `xml` parses the text into elements with file:line (substitution, defaults and includes
//! done), `props` types an object's properties and tracks which were read; `build` (sensor,
//! film, integrator, emitters), `shape`, `bsdf` and `texture` (colours and textures) translate
//! them into scene entities in pbrt's vocabulary for the one builder (`crate::scene::build`),
//! which makes the description; `serialized` reads Mitsuba's compressed meshes, handed over in
//! bulk. Plugins and properties irrgrad does not render become warnings naming file:line;
//! malformed input is a [`SceneError::Syntax`] at its file:line. The mapping onto
//! irrgrad's materials, lights and integrators is in `docs/mitsuba-format.md`.
mod bsdf;
mod build;
mod props;
pub mod serialized;
mod shape;
mod texture;
pub mod xml;

use super::{normals::NormalOptions, SceneDescription, SceneError};
use std::path::Path;

/// A `-D NAME=VALUE` substitution: `$NAME` in the scene's attributes reads VALUE (it wins over
/// the scene's `<default>`).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Define {
    pub name: String,
    pub value: String,
}

impl Define {
    /// Reads `NAME=VALUE` (the name non-empty, of letters, digits and `_`).
    pub fn parse(text: &str) -> Result<Define, String> {
        let (name, value) = text.split_once('=').ok_or_else(|| format!("'{text}': NAME=VALUE expected"))?;
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(format!("'{name}': a name of letters, digits and '_' expected"));
        }
        Ok(Define { name: name.into(), value: value.into() })
    }
}

/// What Mitsuba calls lights, for the "no lights" message of [`check_renderable`].
pub const LIGHT_SOURCES: &str = "no <emitter>, no shape with an area <emitter>";

/// The cure that message names: an emitter in the file, or irrgrad's flag.
pub const LIGHT_CURE: &str =
    "add an <emitter> to the scene (<emitter type=\"constant\"/> is a uniform sky) or render with --environment R,G,B \
     (e.g. --environment 1,1,1)";

/// [`crate::scene::check_renderable`] with Mitsuba's names for lights and its cure.
pub fn check_renderable(desc: &SceneDescription) -> Result<(), SceneError> {
    super::check_renderable_or(desc, LIGHT_SOURCES, LIGHT_CURE)
}

/// Loads a Mitsuba 3 XML scene (gzipped or not) with `-D` substitutions; relative file names
/// resolve against the scene's folder. [`crate::scene::load`] also checks that it renders.
pub fn load_with(path: &Path, normals: &NormalOptions, defines: &[Define]) -> Result<SceneDescription, SceneError> {
    let bytes = super::read_input(path)?;
    parse_with(&bytes, path, normals, defines, true)
}

/// Parses scene bytes without touching any file: includes, meshes, bitmaps and spectrum files
/// are errors (the fuzzing entry point).
pub fn parse_bytes_no_files(bytes: &[u8], source: &Path) -> Result<SceneDescription, SceneError> {
    parse_with(bytes, source, &NormalOptions::default(), &[], false)
}

fn parse_with(
    bytes: &[u8],
    source: &Path,
    normals: &NormalOptions,
    defines: &[Define],
    files: bool,
) -> Result<SceneDescription, SceneError> {
    let doc = xml::parse(bytes, source, defines, files)?;
    let mut desc = build::build(&doc, source, normals, files)?;
    let mut inputs = vec![source.to_path_buf()];
    inputs.extend(doc.inputs);
    inputs.append(&mut desc.inputs);
    desc.inputs = inputs;
    Ok(desc)
}
