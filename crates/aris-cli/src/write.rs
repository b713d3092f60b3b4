//! Output files and directories: written whole or not at all, never over the model file or
//! over anything that is not a regular file, and never left behind as temporaries.
//!
//! - A file is written into a temporary file `.aris-XXXXXX.tmp` beside its destination and
//!   renamed over it (atomic on one file system), so an interrupted run leaves no half file.
//! - The destination is checked first ([`resolve`]): the model file being read (same device
//!   and inode, so hard links count too), a device, FIFO, socket or directory are refused; a
//!   symbolic link is followed, and its target is replaced (the link itself stays).
//! - Every live temporary file or directory is recorded in a registry. Dropping its guard
//!   removes it; so does SIGINT, SIGTERM or SIGHUP ([`install_signal_cleanup`]), after which
//!   the process exits with 128 + the signal's number (130, 143, 129).
//! - A report directory is built whole in a temporary directory beside its destination and
//!   then swapped into place ([`TempDir::commit`]); an earlier aris report there is replaced,
//!   any other non-empty directory is refused.

use std::fmt;
use std::fs;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

use anyhow::Result;

/// The name of the marker file aris writes into every report directory.
pub const REPORT_MARKER: &str = ".aris-report";

/// An output path aris will not write to (exit code 2: the argument is at fault).
#[derive(Debug)]
pub struct Refused {
    pub path: PathBuf,
    pub reason: String,
}

impl fmt::Display for Refused {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "refusing to write {}: {}",
            self.path.display(),
            self.reason
        )
    }
}

impl std::error::Error for Refused {}

/// Writing an output failed (exit code 1).
#[derive(Debug)]
pub struct WriteError {
    pub path: PathBuf,
    pub what: &'static str,
    pub source: io::Error,
}

impl fmt::Display for WriteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "cannot {} {}: {}",
            self.what,
            self.path.display(),
            self.source
        )
    }
}

impl std::error::Error for WriteError {}

fn write_error<'a>(
    path: &'a Path,
    what: &'static str,
) -> impl FnOnce(io::Error) -> anyhow::Error + 'a {
    move |source| {
        WriteError {
            path: path.to_path_buf(),
            what,
            source,
        }
        .into()
    }
}

/// Live temporaries and the files that must not be overwritten.
struct Registry {
    live: Vec<PathBuf>,
    /// (device, inode) of the model files read.
    protected: Vec<(u64, u64)>,
}

static REGISTRY: Mutex<Registry> = Mutex::new(Registry {
    live: Vec::new(),
    protected: Vec::new(),
});

fn registry() -> MutexGuard<'static, Registry> {
    REGISTRY.lock().unwrap_or_else(|e| e.into_inner())
}

fn forget(reg: &mut Registry, path: &Path) {
    reg.live.retain(|p| p != path);
}

fn remove_path(p: &Path) {
    match fs::symlink_metadata(p) {
        Ok(m) if m.is_dir() => {
            let _ = fs::remove_dir_all(p);
        }
        Ok(_) => {
            let _ = fs::remove_file(p);
        }
        Err(_) => {}
    }
}

/// On SIGINT, SIGTERM or SIGHUP: remove every live temporary file and directory, then exit
/// with 128 + the signal's number. The registry's lock is held while temporaries are created,
/// renamed into place and removed, so the handler never sees half a step.
#[cfg(unix)]
pub fn install_signal_cleanup() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            let reg = registry();
            for p in &reg.live {
                remove_path(p);
            }
            std::process::exit(128 + sig);
        }
    });
}

/// Elsewhere temporaries are removed on drop only.
#[cfg(not(unix))]
pub fn install_signal_cleanup() {}

#[cfg(unix)]
fn identity(m: &fs::Metadata) -> (u64, u64) {
    use std::os::unix::fs::MetadataExt;
    (m.dev(), m.ino())
}

#[cfg(not(unix))]
fn identity(_: &fs::Metadata) -> (u64, u64) {
    (0, 0)
}

/// Records a model file that no output may overwrite.
pub fn protect(path: &Path) {
    if cfg!(unix) {
        if let Ok(m) = fs::metadata(path) {
            registry().protected.push(identity(&m));
        }
    }
}

