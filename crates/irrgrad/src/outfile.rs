//! Output files and standard streams, written so that a failure, a signal or an odd target never
//! destroys anything:
//!
//! - a regular file (or a name that does not exist yet) is written to a temporary file in the same
//!   folder (created exclusively, fsynced) and renamed into place, so readers see the old file or
//!   the whole new one; a signal removes the temporary file ([`install_signal_cleanup`]);
//! - a character or block device or a FIFO (`/dev/null`, `/dev/full`, a named pipe) is written
//!   through directly: renaming over it would replace the device node with a plain file;
//! - a directory or a socket is refused;
//! - a symbolic link is followed and its target written (created if it dangles), the link kept;
//! - [`check_outputs`] refuses, before any work, an output that is an input or that two flags name.
//!
//! Standard output goes through [`print_stdout`] and warnings through [`warn`], so a closed pipe or
//! a full disk gives an error (or silence) instead of a panic.
use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::os::unix::fs::{FileTypeExt, MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard};

/// Test hook: milliseconds to sleep between writing a temporary file and renaming it, so that the
/// tests can send a signal while a temporary file exists. Unset (the normal case): no sleep.
const SLOW_WRITE_ENV: &str = "IRRGRAD_TEST_SLOW_WRITE_MS";

/// The exit status for a closed standard output pipe: what a shell reports for a process ended by
/// SIGPIPE (128 + 13), the usual Unix behaviour of `… | head`.
pub const BROKEN_PIPE_EXIT: i32 = 141;

/// Errors while checking or writing outputs.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("cannot write {path}: {message}")]
    Write { path: String, message: String },
    #[error("cannot read {path}: {message}")]
    Read { path: String, message: String },
    #[error("{flag} names the input file {path}; refusing to overwrite an input")]
    OutputIsInput { flag: String, path: String },
    #[error("{first} and {second} name the same file {path}")]
    SameFile { first: String, second: String, path: String },
    #[error("{flag} writes {format}; name {article} .{ext} file{hint}")]
    Extension { flag: String, format: String, article: &'static str, ext: String, hint: String },
    /// `error` is kept (not as a source, so the message says it once) for [`is_broken_pipe`].
    #[error("cannot write to standard output: {message}")]
    Stdout { message: String, error: io::Error },
}

impl OutputError {
    fn write(path: &Path, message: impl Into<String>) -> OutputError {
        OutputError::Write { path: path.display().to_string(), message: message.into() }
    }
}

/// An I/O error's message without Rust's " (os error N)" suffix, for one-line messages.
pub fn io_message(e: &io::Error) -> String {
    strip_os_error(&e.to_string())
}

/// `message` without a trailing " (os error N)", as `io::Error` and the codecs wrapping it print.
fn strip_os_error(message: &str) -> String {
    match message.rfind(" (os error ") {
        Some(i) if message.ends_with(')') => message[..i].to_string(),
        _ => message.to_string(),
    }
}

/// The folder that holds `path` ("." for a bare name).
fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Whether `e` says the path is not there (also "not a directory": a file where a folder is
/// expected, which the folder check then names).
fn missing(e: &io::Error) -> bool {
    matches!(e.kind(), io::ErrorKind::NotFound | io::ErrorKind::NotADirectory)
}

/// Where a write to `path` lands: symbolic links followed, dangling ones too (so writing through
/// a dangling link creates its target, as a shell redirection would).
fn resolve(path: &Path) -> io::Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let target = fs::read_link(&p)?;
                p = if target.is_absolute() { target } else { parent_dir(&p).join(target) };
            }
            Ok(_) => return Ok(p),
            Err(e) if missing(&e) => return Ok(p),
            Err(e) => return Err(e),
        }
    }
    Err(io::Error::other("too many levels of symbolic links"))
}

/// How an output path is written.
enum Plan {
    /// Temporary file in `dir` renamed to `target`; `existing` is the file replaced, if any.
    Replace { target: PathBuf, dir: PathBuf, existing: Option<fs::Metadata> },
    /// A device or FIFO, opened and written directly.
    Through { target: PathBuf },
}

