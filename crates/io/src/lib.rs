//! The file I/O every lightprop command shares, so that no input can take unbounded memory
//! and no failure leaves a partial output:
//!
//! - [`read_capped`] / [`read_text`] read a file through `Read::take(cap + 1)`: a file larger
//!   than the cap (`/dev/zero` given as a scene) is an error naming the file and the cap,
//!   never an unbounded read. [`read_text`] also accepts a UTF-8 byte-order mark and names
//!   the line and column of a byte that is not UTF-8.
//! - [`write_atomic`] / [`write_file`] write to a temporary file beside the target, flush and
//!   fsync it, then rename it over the target (or, without overwrite, link it into place only
//!   if the target still does not exist). On any error the temporary file is removed and the
//!   target is untouched: an existing file survives, and no partial or empty file is left.
//! - [`check_output`] checks an output path before the work that fills it starts: the
//!   overwrite refusal, and that the folder exists and takes a new file.
//! - [`memory_budget`] is the most memory a declared size (voxels, a grid resolution) may ask
//!   for before anything is allocated: half the machine's memory by default,
//!   `LIGHTPROP_MEMORY_BUDGET` or `--memory-budget` override it.
//!
//! The temporary file and rename come from the `tempfile` crate (a random name in the target's
//! folder, removed on drop, `persist` / `persist_noclobber`).
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The most bytes read from a hand-written text input: scene, pipeline and sweep files.
pub const TEXT_CAP: u64 = 16 << 20;

/// The most bytes read from an OBJ file (a mesh of some million triangles).
pub const OBJ_CAP: u64 = 256 << 20;

/// A size for messages: "64 MiB", "1.5 GiB", "512 bytes".
pub fn human_bytes(n: u64) -> String {
    const KIB: f64 = 1024.0;
    let f = n as f64;
    if f >= KIB * KIB * KIB {
        format!("{:.1} GiB", f / (KIB * KIB * KIB))
    } else if f >= KIB * KIB {
        format!("{:.1} MiB", f / (KIB * KIB))
    } else if f >= KIB {
        format!("{:.1} KiB", f / KIB)
    } else {
        format!("{n} bytes")
    }
}

/// Reads at most `cap` bytes of `path`; a longer file (or an endless one such as
/// `/dev/zero`) is an `io::ErrorKind::FileTooLarge` error whose message names the cap and
/// `what` the file is read as (e.g. "a scene file"). The message does not repeat the path:
/// callers name it.
pub fn read_capped(path: &Path, cap: u64, what: &str) -> std::io::Result<Vec<u8>> {
    let file = std::fs::File::open(path)?;
    // Preallocate the file's length when it is known and small enough, never more.
    let hint = file
        .metadata()
        .map(|m| m.len().min(cap).min(64 << 20))
        .unwrap_or(0);
    let mut bytes = Vec::with_capacity(hint as usize);
    file.take(cap.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > cap {
        return Err(too_large(cap, what));
    }
    Ok(bytes)
}

/// The error [`read_capped`] gives for a file over its cap.
pub fn too_large(cap: u64, what: &str) -> std::io::Error {
    std::io::Error::new(
        std::io::ErrorKind::FileTooLarge,
        format!(
            "the file is larger than {} ({cap} bytes), the most lightprop reads as {what}",
            human_bytes(cap)
        ),
    )
}

/// Why a text file could not be read.
#[derive(Debug)]
pub enum TextError {
    /// Opening or reading failed, or the file is over the cap.
    Io(std::io::Error),
    /// A byte that is not UTF-8, at a 1-based line and column (in characters).
    NotUtf8 { line: usize, col: usize, byte: u8 },
}

impl std::fmt::Display for TextError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TextError::Io(e) => write!(f, "{e}"),
            TextError::NotUtf8 { line, col, byte } => write!(
                f,
                "{line}:{col}: byte 0x{byte:02x} is not UTF-8; save the file as UTF-8 (a \
                 Latin-1 or Windows-1252 editor setting writes such bytes)"
            ),
        }
    }
}

