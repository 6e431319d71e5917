//! Phase 3, paths: where a relative path resolves, and the per-load file
//! cache through which nodes read the files their fields name.
//!
//! The rule, stated once (graphs/README.md and `phonate --help` repeat it): a
//! relative path written in a graph file resolves against that file's
//! directory; one given by `--set` resolves against the directory
//! [`super::LoadOptions::set_base_dir`] names (the CLI passes the working
//! directory, so a path typed in a shell means what the shell means), or the
//! graph's directory when that is None. The node kind reads the path itself
//! (`TABLE.csv#column` is the tract's syntax), through
//! [`crate::spec::BuildCtx::resolve`] and [`crate::spec::BuildCtx::read_text`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use super::LoadOptions;

/// `path` against `base` unless it is absolute.
pub(crate) fn resolve(base: &Path, path: &str) -> PathBuf {
    let p = Path::new(path);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}

/// The directory relative `--set` paths resolve against.
pub(crate) fn set_base_dir(opts: &LoadOptions, graph_dir: &Path) -> PathBuf {
    opts.set_base_dir.clone().unwrap_or_else(|| graph_dir.to_path_buf())
}

/// Reads a file as text; the message names the path as resolved.
pub(crate) fn read_file(path: &Path) -> Result<Arc<str>, String> {
    super::limits::read_input_text(path).map(Arc::from)
}

struct Entry {
    /// The file's bytes (text is decoded on request: a WAV is not text).
    bytes: Result<Arc<[u8]>, String>,
    /// Reads from disk (1: the entry is made by the read).
    reads: usize,
    /// Times a node asked for the file.
    requests: usize,
}

/// How one file of a load was used.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FileUse {
    pub path: PathBuf,
    pub reads: usize,
    pub requests: usize,
}

/// The files one load has read, by resolved path: each is read from disk once
/// (a failure too is kept, so it is reported the same way every time it is asked for).
#[derive(Default)]
pub struct FileCache {
    files: Mutex<BTreeMap<PathBuf, Entry>>,
}

impl FileCache {
    pub fn read_text(&self, path: &Path) -> Result<Arc<str>, String> {
        let bytes = self.read_bytes(path)?;
        super::limits::input_text(path, bytes.to_vec()).map(Arc::from)
    }
    pub fn read_bytes(&self, path: &Path) -> Result<Arc<[u8]>, String> {
        // A poisoned lock only means another build panicked; the map is still whole.
        let mut files = self.files.lock().unwrap_or_else(|p| p.into_inner());
        let e = files.entry(path.to_path_buf()).or_insert_with(|| Entry { bytes: super::limits::read_input_bytes(path).map(Arc::from), reads: 1, requests: 0 });
        e.requests += 1;
        e.bytes.clone()
    }
    /// Every file asked for, by path.
    pub fn uses(&self) -> Vec<FileUse> {
        let files = self.files.lock().unwrap_or_else(|p| p.into_inner());
        files.iter().map(|(p, e)| FileUse { path: p.clone(), reads: e.reads, requests: e.requests }).collect()
    }
}

impl std::fmt::Debug for FileCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.uses().into_iter().map(|u| u.path)).finish()
    }
}
