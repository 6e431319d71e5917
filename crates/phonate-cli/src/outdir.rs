//! Output directories that hold one run: every command that writes `--out`
//! writes into a hidden directory beside it and renames it into place when
//! every file is complete, under a lock that a second run into the same
//! `--out` cannot take.
//!
//! So `--out` holds the complete outputs of the previous run or of the new
//! one, never a mix: a failure (a full disk, an error, Ctrl-C before the
//! rename) leaves the previous outputs in place, and files of an earlier run
//! that the new one does not write (a WAV of a renamed probe) are gone with
//! the old directory. Between the two renames of [`OutDir::commit`] `--out`
//! is briefly absent (std has no atomic directory exchange); it never holds
//! a partial run.

use std::cell::Cell;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::CliError;

/// The output directory of one command, locked from [`OutDir::begin`] until
/// it is committed or dropped (a drop removes the partial files).
pub struct OutDir {
    out: PathBuf,
    partial: PathBuf,
    parent: PathBuf,
    name: String,
    committed: bool,
    // Held for the lock; the OS releases it when the process ends, however it ends.
    _lock: File,
}

impl OutDir {
    /// Locks `out` and makes the partial directory beside it, before any
    /// work: an `--out` that cannot be written or that another run is
    /// writing is bad input (exit 2) found before the simulation.
    pub fn begin(out: &Path) -> Result<OutDir, CliError> {
        if out.exists() && !out.is_dir() {
            return Err(CliError::BadInput(format!("--out {} is an existing file, not a directory", out.display())));
        }
        let (parent, name) = split(out)?;
        std::fs::create_dir_all(&parent).map_err(|e| CliError::BadInput(format!("--out {}: cannot create {}: {e}", out.display(), parent.display())))?;
        let lock_path = parent.join(format!(".{name}.lock"));
        let lock = File::options().create(true).truncate(false).write(true).open(&lock_path).map_err(|e| CliError::BadInput(format!("--out {}: cannot write in {}: {e}", out.display(), parent.display())))?;
        match try_lock_for(&lock, std::time::Duration::from_secs(1)) {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(CliError::BadInput(format!("--out {} is being written by another phonate run (it holds {}); wait for it or choose another --out", out.display(), lock_path.display())));
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(CliError::BadInput(format!("--out {}: cannot lock {}: {e}", out.display(), lock_path.display()))),
        }
        remove_stale(&parent, &name);
        let partial = parent.join(format!(".{name}.partial-{}", std::process::id()));
        std::fs::create_dir(&partial).map_err(|e| CliError::BadInput(format!("--out {}: cannot write in {}: {e}", out.display(), parent.display())))?;
        Ok(OutDir { out: out.to_path_buf(), partial, parent, name, committed: false, _lock: lock })
    }

    /// Where the command writes its files until [`OutDir::commit`].
    pub fn path(&self) -> &Path {
        &self.partial
    }

    /// The path `file` will have once committed (for messages).
    pub fn final_path(&self, file: &str) -> PathBuf {
        self.out.join(file)
    }

    /// A file in the partial directory; writes count against the test hook's budget.
    pub fn create(&self, file: &str) -> Result<std::io::BufWriter<OutFile>, CliError> {
        let p = self.partial.join(file);
        let f = File::create(&p).map_err(|e| self.failed(&format!("cannot create {file}: {e}")))?;
        Ok(std::io::BufWriter::with_capacity(1 << 16, OutFile { file: f }))
    }

    /// Writes a whole file into the partial directory.
    pub fn write(&self, file: &str, bytes: &[u8]) -> Result<(), CliError> {
        let mut w = self.create(file)?;
        w.write_all(bytes).and_then(|_| w.flush()).map_err(|e| self.failed(&format!("cannot write {file}: {e}")))
    }

    /// A failure while writing: exit 1, saying that `--out` keeps what it had.
    pub fn failed(&self, what: &str) -> CliError {
        let kept = if self.out.exists() { "it still holds the previous outputs, complete" } else { "it was not created" };
        CliError::Failure(format!("{what}; nothing was written to --out {}: {kept}", self.out.display()))
    }