/// Reads a UTF-8 text file of at most [`TEXT_CAP`] bytes; a leading byte-order mark is
/// dropped.
pub fn read_text(path: &Path, what: &str) -> Result<String, TextError> {
    read_text_capped(path, TEXT_CAP, what)
}

/// As [`read_text`] with a cap of `cap` bytes.
pub fn read_text_capped(path: &Path, cap: u64, what: &str) -> Result<String, TextError> {
    let bytes = read_capped(path, cap, what).map_err(TextError::Io)?;
    text_from_bytes(bytes)
}

/// UTF-8 text from bytes, without a leading byte-order mark; a bad byte is located.
pub fn text_from_bytes(mut bytes: Vec<u8>) -> Result<String, TextError> {
    if bytes.starts_with(b"\xEF\xBB\xBF") {
        bytes.drain(..3);
    }
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let bytes = e.into_bytes();
        let good = std::str::from_utf8(&bytes[..at]).unwrap_or_default();
        let line = good.matches('\n').count() + 1;
        let col = good.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        TextError::NotUtf8 {
            line,
            col,
            byte: bytes[at],
        }
    })
}

/// An output that could not be written, or that may not be.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// The target exists and overwriting was not asked for.
    #[error("{} exists; pass --force to overwrite it", path.display())]
    Exists { path: PathBuf },
    /// The target's folder is missing or not a folder.
    #[error("{}: the folder {} does not exist; create it first", path.display(), dir.display())]
    NoFolder { path: PathBuf, dir: PathBuf },
    /// Creating, writing, syncing or renaming failed.
    #[error("cannot write {}: {what}: {source}", path.display())]
    Io {
        path: PathBuf,
        what: &'static str,
        #[source]
        source: std::io::Error,
    },
}

impl WriteError {
    fn io<'a>(
        path: &'a Path,
        what: &'static str,
    ) -> impl FnOnce(std::io::Error) -> WriteError + 'a {
        move |source| WriteError::Io {
            path: path.to_path_buf(),
            what,
            source,
        }
    }
}

fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

fn temp_in(path: &Path) -> Result<tempfile::NamedTempFile, WriteError> {
    let dir = folder_of(path);
    if !dir.is_dir() {
        return Err(WriteError::NoFolder {
            path: path.to_path_buf(),
            dir: dir.to_path_buf(),
        });
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let prefix = format!(".{name}.");
    let mut b = tempfile::Builder::new();
    b.prefix(&prefix).suffix(".tmp");
    // The file becomes the output: the usual 0666 less the umask, not tempfile's 0600.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(0o666));
    }
    b.tempfile_in(dir)
        .map_err(WriteError::io(path, "creating a temporary file beside it"))
}

/// Checks, before any work, that `path` may be written: it does not exist unless
/// `overwrite`, it is not a folder, and its folder exists and takes a new file (a temporary
/// file is created there and removed).
pub fn check_output(path: &Path, overwrite: bool) -> Result<(), WriteError> {
    if path.is_dir() {
        return Err(WriteError::Io {
            path: path.to_path_buf(),
            what: "checking the output",
            source: std::io::Error::new(
                std::io::ErrorKind::IsADirectory,
                "it is a folder; name a file",
            ),
        });
    }
    if !overwrite && path.symlink_metadata().is_ok() {
        return Err(WriteError::Exists {
            path: path.to_path_buf(),
        });
    }
    drop(temp_in(path)?);
    Ok(())
}