fn kind_of(m: &fs::Metadata) -> &'static str {
    let t = m.file_type();
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() {
        "a directory"
    } else {
        "not a regular file"
    }
}

fn parent_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

fn refused(path: &Path, reason: String) -> anyhow::Error {
    Refused {
        path: path.to_path_buf(),
        reason,
    }
    .into()
}

/// The file an output to `path` will replace or create, after the checks: a symbolic link
/// resolves to its target; the model file, a non-regular file, a dangling link or a missing
/// directory is refused ([`Refused`]).
pub fn resolve(path: &Path) -> Result<PathBuf> {
    let target = match fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => fs::canonicalize(path).map_err(|e| {
            refused(
                path,
                format!("it is a symbolic link whose target cannot be resolved ({e})"),
            )
        })?,
        Ok(_) => path.to_path_buf(),
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            let dir = parent_of(path);
            if !dir.is_dir() {
                return Err(refused(
                    path,
                    format!("the directory {} does not exist", dir.display()),
                ));
            }
            return Ok(path.to_path_buf());
        }
        // Let the write itself report what is wrong (e.g. permissions).
        Err(_) => return Ok(path.to_path_buf()),
    };
    let m = fs::metadata(&target).map_err(write_error(path, "inspect"))?;
    if !m.is_file() {
        let via = if target == path {
            String::new()
        } else {
            format!(" (via a symbolic link to {})", target.display())
        };
        return Err(refused(
            path,
            format!(
                "it is {}{via}, and aris only writes regular files",
                kind_of(&m)
            ),
        ));
    }
    if cfg!(unix) && registry().protected.contains(&identity(&m)) {
        return Err(refused(path, "it is the model file being read".to_string()));
    }
    Ok(target)
}

/// Refuses two outputs that resolve to the same file.
pub fn distinct(a: &Path, b: &Path) -> Result<()> {
    let (ra, rb) = (absolute(&resolve(a)?), absolute(&resolve(b)?));
    if ra == rb {
        return Err(refused(
            b,
            format!("{} is already an output of this run", a.display()),
        ));
    }
    Ok(())
}

fn absolute(p: &Path) -> PathBuf {
    let dir = parent_of(p);
    let dir = fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
    match p.file_name() {
        Some(n) => dir.join(n),
        None => dir,
    }
}

/// A temporary file beside its destination, removed unless committed.
pub struct Temp {
    file: Option<tempfile::NamedTempFile>,
    path: PathBuf,
    dest: PathBuf,
    shown: PathBuf,
}

impl Temp {
    /// A fresh temporary file for an output to `shown` (checked with [`resolve`]).
    pub fn for_output(shown: &Path) -> Result<Temp> {
        Temp::with_suffix(shown, ".tmp")
    }

    /// The same, with a name ending in `suffix` (image writers choose the format by it).
    pub fn with_suffix(shown: &Path, suffix: &str) -> Result<Temp> {
        let dest = resolve(shown)?;
        let dir = parent_of(&dest).to_path_buf();
        let mut reg = registry();
        let file = tempfile::Builder::new()
            .prefix(".aris-")
            .suffix(suffix)
            .tempfile_in(&dir)
            .map_err(write_error(&dir, "create a temporary file in"))?;
        let path = file.path().to_path_buf();
        reg.live.push(path.clone());
        Ok(Temp {
            file: Some(file),
            path,
            dest,
            shown: shown.to_path_buf(),
        })
    }

    /// The temporary file's path (for writers that open the file themselves).
    #[allow(dead_code)] // plots are now rendered in memory; kept for writers that need a path
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn file(&self) -> &fs::File {
        self.file.as_ref().expect("not yet committed").as_file()
    }

    /// Syncs, makes it readable and renames it over the destination.
    pub fn commit(mut self) -> Result<()> {
        let shown = self.shown.clone();
        self.file()
            .sync_all()
            .map_err(write_error(&shown, "write"))?;
        make_readable(self.file())?;
        let file = self.file.take().expect("not yet committed");
        let mut reg = registry();
        let r = file.persist(&self.dest);
        forget(&mut reg, &self.path);
        drop(reg);
        r.map_err(|e| e.error)
            .map_err(write_error(&shown, "write"))?;
        Ok(())
    }
}

