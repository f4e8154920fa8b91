//! Files written whole or not at all: the one way every isotrace writer (meshes, images,
//! checkpoints, previews, plots) puts a file in place.
//!
//! The bytes go to a temporary file in the destination's directory, named `.NAME.tmp-PID-N` (NAME
//! the destination's file name, PID the writing process, N a counter of this process's writes),
//! which is flushed, synced to disk (`fsync`), and renamed over the destination; on Unix the
//! directory is then synced too, so that the rename itself survives a crash of the machine. A
//! rename within one file system replaces the destination in one step, so at every moment the
//! destination is the old file or the new one, whole: a process killed at any point (even by
//! `SIGKILL`, which runs no clean-up) leaves at most its temporary file beside it, never a
//! partial file under the destination's name. An error, or an [`AtomicFile`] dropped before
//! [`AtomicFile::commit`], removes the temporary file and leaves the destination as it was.
//!
//! Stale temporaries. Before writing NAME, [`AtomicFile::create`] removes the `.NAME.tmp-PID-N`
//! files beside it whose process is gone ([`remove_stale_temporaries`]): on Linux, those whose
//! PID has no `/proc/PID`. A temporary of a live process (another writer of the same file, or
//! this process's own) is left alone. Where there is no `/proc` (other systems), every process
//! counts as alive and stale temporaries stay until removed by hand. A process in another PID
//! namespace writing the same directory looks dead: its temporary may be removed under it, and
//! its rename then fails with an error (its destination keeps its old contents).
//!
//! ```
//! use isotrace_geom::atomic_file::write_atomically;
//! use std::io::Write;
//! let dir = std::env::temp_dir().join(format!("isotrace-atomic-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("hello.txt");
//! write_atomically(&path, |w| w.write_all(b"hello"))?;
//! assert_eq!(std::fs::read(&path).unwrap(), b"hello");
//! // a failed write leaves the old file, and no temporary
//! let failed = write_atomically(&path, |w| {
//!     w.write_all(b"half")?;
//!     Err(std::io::Error::other("disk full"))
//! });
//! assert!(failed.unwrap_err().to_string().contains("disk full"));
//! assert_eq!(std::fs::read(&path).unwrap(), b"hello");
//! assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
//! # std::fs::remove_dir_all(&dir).unwrap();
//! # Ok::<(), isotrace_geom::atomic_file::AtomicWriteError>(())
//! ```

use std::fmt;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The buffer between a writer and its temporary file: large writes go through in few calls.
const BUFFER: usize = 1 << 20;

/// Which step of an atomic write failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WriteStage {
    /// Creating the temporary file beside the destination.
    CreateTemporary,
    /// Writing, flushing or syncing the temporary file.
    Write,
    /// Renaming the temporary file over the destination.
    Rename,
}

impl WriteStage {
    /// What was being done, as a phrase that takes the destination after it: "create a
    /// temporary file for", "write", "rename into place".
    pub fn action(self) -> &'static str {
        match self {
            WriteStage::CreateTemporary => "create a temporary file for",
            WriteStage::Write => "write",
            WriteStage::Rename => "rename into place",
        }
    }
}

/// An atomic write that failed: the step, the destination, and the operating system's error. The
/// destination is as it was before, and the temporary file is gone.
#[derive(Debug)]
pub struct AtomicWriteError {
    /// The step that failed.
    pub stage: WriteStage,
    /// The destination.
    pub path: PathBuf,
    /// The underlying error.
    pub source: io::Error,
}

impl fmt::Display for AtomicWriteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "cannot {} {}: {}", self.stage.action(), self.path.display(), self.source)
    }
}

impl std::error::Error for AtomicWriteError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.source)
    }
}

/// A file being written under a temporary name beside its destination (see the [module
/// page](self)): [`AtomicFile::commit`] puts it in place; dropping it uncommitted
/// removes it.
#[derive(Debug)]
pub struct AtomicFile {
    path: PathBuf,
    temporary: PathBuf,
    writer: Option<BufWriter<File>>,
}