/// Writes `path` atomically: `write` fills a temporary file beside it, which is flushed,
/// fsynced and renamed over `path` (with `overwrite`) or linked into place only where `path`
/// still does not exist (without). On any error the temporary file is removed, `path` is left
/// as it was, and the error names `path`.
pub fn write_atomic(
    path: &Path,
    overwrite: bool,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), WriteError> {
    if !overwrite && path.symlink_metadata().is_ok() {
        return Err(WriteError::Exists {
            path: path.to_path_buf(),
        });
    }
    let mut tmp = temp_in(path)?;
    {
        let mut w = std::io::BufWriter::new(tmp.as_file_mut());
        write(&mut w).map_err(WriteError::io(path, "writing"))?;
        w.flush().map_err(WriteError::io(path, "writing"))?;
    }
    tmp.as_file()
        .sync_all()
        .map_err(WriteError::io(path, "syncing to disk"))?;
    let persisted = if overwrite {
        tmp.persist(path)
    } else {
        tmp.persist_noclobber(path)
    };
    match persisted {
        Ok(_) => {}
        Err(e) if !overwrite && e.error.kind() == std::io::ErrorKind::AlreadyExists => {
            return Err(WriteError::Exists {
                path: path.to_path_buf(),
            });
        }
        Err(e) => return Err(WriteError::io(path, "renaming into place")(e.error)),
    }
    // The rename is durable once the folder is synced; a folder that cannot be opened for
    // that (some file systems) keeps the file all the same.
    if let Ok(d) = std::fs::File::open(folder_of(path)) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// [`write_atomic`] of a byte string.
pub fn write_file(path: &Path, bytes: &[u8], overwrite: bool) -> Result<(), WriteError> {
    write_atomic(path, overwrite, |w| w.write_all(bytes))
}

/// 0: not set (the default applies).
static BUDGET: AtomicU64 = AtomicU64::new(0);

/// Sets the memory budget (bytes) for the rest of the process (`--memory-budget`).
pub fn set_memory_budget(bytes: u64) {
    BUDGET.store(bytes.max(1), Ordering::Relaxed);
}

/// Where the budget came from, for messages.
pub fn memory_budget_source() -> &'static str {
    if BUDGET.load(Ordering::Relaxed) != 0 {
        "--memory-budget"
    } else if std::env::var_os("LIGHTPROP_MEMORY_BUDGET").is_some() {
        "LIGHTPROP_MEMORY_BUDGET"
    } else {
        "the default, half the machine's memory"
    }
}

/// The most bytes a declared size may make lightprop allocate: `--memory-budget`, else
/// `LIGHTPROP_MEMORY_BUDGET` (parsed as by [`parse_bytes`]), else half of the machine's
/// memory (`MemTotal` in /proc/meminfo; 8 GiB where that cannot be read).
pub fn memory_budget() -> u64 {
    let set = BUDGET.load(Ordering::Relaxed);
    if set != 0 {
        return set;
    }
    if let Some(v) = std::env::var_os("LIGHTPROP_MEMORY_BUDGET")
        && let Some(b) = v.to_str().and_then(|s| parse_bytes(s).ok())
    {
        return b;
    }
    machine_memory().map_or(8 << 30, |m| m / 2)
}

/// The machine's memory in bytes, where the OS says.
pub fn machine_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// A byte count: `4096`, `512K`, `64M`, `8G` (powers of 1024; `KiB`/`MiB`/`GiB`, `KB`, `B`
/// suffixes too).
pub fn parse_bytes(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let n: f64 = num
        .parse()
        .map_err(|_| format!("`{s}` is not a size; give e.g. 512M or 8G"))?;
    let mult: u64 = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1,
        "k" | "kb" | "kib" => 1 << 10,
        "m" | "mb" | "mib" => 1 << 20,
        "g" | "gb" | "gib" => 1 << 30,
        "t" | "tb" | "tib" => 1 << 40,
        _ => return Err(format!("`{s}`: unknown unit; use K, M, G or T")),
    };
    let bytes = n * mult as f64;
    if !(bytes.is_finite() && bytes >= 1.0 && bytes < u64::MAX as f64) {
        return Err(format!("`{s}` must be at least 1 byte"));
    }
    Ok(bytes as u64)
}