impl Drop for Temp {
    fn drop(&mut self) {
        if let Some(f) = self.file.take() {
            let mut reg = registry();
            drop(f);
            forget(&mut reg, &self.path);
        }
    }
}

/// Writes `bytes` to `path` atomically.
pub fn atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    stream(path, |w| Ok(w.write_all(bytes)?))
}

/// Writes `path` atomically from a writer: `fill` streams into a buffered temporary file.
pub fn stream(path: &Path, fill: impl FnOnce(&mut dyn Write) -> Result<()>) -> Result<()> {
    let tmp = Temp::for_output(path)?;
    {
        let mut w = BufWriter::with_capacity(1 << 16, tmp.file());
        let io_failed = |e: anyhow::Error| match e.downcast::<io::Error>() {
            Ok(io) => write_error(path, "write")(io),
            Err(e) => e,
        };
        fill(&mut w).map_err(io_failed)?;
        w.flush().map_err(write_error(path, "write"))?;
    }
    tmp.commit()
}

/// Writes `path` atomically with a writer that opens the file by name (`fill` gets the
/// temporary path, `.aris-XXXXXX.tmp.EXT` with the destination's extension).
#[allow(dead_code)] // plots are now rendered in memory; kept for writers that need a path
pub fn with_temp_path(path: &Path, fill: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let suffix = match path.extension().and_then(|e| e.to_str()) {
        Some(ext) => format!(".tmp.{ext}"),
        None => ".tmp".to_string(),
    };
    let tmp = Temp::with_suffix(path, &suffix)?;
    fill(tmp.path())?;
    tmp.commit()
}

/// Temporary files are created owner-only (0600); a written result should be readable like
/// any other file the user creates (0644; directories 0755).
pub fn make_readable(f: &fs::File) -> Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = if f.metadata().is_ok_and(|m| m.is_dir()) {
            0o755
        } else {
            0o644
        };
        f.set_permissions(fs::Permissions::from_mode(mode))
            .map_err(|e| anyhow::anyhow!("cannot set the file's permissions: {e}"))?;
    }
    let _ = f;
    Ok(())
}

/// Why a directory is not an earlier aris report, or `None` if it may be replaced (it is
/// empty, or holds aris's marker or summary.json with its page and only report files).
fn foreign_entry(dir: &Path) -> io::Result<Option<String>> {
    let mut has_marker = false;
    let mut has_summary = false;
    let mut any = false;
    for entry in fs::read_dir(dir)? {
        let entry = entry?;
        any = true;
        let name = entry.file_name().to_string_lossy().into_owned();
        let ft = entry.file_type()?;
        if name == REPORT_MARKER && ft.is_file() {
            has_marker = true;
            continue;
        }
        let ext = Path::new(&name)
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("");
        if !(ft.is_file() && matches!(ext, "png" | "csv" | "json" | "html")) {
            return Ok(Some(format!("it holds `{name}`, which aris did not write")));
        }
        has_summary |= name == "summary.json";
    }
    let old_report = has_summary
        && fs::read_to_string(dir.join("index.html"))
            .is_ok_and(|s| s.contains("Generated by aris"));
    if any && !has_marker && !old_report {
        return Ok(Some("it is not an aris report directory".into()));
    }
    Ok(None)
}

/// Checks a report destination: absent, an empty directory or an earlier aris report (a
/// symbolic link is followed). Returns the directory the report will replace or create.
pub fn resolve_report_dir(dir: &Path) -> Result<PathBuf> {
    let target = match fs::symlink_metadata(dir) {
        Ok(m) if m.file_type().is_symlink() => fs::canonicalize(dir).map_err(|e| {
            refused(
                dir,
                format!("it is a symbolic link whose target cannot be resolved ({e})"),
            )
        })?,
        Ok(_) => dir.to_path_buf(),
        Err(_) => return Ok(dir.to_path_buf()),
    };
    let m = fs::metadata(&target).map_err(write_error(dir, "inspect"))?;
    if !m.is_dir() {
        return Err(refused(
            dir,
            format!(
                "it is {}, not a directory",
                if m.is_file() { "a file" } else { kind_of(&m) }
            ),
        ));
    }
    if let Some(why) = foreign_entry(&target).map_err(write_error(dir, "read the directory"))? {
        return Err(refused(
            dir,
            format!("{why}; give a new or empty directory, or an earlier report's, with -o"),
        ));
    }
    Ok(target)
}