/// Decides how to write `path`, or says why it cannot be written (without touching anything).
fn plan(path: &Path) -> Result<Plan, OutputError> {
    let err = |m: String| OutputError::write(path, m);
    let target = resolve(path).map_err(|e| err(io_message(&e)))?;
    let existing = match fs::metadata(&target) {
        Ok(m) => Some(m),
        Err(e) if missing(&e) => None,
        Err(e) => return Err(err(io_message(&e))),
    };
    if let Some(m) = &existing {
        let t = m.file_type();
        if t.is_dir() {
            return Err(err("it is a directory".into()));
        }
        if t.is_socket() {
            return Err(err("it is a socket".into()));
        }
        if t.is_char_device() || t.is_block_device() || t.is_fifo() {
            return Ok(Plan::Through { target });
        }
        if !t.is_file() {
            return Err(err("it is not a regular file".into()));
        }
        if m.permissions().mode() & 0o222 == 0 {
            return Err(err("the file is read-only".into()));
        }
    }
    if target.file_name().is_none() {
        return Err(err("not a file name".into()));
    }
    let dir = parent_dir(&target);
    match fs::metadata(&dir) {
        Ok(m) if !m.is_dir() => return Err(err(format!("{} is not a folder", dir.display()))),
        Ok(m) if m.permissions().mode() & 0o222 == 0 => {
            return Err(err(format!("folder {} is read-only", dir.display())));
        }
        Ok(_) => {}
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            return Err(err(format!("folder {} does not exist", dir.display())));
        }
        Err(e) => return Err(err(format!("folder {}: {}", dir.display(), io_message(&e)))),
    }
    Ok(Plan::Replace { target, dir, existing })
}

/// Checks, without writing, that `path` can be written: its folder exists and is writable, and it
/// is not a directory, socket or read-only file.
fn check_writable(path: &Path) -> Result<(), OutputError> {
    plan(path).map(|_| ())
}

/// Temporary files being written now; [`install_signal_cleanup`] removes them on a signal.
static LIVE_TEMPS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// The registry, usable even if a thread panicked while holding it.
fn live_temps() -> MutexGuard<'static, Vec<PathBuf>> {
    LIVE_TEMPS.lock().unwrap_or_else(|e| e.into_inner())
}

/// Removes `tmp` from the registry.
fn unregister(temps: &mut Vec<PathBuf>, tmp: &Path) {
    temps.retain(|t| t != tmp);
}

/// Writes `path` by calling `write` on an open file, as the module doc describes: a temporary
/// file renamed into place for regular files, straight through for devices and FIFOs. On any
/// failure the temporary file is removed and `path` is left as it was.
pub fn write_with(path: &Path, write: impl FnOnce(&mut File) -> Result<(), String>) -> Result<(), OutputError> {
    let err = |m: String| OutputError::write(path, strip_os_error(&m));
    match plan(path)? {
        Plan::Through { target } => {
            let mut file = OpenOptions::new().write(true).open(&target).map_err(|e| err(e.to_string()))?;
            write(&mut file).map_err(err)?;
            file.flush().map_err(|e| err(e.to_string()))
        }
        Plan::Replace { target, dir, existing } => {
            let (tmp, mut file) = create_temp(&dir, &target).map_err(|e| err(e.to_string()))?;
            let result = (|| {
                if let Some(m) = &existing {
                    file.set_permissions(m.permissions()).map_err(|e| e.to_string())?;
                }
                write(&mut file)?;
                file.sync_all().map_err(|e| e.to_string())?;
                drop(file);
                if let Some(ms) = std::env::var(SLOW_WRITE_ENV).ok().and_then(|v| v.parse::<u64>().ok()) {
                    std::thread::sleep(std::time::Duration::from_millis(ms));
                }
                // Rename and unregister under the lock, so a signal sees the temp either before
                // (and removes it) or not at all.
                let mut temps = live_temps();
                let renamed = fs::rename(&tmp, &target).map_err(|e| e.to_string());
                if renamed.is_ok() {
                    unregister(&mut temps, &tmp);
                }
                renamed
            })();
            if let Err(m) = result {
                let mut temps = live_temps();
                let _ = fs::remove_file(&tmp);
                unregister(&mut temps, &tmp);
                return Err(err(m));
            }
            // Make the rename itself durable; a folder that cannot be synced is no error.
            let _ = File::open(&dir).and_then(|d| d.sync_all());
            Ok(())
        }
    }
}

/// Creates a fresh temporary file beside `target` (never an existing one: `create_new`) and
/// registers it for removal on a signal.
fn create_temp(dir: &Path, target: &Path) -> io::Result<(PathBuf, File)> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    loop {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{name}.tmp-{}-{n}", std::process::id()));
        // Registered before it exists, so no moment has an unregistered temp on disk.
        live_temps().push(tmp.clone());
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(file) => return Ok((tmp, file)),
            Err(e) => {
                unregister(&mut live_temps(), &tmp);
                if e.kind() != io::ErrorKind::AlreadyExists {
                    return Err(e);
                }
            }
        }
    }
}

/// Writes `bytes` to `path` (see [`write_with`]).
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    write_with(path, |f| f.write_all(bytes).map_err(|e| e.to_string()))
}

/// Installs SIGINT/SIGTERM handling: a thread waits for either, removes every temporary file
/// being written, and exits with 128 + the signal number (130, 143), as a shell reports a process
/// ended by that signal. Call once, early in `main`.
pub fn install_signal_cleanup() -> io::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
    std::thread::Builder::new().name("irrgrad-signals".into()).spawn(move || {
        if let Some(signal) = signals.forever().next() {
            // Held until exit, so no writer renames or registers a temp meanwhile.
            let temps = live_temps();
            for tmp in temps.iter() {
                let _ = fs::remove_file(tmp);
            }
            // A bare `_exit`: no C++ static destructors (Embree's) while render threads still run.
            signal_hook::low_level::exit(128 + signal);
        }
    })?;
    Ok(())
}