    /// Runs `write` on the partial directory, then commits it; an error from
    /// `write` leaves `--out` as it was and says so.
    pub fn finish<T>(self, write: impl FnOnce(&OutDir) -> Result<T, CliError>) -> Result<T, CliError> {
        match write(&self) {
            Ok(v) => {
                self.commit()?;
                Ok(v)
            }
            Err(CliError::Failure(m)) if !m.contains("nothing was written to --out") => Err(self.failed(&m)),
            Err(e) => Err(e),
        }
    }

    /// Moves the complete partial directory into place of `--out`.
    pub fn commit(mut self) -> Result<(), CliError> {
        let old = self.parent.join(format!(".{}.old-{}", self.name, std::process::id()));
        let had_old = self.out.exists();
        if had_old {
            std::fs::rename(&self.out, &old).map_err(|e| self.failed(&format!("cannot move the previous outputs aside: {e}")))?;
        }
        if let Err(e) = std::fs::rename(&self.partial, &self.out) {
            if had_old {
                let _ = std::fs::rename(&old, &self.out);
            }
            return Err(self.failed(&format!("cannot move the new outputs into place: {e}")));
        }
        self.committed = true;
        if had_old {
            // The new outputs are in place; an old directory left behind is only litter.
            let _ = std::fs::remove_dir_all(&old);
        }
        Ok(())
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.partial);
        }
    }
}

/// Takes the lock, retrying for `patience`: a child process that another
/// thread is starting holds a copy of every descriptor until it executes, so a
/// lock just released can read as held for a moment under load.
fn try_lock_for(lock: &File, patience: std::time::Duration) -> Result<(), std::fs::TryLockError> {
    let until = std::time::Instant::now() + patience;
    loop {
        match lock.try_lock() {
            Err(std::fs::TryLockError::WouldBlock) if std::time::Instant::now() < until => std::thread::sleep(std::time::Duration::from_millis(10)),
            other => return other,
        }
    }
}

/// `out`'s parent directory and file name; `--out .` names the directory it is.
fn split(out: &Path) -> Result<(PathBuf, String), CliError> {
    let full = if out.exists() { out.canonicalize().map_err(|e| CliError::BadInput(format!("--out {}: {e}", out.display())))? } else { out.to_path_buf() };
    let name = full.file_name().map(|n| n.to_string_lossy().into_owned());
    let Some(name) = name.filter(|n| n != "." && n != "..") else {
        return Err(CliError::BadInput(format!("--out {} names no directory phonate can replace; give a directory name", out.display())));
    };
    let parent = full.parent().filter(|p| !p.as_os_str().is_empty()).map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    Ok((parent, name))
}

/// Partial and old directories of runs that ended without cleaning up: while
/// we hold the lock, no live run owns them.
fn remove_stale(parent: &Path, name: &str) {
    let (partial, old) = (format!(".{name}.partial-"), format!(".{name}.old-"));
    for e in std::fs::read_dir(parent).into_iter().flatten().flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        if (n.starts_with(&partial) || n.starts_with(&old)) && e.path().is_dir() {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

thread_local! {
    /// Test hook: bytes this thread may still write through [`OutFile`]s.
    static WRITE_BUDGET: Cell<Option<u64>> = const { Cell::new(None) };
}

/// Makes writes on this thread fail (as a full disk does) after `bytes`
/// more bytes; None lifts the limit. For tests of what a failed write leaves.
#[doc(hidden)]
pub fn fail_writes_after(bytes: Option<u64>) {
    WRITE_BUDGET.with(|b| b.set(bytes));
}

/// A file of an [`OutDir`].
pub struct OutFile {
    file: File,
}

impl Write for OutFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let allowed = WRITE_BUDGET.with(|b| match b.get() {
            None => Ok(buf.len()),
            Some(0) => Err(std::io::Error::new(std::io::ErrorKind::StorageFull, "no space left on device (test hook)")),
            Some(n) => {
                let k = (n as usize).min(buf.len());
                b.set(Some(n - k as u64));
                Ok(k)
            }
        })?;
        self.file.write(&buf[..allowed])
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

impl std::io::Seek for OutFile {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.file.seek(pos)
    }
}
