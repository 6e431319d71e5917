//! Bounded, regular reads: every file a graph names (and the graph itself)
//! must be a regular file no larger than [`MAX_INPUT_BYTES`], checked with
//! `stat` before it is opened, so `/dev/zero` is refused instead of filling
//! memory and a FIFO is refused instead of blocking the load.

use std::io::Read;
use std::path::Path;

/// The largest input file phonate reads, bytes (64 MiB): a tract table of a
/// million rows is a few tens of MB, so anything larger is a mistake.
pub const MAX_INPUT_BYTES: u64 = 64 << 20;

/// The bytes of `path`, refused unless it is a regular file of at most
/// [`MAX_INPUT_BYTES`]; the message names the path as given.
pub fn read_input_bytes(path: &Path) -> Result<Vec<u8>, String> {
    let shown = path.display();
    // `metadata` follows symlinks and never opens the file, so a FIFO cannot block here.
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read {shown}: {e}"))?;
    if !meta.is_file() {
        let what = if meta.is_dir() { "a directory" } else { "not a regular file (a device, FIFO or socket)" };
        return Err(format!("cannot read {shown}: it is {what}; phonate reads only regular files"));
    }
    if meta.len() > MAX_INPUT_BYTES {
        return Err(format!("cannot read {shown}: it is {} bytes, more than the {MAX_INPUT_BYTES} bytes (64 MiB) phonate reads", meta.len()));
    }
    let f = std::fs::File::open(path).map_err(|e| format!("cannot read {shown}: {e}"))?;
    // The file may have grown between stat and read: never take more than the limit.
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    f.take(MAX_INPUT_BYTES + 1).read_to_end(&mut bytes).map_err(|e| format!("cannot read {shown}: {e}"))?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(format!("cannot read {shown}: it grew past the {MAX_INPUT_BYTES} bytes (64 MiB) phonate reads"));
    }
    Ok(bytes)
}

/// The text of `path` ([`read_input_bytes`], then UTF-8 without a byte-order mark).
pub fn read_input_text(path: &Path) -> Result<String, String> {
    input_text(path, read_input_bytes(path)?)
}

/// `bytes` of `path` as UTF-8 text; a byte-order mark is how some editors
/// start UTF-8 files, not content.
pub fn input_text(path: &Path, bytes: Vec<u8>) -> Result<String, String> {
    let mut text = String::from_utf8(bytes).map_err(|e| format!("cannot read {}: not UTF-8 text ({e})", path.display()))?;
    if text.starts_with('\u{feff}') {
        text.drain(..'\u{feff}'.len_utf8());
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn when_reading_special_files_expect_refusal_before_any_read() {
        assert!(read_input_text(Path::new("/dev/zero")).unwrap_err().contains("not a regular file"));
        assert!(read_input_text(Path::new("/")).unwrap_err().contains("a directory"));
    }
}