/// A report under construction: a temporary directory beside its destination, removed
/// unless committed.
pub struct TempDir {
    dir: Option<tempfile::TempDir>,
    path: PathBuf,
    shown: PathBuf,
}

impl TempDir {
    /// A fresh temporary directory for a report into `shown` (checked with
    /// [`resolve_report_dir`]; missing parent directories are created).
    pub fn for_report(shown: &Path) -> Result<TempDir> {
        let dest = resolve_report_dir(shown)?;
        let parent = parent_of(&dest).to_path_buf();
        fs::create_dir_all(&parent).map_err(write_error(&parent, "create the directory"))?;
        let mut reg = registry();
        let dir = tempfile::Builder::new()
            .prefix(".aris-report-")
            .tempdir_in(&parent)
            .map_err(write_error(&parent, "create a temporary directory in"))?;
        let path = dir.path().to_path_buf();
        reg.live.push(path.clone());
        Ok(TempDir {
            dir: Some(dir),
            path,
            shown: shown.to_path_buf(),
        })
    }

    /// Where to write the report's files meanwhile.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Marks the directory as aris's and swaps it into place: an earlier report there is
    /// moved aside, replaced and then removed.
    pub fn commit(mut self) -> Result<()> {
        let shown = self.shown.clone();
        fs::write(
            self.path.join(REPORT_MARKER),
            format!("written by aris {}\n", env!("CARGO_PKG_VERSION")),
        )
        .map_err(write_error(&shown, "write"))?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            fs::set_permissions(&self.path, fs::Permissions::from_mode(0o755))
                .map_err(write_error(&shown, "write"))?;
        }
        // Check again right before the swap: the directory may have changed meanwhile.
        let dest = resolve_report_dir(&shown)?;
        let dir = self.dir.take().expect("not yet committed").keep();
        let mut reg = registry();
        let aside = if dest.exists() {
            let aside = parent_of(&dest).join(format!(
                ".aris-old-report-{}-{}",
                std::process::id(),
                dir.file_name().and_then(|n| n.to_str()).unwrap_or("")
            ));
            if let Err(e) = fs::rename(&dest, &aside) {
                drop(reg);
                remove_path(&dir);
                forget(&mut registry(), &dir);
                return Err(write_error(&shown, "replace")(e));
            }
            reg.live.push(aside.clone());
            Some(aside)
        } else {
            None
        };
        if let Err(e) = fs::rename(&dir, &dest) {
            if let Some(a) = &aside {
                let _ = fs::rename(a, &dest);
                forget(&mut reg, a);
            }
            drop(reg);
            remove_path(&dir);
            forget(&mut registry(), &dir);
            return Err(write_error(&shown, "write")(e));
        }
        forget(&mut reg, &dir);
        drop(reg);
        if let Some(a) = aside {
            remove_path(&a);
            forget(&mut registry(), &a);
        }
        Ok(())
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if let Some(d) = self.dir.take() {
            let mut reg = registry();
            drop(d);
            forget(&mut reg, &self.path);
        }
    }
}

/// The model file's text with the values at `values` (parameter paths, SI) set, each
/// commented `# TAG: was OLD` ahead of the line's own comment; everything else (comments,
/// layout) kept (toml_edit). Shared by `fit --write` and `design --out`; the one
/// implementation is the studio's save-as editor (`aris_serve::edit`), which this binary
/// already links.
pub fn set_toml_values(source: &str, values: &[(String, f64)], tag: &str) -> Result<String> {
    aris_serve::edit::set_toml_values(source, values, tag).map_err(anyhow::Error::msg)
}
