//! Writing files so that a reader never sees a half-written one: write a temporary sibling,
//! flush it, then rename over the target.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::ReportError;

/// Writes `bytes` to `path` atomically (temporary file in the same folder, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    if path.extension().is_some_and(|e| e == "csv")
        && let Some(field) = non_finite_csv_cell(bytes)
    {
        return Err(ReportError::NonFinite {
            path: path.to_path_buf(),
            field,
        });
    }
    let err = |source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    };
    let tmp = temporary_sibling(path);
    let result = (|| {
        // A fresh file, never through a symlink left at the temporary name.
        let _ = std::fs::remove_file(&tmp);
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        // Best effort: the write's own error is returned below; a temporary that was never
        // created has nothing to remove.
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(err)
}

/// The temporary file [`write_atomic`] writes before renaming it over `path`:
/// `.<name>.mvis-partial-<pid>` in the same folder (so that no user file is taken for one
/// that a killed run left; also used by writers that stream a file and
/// rename it at the end).
pub fn temporary_sibling(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.mvis-partial-{}", std::process::id()))
}

/// The file a [`temporary_sibling`] named `name` stands for, and the pid of the process that
/// made it: `.summary.json.mvis-partial-123` is `("summary.json", 123)`; `None` for any
/// other name.
pub fn temporary_of(name: &str) -> Option<(&str, u32)> {
    let (stem, pid) = name.rsplit_once(".mvis-partial-")?;
    let target = stem.strip_prefix('.').filter(|t| !t.is_empty())?;
    // Digits only: `parse` would also take `+5`.
    if !pid.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    Some((target, pid.parse().ok()?))
}

/// Whether process `pid` exists on this machine (assumed so where there is no `/proc` to
/// tell).
pub fn process_alive(pid: u32) -> bool {
    !Path::new("/proc").is_dir() || Path::new(&format!("/proc/{pid}")).exists()
}

/// The first CSV cell that holds NaN or an infinity ("column x, line n"), if any.
pub(crate) fn non_finite_csv_cell(bytes: &[u8]) -> Option<String> {
    let text = std::str::from_utf8(bytes).ok()?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next()?.split(',').collect();
    for (n, line) in lines.enumerate() {
        for (c, cell) in line.split(',').enumerate() {
            let v = cell.trim().trim_start_matches(['+', '-']);
            if v.eq_ignore_ascii_case("nan")
                || v.eq_ignore_ascii_case("inf")
                || v.eq_ignore_ascii_case("infinity")
            {
                return Some(format!(
                    "column {} on line {}",
                    header.get(c).copied().unwrap_or("?"),
                    n + 2
                ));
            }
        }
    }
    None
}

/// Serialises `value` as pretty JSON, refusing a non-finite number anywhere in it (named by
/// its path) instead of writing it as `null`.
pub fn json_checked<T: serde::Serialize + ?Sized>(
    path: &Path,
    value: &T,
) -> Result<String, ReportError> {
    if let Some(field) = crate::finite::first_non_finite(value) {
        return Err(ReportError::NonFinite {
            path: path.to_path_buf(),
            field,
        });
    }
    serde_json::to_string_pretty(value).map_err(|e| ReportError::Plot(e.to_string()))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn a_csv_with_a_nan_cell_is_refused_and_nothing_is_written() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.csv");
        let e = write_atomic(&p, b"f_hz,db\n1,2\n3,NaN\n").unwrap_err();
        assert!(e.to_string().contains("column db on line 3"), "{e}");
        assert!(std::fs::read_dir(dir.path()).unwrap().next().is_none());
        write_atomic(&p, b"f_hz,db\n1,-2e-3\n").unwrap();
    }
}