/// Checks that `bytes` (what a declared size needs) fits the memory budget; the error says
/// how much is needed, the budget and how to raise it. `what` names the declared size.
pub fn check_budget(bytes: u64, what: &str) -> Result<(), String> {
    let budget = memory_budget();
    if bytes > budget {
        return Err(format!(
            "{what} needs {} of memory, more than the memory budget of {} ({}); make it \
             smaller, or raise the budget with --memory-budget SIZE (e.g. --memory-budget 32G)",
            human_bytes(bytes),
            human_bytes(budget),
            memory_budget_source()
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("lightprop-io-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn entries(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn capped_read_refuses_an_endless_file() {
        let e = read_capped(Path::new("/dev/zero"), 1 << 20, "a scene file").unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::FileTooLarge);
        assert!(e.to_string().contains("1.0 MiB"), "{e}");
        let d = dir("cap");
        let p = d.join("f");
        std::fs::write(&p, [1u8; 10]).unwrap();
        assert_eq!(read_capped(&p, 10, "x").unwrap().len(), 10);
        assert!(read_capped(&p, 9, "x").is_err());
    }

    #[test]
    fn text_drops_a_bom_and_locates_a_bad_byte() {
        assert_eq!(text_from_bytes(b"\xEF\xBB\xBFab".to_vec()).unwrap(), "ab");
        let e = text_from_bytes(b"ab\ncd\xE9f".to_vec()).unwrap_err();
        assert!(
            matches!(
                e,
                TextError::NotUtf8 {
                    line: 2,
                    col: 3,
                    byte: 0xE9
                }
            ),
            "{e}"
        );
    }

    /// A writer failure after some bytes (a full disk, an I/O error) leaves the old file
    /// intact and no temporary file behind.
    #[test]
    fn injected_write_failure_keeps_the_old_file_and_leaves_nothing() {
        let d = dir("fail");
        let p = d.join("out.png");
        std::fs::write(&p, b"old contents").unwrap();
        let e = write_atomic(&p, true, |w| {
            w.write_all(&[7u8; 100_000])?;
            Err(std::io::Error::other("injected failure after 100000 bytes"))
        })
        .unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("out.png") && msg.contains("injected failure"),
            "{msg}"
        );
        assert_eq!(std::fs::read(&p).unwrap(), b"old contents");
        assert_eq!(entries(&d), vec!["out.png".to_string()]);
        // A new file that fails leaves nothing at all.
        let q = d.join("new.exr");
        assert!(write_atomic(&q, false, |_| Err(std::io::Error::other("x"))).is_err());
        assert_eq!(entries(&d), vec!["out.png".to_string()]);
    }

    #[test]
    fn overwrite_only_when_asked() {
        let d = dir("over");
        let p = d.join("a.txt");
        write_file(&p, b"one", false).unwrap();
        let e = write_file(&p, b"two", false).unwrap_err();
        assert!(matches!(e, WriteError::Exists { .. }), "{e}");
        assert_eq!(std::fs::read(&p).unwrap(), b"one");
        write_file(&p, b"two", true).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(entries(&d), vec!["a.txt".to_string()]);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&p).unwrap().permissions().mode();
            assert_ne!(
                mode & 0o044,
                0,
                "readable by others as a plain file is: {mode:o}"
            );
        }
    }

    #[test]
    fn check_output_names_the_problem() {
        let d = dir("check");
        let p = d.join("x.png");
        check_output(&p, false).unwrap();
        assert!(entries(&d).is_empty(), "the probe file is removed");
        std::fs::write(&p, b"x").unwrap();
        assert!(matches!(
            check_output(&p, false),
            Err(WriteError::Exists { .. })
        ));
        check_output(&p, true).unwrap();
        let missing = d.join("no/such/x.png");
        let e = check_output(&missing, false).unwrap_err().to_string();
        assert!(e.contains("does not exist"), "{e}");
        assert!(check_output(&d, true).is_err(), "a folder is not a file");
    }

    #[test]
    fn byte_sizes_parse() {
        assert_eq!(parse_bytes("4096").unwrap(), 4096);
        assert_eq!(parse_bytes("64M").unwrap(), 64 << 20);
        assert_eq!(parse_bytes("1.5G").unwrap(), 3 << 29);
        assert_eq!(parse_bytes("2GiB").unwrap(), 2 << 30);
        assert!(parse_bytes("0").is_err());
        assert!(parse_bytes("x").is_err());
        assert!(parse_bytes("5Q").is_err());
    }
}
