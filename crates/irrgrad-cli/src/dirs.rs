//! Where the lab (`bench`, the peers) finds its files: the shipped scenes (`scenes/`), the real
//! scenes nobody here wrote (`../shared/scenes/`) and its work folder (kept references, peer
//! renders, a Python environment for Radiance: `target/`). Each is a folder of the current
//! directory unless a flag of `bench` or the environment names another, so the binary holds no
//! path of the machine it was built on and runs from any checkout.
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The lab's folders.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Dirs {
    /// The shipped scenes: `--scenes`, else `IRRGRAD_SCENES`, else `scenes`.
    pub scenes: PathBuf,
    /// Scenes written elsewhere: `--shared-scenes`, else `IRRGRAD_SHARED_SCENES`, else
    /// `../shared/scenes`. A missing one skips the rows that need it.
    pub shared: PathBuf,
    /// Kept references and peer files: `--work-dir`, else `IRRGRAD_WORK_DIR`, else `target`.
    pub work: PathBuf,
}

impl Dirs {
    /// The folders of a repository checkout at `root`.
    pub fn at(root: &Path) -> Dirs {
        Dirs { scenes: root.join("scenes"), shared: root.join("../shared/scenes"), work: root.join("target") }
    }

    /// The environment's folders, else those of the current directory.
    pub fn from_env() -> Dirs {
        let var =
            |name: &str, default: &str| std::env::var_os(name).map_or_else(|| PathBuf::from(default), PathBuf::from);
        Dirs {
            scenes: var("IRRGRAD_SCENES", "scenes"),
            shared: var("IRRGRAD_SHARED_SCENES", "../shared/scenes"),
            work: var("IRRGRAD_WORK_DIR", "target"),
        }
    }

    /// The same folders as absolute paths (relative ones against the current directory), so
    /// that the peers, which run in their own folders, find the scenes too.
    pub fn absolute(self) -> Dirs {
        let abs = |p: PathBuf| std::path::absolute(&p).unwrap_or(p);
        Dirs { scenes: abs(self.scenes), shared: abs(self.shared), work: abs(self.work) }
    }

    /// One line when the shipped scenes are not there (the lab cannot run without them).
    pub fn check(&self) -> Result<(), String> {
        if self.scenes.join("writeup.pbrt").is_file() {
            return Ok(());
        }
        Err(format!(
            "no shipped scenes in {} (no writeup.pbrt): run from the repository root, or pass --scenes DIR or set IRRGRAD_SCENES",
            self.scenes.display()
        ))
    }
}

static DIRS: OnceLock<Dirs> = OnceLock::new();

/// Sets the folders of this process once, before the lab reads any (the binary from its flags,
/// the tests at the repository root). Setting the same folders again is allowed; others are an
/// error, because rows already made would have read the first ones.
pub fn init(dirs: Dirs) -> Result<&'static Dirs, String> {
    let dirs = dirs.absolute();
    let set = DIRS.get_or_init(|| dirs.clone());
    if *set == dirs {
        Ok(set)
    } else {
        Err(format!("the lab's folders are already {set:?}, not {dirs:?}"))
    }
}

/// The folders: those given to [`init`], else [`Dirs::from_env`].
pub fn get() -> &'static Dirs {
    DIRS.get_or_init(|| Dirs::from_env().absolute())
}

/// A shipped scene file, `name` under `scenes/`.
pub fn scene(name: &str) -> PathBuf {
    get().scenes.join(name)
}

/// A file of the shared scenes, `path` under `../shared/scenes/`.
pub fn shared_scene(path: &str) -> PathBuf {
    get().shared.join(path)
}

/// A folder or file of the work folder, `path` under `target/`.
pub fn work(path: &str) -> PathBuf {
    get().work.join(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_checkout_has_its_scenes_and_an_empty_folder_has_none() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        assert!(Dirs::at(&root).check().is_ok());
        let empty = std::env::temp_dir().join("irrgrad-no-scenes-here");
        let e = Dirs::at(&empty).check().unwrap_err();
        assert!(e.contains("--scenes DIR") && !e.contains('\n'), "{e}");
    }
}
