//! sweep.csv as a sweep goes: finished rows appended as they complete (rows of
//! runs that failed carry their error), rows of an earlier sweep kept for
//! `--resume`, and the stop flag that Ctrl-C sets so the runs in flight finish
//! and no new one starts.

use std::collections::HashMap;
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::outdir::{OutDir, OutFile};
use crate::CliError;

/// Set by SIGINT (or [`request_stop`]): no new run starts.
static STOP: AtomicBool = AtomicBool::new(false);

/// Asks a running sweep to stop after the runs in flight (what Ctrl-C does).
pub fn request_stop() {
    STOP.store(true, Ordering::SeqCst);
}

pub fn stop_requested() -> bool {
    STOP.load(Ordering::SeqCst)
}

/// The flag itself, for the library's sweep to check before each run.
pub fn stop_flag() -> &'static AtomicBool {
    &STOP
}

extern "C" fn on_sigint(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
    // A second Ctrl-C ends the process at once, as a user expects.
    // SAFETY: signal() is async-signal-safe and SIG_DFL is a valid disposition.
    unsafe {
        libc::signal(libc::SIGINT, libc::SIG_DFL);
    }
}

/// Catches Ctrl-C while it lives (the sweep), restoring the default after.
pub struct SigintGuard(libc::sighandler_t);

impl SigintGuard {
    pub fn install() -> SigintGuard {
        STOP.store(false, Ordering::SeqCst);
        // SAFETY: the handler only stores to an atomic and calls signal(), both async-signal-safe.
        let previous = unsafe { libc::signal(libc::SIGINT, on_sigint as *const () as libc::sighandler_t) };
        SigintGuard(previous)
    }
}

impl Drop for SigintGuard {
    fn drop(&mut self) {
        // SAFETY: restores the disposition signal() returned.
        unsafe {
            libc::signal(libc::SIGINT, self.0);
        }
    }
}

/// A CSV field, quoted when it holds a comma, quote or newline.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\"").replace('\n', " "))
    } else {
        s.to_string()
    }
}

/// The rows of an earlier sweep.csv that finished without error, by their
/// swept values as written: (header, key → row). Failed rows are run again.
pub fn previous_rows(text: &str, n_axes: usize) -> Result<(String, HashMap<String, String>), String> {
    let mut lines = text.lines();
    let header = lines.next().ok_or("the earlier sweep.csv is empty")?.to_string();
    let mut rows = HashMap::new();
    for l in lines {
        // A row ends with an empty `error` field when its run finished.
        if l.ends_with(',') {
            let key: Vec<&str> = l.splitn(n_axes + 1, ',').take(n_axes).collect();
            rows.insert(key.join(","), l.to_string());
        }
    }
    Ok((header, rows))
}

pub use phonate_api::sweep::Metrics;

/// A row of sweep.csv: one kept from an earlier sweep, or a run of this one.
#[derive(Clone)]
pub enum Row {
    Kept(String),
    Run { values: Vec<String>, result: Result<Metrics, String> },
}

impl Row {
    /// The row's line (with its newline) under `header` (the swept paths, the metric keys, `error`).
    fn line(&self, header: &[String], n_axes: usize) -> String {
        let (values, result) = match self {
            Row::Kept(l) => return format!("{l}\n"),
            Row::Run { values, result } => (values, result),
        };
        let mut row = values.clone();
        let keys = &header[n_axes..header.len() - 1];
        match result {
            Ok(m) => {
                row.extend(keys.iter().map(|k| m.iter().find(|(x, _)| x == k).and_then(|(_, v)| *v).map_or(String::new(), |v| format!("{v}"))));
                row.push(String::new());
            }
            Err(e) => {
                row.extend(keys.iter().map(|_| String::new()));
                row.push(csv_field(e));
            }
        }
        let mut l = row.join(",");
        l.push('\n');
        l
    }
}

/// sweep.csv of one sweep in its partial directory: the header is the first
/// finished run's (every run of a graph has the same keys) or the resumed
/// file's; rows that finish before it is known (failures) wait for it.
pub struct SweepCsv {
    file: std::io::BufWriter<OutFile>,
    axes: Vec<String>,
    header: Option<Vec<String>>,
    waiting: Vec<Row>,
    /// Every row, by combination index, for the sorted rewrite at the end.
    pub rows: Vec<Option<Row>>,
}

impl SweepCsv {
    pub fn open(od: &OutDir, axes: Vec<String>, n_rows: usize, header: Option<Vec<String>>) -> Result<SweepCsv, CliError> {
        let mut s = SweepCsv { file: od.create("sweep.csv")?, axes, header: None, waiting: Vec::new(), rows: vec![None; n_rows] };
        if let Some(h) = header {
            s.write_header(h).map_err(|e| od.failed(&format!("cannot write sweep.csv: {e}")))?;
        }
        Ok(s)
    }
    fn write_header(&mut self, header: Vec<String>) -> std::io::Result<()> {
        self.file.write_all(header.iter().map(|k| csv_field(k)).collect::<Vec<_>>().join(",").as_bytes())?;
        self.file.write_all(b"\n")?;
        for r in std::mem::take(&mut self.waiting) {
            self.file.write_all(r.line(&header, self.axes.len()).as_bytes())?;
        }
        self.header = Some(header);
        Ok(())
    }
    /// Appends row `idx` and flushes it, so a finished row is on disk as soon as its run ends.
    pub fn push(&mut self, idx: usize, row: Row) -> std::io::Result<()> {
        self.rows[idx] = Some(row.clone());
        if self.header.is_none() {
            if let Row::Run { result: Ok(m), .. } = &row {
                let h = self.axes.iter().cloned().chain(m.iter().map(|(k, _)| k.clone())).chain(["error".to_string()]).collect();
                self.waiting.push(row);
                self.write_header(h)?;
                return self.file.flush();
            }
            self.waiting.push(row);
            return Ok(());
        }
        let line = row.line(self.header.as_ref().expect("checked above"), self.axes.len());
        self.file.write_all(line.as_bytes())?;
        self.file.flush()
    }
    /// Rewrites sweep.csv with its rows in grid order (the first axis slowest); the row count.
    pub fn finish_sorted(mut self, od: &OutDir) -> Result<usize, CliError> {
        self.file.flush().map_err(|e| od.failed(&format!("cannot write sweep.csv: {e}")))?;
        drop(self.file);
        // Every run failed: no metric columns.
        let header = self.header.unwrap_or_else(|| self.axes.iter().cloned().chain(["error".to_string()]).collect());
        let mut text = header.iter().map(|k| csv_field(k)).collect::<Vec<_>>().join(",");
        text.push('\n');
        let mut n = 0;
        for r in self.rows.iter().flatten() {
            text.push_str(&r.line(&header, self.axes.len()));
            n += 1;
        }
        od.write("sweep.csv", text.as_bytes())?;
        Ok(n)
    }
}