/// The directory holding `path` (`.` for a bare file name).
fn directory_of(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// The prefix of the temporary files of `name`: `.NAME.tmp-`.
fn temporary_prefix(name: &std::ffi::OsStr) -> String {
    format!(".{}.tmp-", name.to_string_lossy())
}

/// The process id in a temporary file's name `.NAME.tmp-PID-N`, if `file` is one of `name`'s.
fn temporary_owner(name: &std::ffi::OsStr, file: &std::ffi::OsStr) -> Option<u32> {
    let rest = file.to_str()?.strip_prefix(&temporary_prefix(name))?;
    let (pid, count) = rest.split_once('-')?;
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    (digits(pid) && digits(count)).then(|| pid.parse().ok())?
}

/// Whether process `pid` may still be running: false only where `/proc` shows it is not.
fn process_may_be_alive(pid: u32) -> bool {
    let proc = Path::new("/proc");
    !proc.join("self").exists() || proc.join(pid.to_string()).exists()
}

/// Whether `file` (a bare file name) is a temporary file of an atomic write of `path`: a name
/// `.NAME.tmp-PID-N` for `path`'s file name NAME.
pub fn is_temporary_of(path: &Path, file: &std::ffi::OsStr) -> bool {
    path.file_name().is_some_and(|name| temporary_owner(name, file).is_some())
}

/// Removes the temporary files of atomic writes of `path` left by processes that are gone (see the
/// [module page](self)), and returns how many it removed. Best effort: a directory
/// that cannot be read, or a file that cannot be removed, is skipped.
pub fn remove_stale_temporaries(path: &Path) -> usize {
    let Some(name) = path.file_name() else { return 0 };
    let Ok(entries) = fs::read_dir(directory_of(path)) else { return 0 };
    let own = std::process::id();
    let mut removed = 0;
    for entry in entries.flatten() {
        let file = entry.file_name();
        if let Some(pid) = temporary_owner(name, &file)
            && pid != own
            && !process_may_be_alive(pid)
            && fs::remove_file(entry.path()).is_ok()
        {
            removed += 1;
        }
    }
    removed
}

impl AtomicFile {
    /// Starts writing `path`: removes stale temporaries of it, then creates a fresh temporary file
    /// `.NAME.tmp-PID-N` in its directory (never an existing one).
    pub fn create(path: impl AsRef<Path>) -> Result<AtomicFile, AtomicWriteError> {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let path = path.as_ref();
        let error = |source| AtomicWriteError { stage: WriteStage::CreateTemporary, path: path.to_path_buf(), source };
        let name = path
            .file_name()
            .ok_or_else(|| error(io::Error::new(io::ErrorKind::InvalidInput, "the path does not name a file")))?;
        remove_stale_temporaries(path);
        let directory = directory_of(path);
        loop {
            let n = COUNTER.fetch_add(1, Ordering::Relaxed);
            let temporary = directory.join(format!("{}{}-{n}", temporary_prefix(name), std::process::id()));
            match OpenOptions::new().write(true).create_new(true).open(&temporary) {
                Ok(file) => {
                    let writer = Some(BufWriter::with_capacity(BUFFER, file));
                    return Ok(AtomicFile { path: path.to_path_buf(), temporary, writer });
                }
                // a file of this name left by an earlier process of the same id: take the next
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(error(e)),
            }
        }
    }

    /// The destination.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The temporary file being written.
    pub fn temporary_path(&self) -> &Path {
        &self.temporary
    }

    /// The buffered writer into the temporary file.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.writer.as_mut().expect("an uncommitted file has its writer")
    }

    /// Flushes and syncs the temporary file, renames it over the destination and syncs the
    /// directory (on Unix; a file system that cannot sync a directory is not an error, the file
    /// is in place). On error the temporary file is removed and the destination left as it was.
    pub fn commit(mut self) -> Result<(), AtomicWriteError> {
        let writer = self.writer.take().expect("committed once");
        let fail = |stage, source| AtomicWriteError { stage, path: self.path.clone(), source };
        let file = writer.into_inner().map_err(|e| fail(WriteStage::Write, e.into_error()));
        let synced = file.and_then(|file| file.sync_all().map_err(|e| fail(WriteStage::Write, e)));
        let renamed =
            synced.and_then(|()| fs::rename(&self.temporary, &self.path).map_err(|e| fail(WriteStage::Rename, e)));
        if let Err(e) = renamed {
            let _ = fs::remove_file(&self.temporary);
            return Err(e);
        }
        #[cfg(unix)]
        if let Ok(directory) = File::open(directory_of(&self.path)) {
            let _ = directory.sync_all();
        }
        Ok(())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.writer.take().is_some() {
            let _ = fs::remove_file(&self.temporary);
        }
    }
}