/// What identifies a file for the same-file checks; `None` for character devices, where two
/// outputs (`-o /dev/null --png /dev/null`) are harmless.
#[derive(PartialEq)]
enum Identity {
    Inode(u64, u64),
    Name(PathBuf),
}

fn identity(path: &Path) -> Option<Identity> {
    let target = resolve(path).unwrap_or_else(|_| path.to_path_buf());
    match fs::metadata(&target) {
        Ok(m) if m.file_type().is_char_device() => None,
        Ok(m) => Some(Identity::Inode(m.dev(), m.ino())),
        Err(_) => {
            let dir = parent_dir(&target);
            let dir = fs::canonicalize(&dir).unwrap_or(dir);
            Some(Identity::Name(target.file_name().map(|n| dir.join(n)).unwrap_or(target)))
        }
    }
}

/// Checks a command's outputs before any work: each can be written (`check_writable`), none is
/// one of `inputs` (same device and inode, links followed) and no two name the same file (same
/// inode, or for files not yet there the same canonical folder and name). `outputs` pairs the
/// flag that named each output with its path, for the message.
pub fn check_outputs(outputs: &[(&str, &Path)], inputs: &[PathBuf]) -> Result<(), OutputError> {
    for (flag, path) in outputs {
        check_writable(path).map_err(|e| match e {
            OutputError::Write { path, message } => OutputError::Write { path: format!("{path} ({flag})"), message },
            other => other,
        })?;
    }
    let inputs: Vec<Identity> = inputs.iter().filter_map(|p| identity(p)).collect();
    let ids: Vec<Option<Identity>> = outputs.iter().map(|(_, p)| identity(p)).collect();
    for (i, ((flag, path), id)) in outputs.iter().zip(&ids).enumerate() {
        let Some(id) = id else { continue };
        if inputs.contains(id) {
            return Err(OutputError::OutputIsInput { flag: flag.to_string(), path: path.display().to_string() });
        }
        if let Some(j) = ids[..i].iter().position(|other| other.as_ref() == Some(id)) {
            return Err(OutputError::SameFile {
                first: outputs[j].0.to_string(),
                second: flag.to_string(),
                path: path.display().to_string(),
            });
        }
    }
    Ok(())
}

/// Checks that `path` (given with `flag`, holding `format`) ends in `.ext`, case-insensitively.
/// A name without an extension is taken as meant (the user chose it), and so is anything that
/// exists and is not a regular file (`/dev/stdout`, a FIFO). `hint` ends the message, e.g.
/// "use --png for a PNG".
pub fn check_extension(flag: &str, path: &Path, ext: &str, format: &str, hint: &str) -> Result<(), OutputError> {
    let ok = match path.extension() {
        None => true,
        Some(e) => e.to_string_lossy().eq_ignore_ascii_case(ext),
    };
    let special = fs::metadata(path).map(|m| !m.is_file() && !m.is_dir()).unwrap_or(false);
    if ok || special {
        return Ok(());
    }
    Err(OutputError::Extension {
        flag: flag.to_string(),
        format: format.to_string(),
        article: if ext.starts_with(['a', 'e', 'i', 'o', 'u']) { "an" } else { "a" },
        ext: ext.to_string(),
        hint: if hint.is_empty() { String::new() } else { format!(" ({hint})") },
    })
}

/// Writes `text` to standard output and flushes it. The error (a closed pipe, a full disk) is
/// returned rather than panicking as `print!` does; see [`is_broken_pipe`].
pub fn print_stdout(text: &str) -> Result<(), OutputError> {
    let mut out = io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|_| out.flush())
        .map_err(|error| OutputError::Stdout { message: io_message(&error), error })
}

/// Whether `e` (or any error in its chain) is a closed standard output pipe: the reader stopped
/// reading (`… | head`), which ends the program quietly with [`BROKEN_PIPE_EXIT`].
pub fn is_broken_pipe(e: &(dyn std::error::Error + 'static)) -> bool {
    let mut next = Some(e);
    while let Some(e) = next {
        let io = match e.downcast_ref::<OutputError>() {
            Some(OutputError::Stdout { error, .. }) => Some(error),
            _ => e.downcast_ref::<io::Error>(),
        };
        if io.is_some_and(|io| io.kind() == io::ErrorKind::BrokenPipe) {
            return true;
        }
        next = e.source();
    }
    false
}

/// Writes one line to standard error, ignoring failure (`2>/dev/full`, a closed terminal): a
/// warning that cannot be shown must not turn into a panic.
pub fn warn(line: &str) {
    let mut err = io::stderr().lock();
    let _ = writeln!(err, "{line}");
}