/// Writes `path` atomically through `body`, which gets the buffered writer of the temporary file
/// ([`AtomicFile`]); an error from `body` is reported as [`WriteStage::Write`], and on any error
/// the destination is left as it was.
pub fn write_atomically(
    path: impl AsRef<Path>,
    body: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>,
) -> Result<(), AtomicWriteError> {
    let mut file = AtomicFile::create(path)?;
    if let Err(source) = body(file.writer()).and_then(|()| file.writer().flush()) {
        return Err(AtomicWriteError { stage: WriteStage::Write, path: file.path.clone(), source });
    }
    file.commit()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ffi::OsStr;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("isotrace-atomic-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> =
            fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    }

    #[test]
    fn a_write_replaces_the_file_and_leaves_nothing_else() {
        let dir = scratch("replace");
        let path = dir.join("out.bin");
        fs::write(&path, b"old").unwrap();
        write_atomically(&path, |w| w.write_all(&[7u8; 3 << 20])).unwrap();
        assert_eq!(fs::read(&path).unwrap(), vec![7u8; 3 << 20]);
        assert_eq!(names(&dir), ["out.bin"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn until_committed_the_old_file_is_in_place_and_a_drop_removes_the_temporary() {
        let dir = scratch("drop");
        let path = dir.join("out.bin");
        fs::write(&path, b"old").unwrap();
        let mut file = AtomicFile::create(&path).unwrap();
        file.writer().write_all(b"new and longer").unwrap();
        file.writer().flush().unwrap();
        let temporary = file.temporary_path().to_path_buf();
        assert!(is_temporary_of(&path, temporary.file_name().unwrap()), "{}", temporary.display());
        assert_eq!(fs::read(&temporary).unwrap(), b"new and longer");
        assert_eq!(fs::read(&path).unwrap(), b"old");
        drop(file);
        assert_eq!(names(&dir), ["out.bin"]);
        let mut file = AtomicFile::create(&path).unwrap();
        file.writer().write_all(b"new").unwrap();
        file.commit().unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"new");
        assert_eq!(names(&dir), ["out.bin"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn errors_name_the_step_and_the_destination() {
        let dir = scratch("errors");
        let e = write_atomically(dir.join("no/such/dir/out.bin"), |_| Ok(())).unwrap_err();
        assert_eq!(e.stage, WriteStage::CreateTemporary);
        assert!(e.to_string().starts_with("cannot create a temporary file for ") && e.to_string().contains("out.bin"));
        let e = write_atomically(dir.join("x"), |_| Err(io::Error::other("disk full"))).unwrap_err();
        assert_eq!(e.stage, WriteStage::Write);
        assert!(e.to_string().contains("cannot write") && e.to_string().contains("disk full"), "{e}");
        // a directory in the way of the rename
        fs::create_dir_all(dir.join("taken").join("inside")).unwrap();
        let e = write_atomically(dir.join("taken"), |w| w.write_all(b"x")).unwrap_err();
        assert_eq!(e.stage, WriteStage::Rename, "{e}");
        assert_eq!(names(&dir), ["taken"], "the temporary file is gone");
        assert!(write_atomically(Path::new("/"), |_| Ok(())).is_err());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn temporary_names_are_recognized_exactly() {
        let path = Path::new("dir/mesh.ply");
        for (file, is) in [
            (".mesh.ply.tmp-123-0", true),
            (".mesh.ply.tmp-1-99", true),
            ("mesh.ply", false),
            (".mesh.ply.tmp-123", false),
            (".mesh.ply.tmp--0", false),
            (".mesh.ply.tmp-12a-0", false),
            (".other.ply.tmp-123-0", false),
            (".mesh.ply.tmp-123-0.bak", false),
        ] {
            assert_eq!(is_temporary_of(path, OsStr::new(file)), is, "{file}");
        }
    }

    #[test]
    fn stale_temporaries_of_dead_processes_are_removed_and_live_ones_kept() {
        if !Path::new("/proc/self").exists() {
            eprintln!("no /proc here: stale temporaries are never removed, nothing to test");
            return;
        }
        let dir = scratch("stale");
        let path = dir.join("film.ckpt");
        // a process id that no process has: above the kernel's pid_max (at most 2²²)
        let dead = 4_194_304 + 17;
        let own = std::process::id();
        // pid 1 always runs
        for pid in [dead, own, 1] {
            fs::write(dir.join(format!(".film.ckpt.tmp-{pid}-3")), b"partial").unwrap();
        }
        fs::write(dir.join(format!(".other.tmp-{dead}-3")), b"not ours").unwrap();
        write_atomically(&path, |w| w.write_all(b"whole")).unwrap();
        let mut expected =
            vec![".film.ckpt.tmp-1-3".to_string(), format!(".film.ckpt.tmp-{own}-3"), format!(".other.tmp-{dead}-3")];
        expected.sort();
        let mut left = names(&dir);
        left.retain(|n| n != "film.ckpt");
        assert_eq!(left, expected);
        assert_eq!(fs::read(&path).unwrap(), b"whole");
        assert_eq!(remove_stale_temporaries(&path), 0);
        fs::remove_dir_all(&dir).unwrap();
    }
}
