//! study.csv rows: `design,<parameter keys…>,<metric names…>,status,error`, one row per
//! design, ascending `design`. Numbers are written in Rust's shortest round-trip form (the
//! same bits always give the same text), a failed design leaves its metric cells empty and
//! names its reason in `error` (quoted as RFC 4180 when it holds a comma or a quote).

use std::io::BufRead;
use std::path::Path;

use crate::StudyError;

/// One finished design.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Design index.
    pub design: u64,
    /// Parameter values, in the study's order.
    pub values: Vec<f64>,
    /// Metric values, or why the design failed.
    pub outcome: Result<Vec<f64>, String>,
}

/// A study's CSV writer: knows how many metric columns a failed row leaves empty.
#[derive(Clone, Debug)]
pub struct Format {
    /// The header columns.
    pub columns: Vec<String>,
    /// Number of parameters.
    pub parameters: usize,
    /// Number of metrics.
    pub metrics: usize,
}

impl Format {
    /// The header line, with its newline.
    pub fn header(&self) -> String {
        let mut s = self.columns.join(",");
        s.push('\n');
        s
    }

    /// A row's line, with its newline.
    pub fn line(&self, row: &Row) -> String {
        let mut s = row.design.to_string();
        for v in &row.values {
            s.push(',');
            s.push_str(&v.to_string());
        }
        match &row.outcome {
            Ok(m) => {
                for v in m {
                    s.push(',');
                    s.push_str(&v.to_string());
                }
                s.push_str(",ok,\n");
            }
            Err(e) => {
                for _ in 0..self.metrics {
                    s.push(',');
                }
                s.push_str(",failed,");
                s.push_str(&quote(e));
                s.push('\n');
            }
        }
        s
    }
}

fn quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The design index of a CSV line (its first cell).
pub fn design_of(line: &str) -> Option<u64> {
    line.split(',').next()?.parse().ok()
}

/// Whether a line's status cell says `ok` (the cell after the metrics).
pub fn status_ok(line: &str, format: &Format) -> bool {
    line.split(',').nth(1 + format.parameters + format.metrics) == Some("ok")
}

/// The cells of a line that has no quoted cell before `error` (the numbers and the status).
pub fn numeric_cells(line: &str, format: &Format) -> Vec<f64> {
    line.split(',')
        .skip(1)
        .take(format.parameters + format.metrics)
        .map(|c| c.parse().unwrap_or(f64::NAN))
        .collect()
}

/// The complete rows of an existing study CSV, streamed in file order (its header must
/// equal `format`'s; rows must ascend by design). A last line without its newline (a write
/// cut short) is not a row.
pub struct ExistingRows {
    path: std::path::PathBuf,
    reader: std::io::BufReader<std::fs::File>,
    last: Option<u64>,
    line_number: usize,
    peeked: Option<(u64, String)>,
}

impl ExistingRows {
    /// Opens `path` and checks its header.
    pub fn open(path: &Path, format: &Format) -> Result<Self, StudyError> {
        let io = |source| StudyError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = std::fs::File::open(path).map_err(io)?;
        let mut reader = std::io::BufReader::new(file);
        let mut header = String::new();
        reader.read_line(&mut header).map_err(io)?;
        if header != format.header() {
            return Err(StudyError::Mismatch {
                path: path.to_path_buf(),
                reason: format!(
                    "its header ({}) is not this study's ({})",
                    header.trim_end(),
                    format.header().trim_end()
                ),
            });
        }
        Ok(Self {
            path: path.to_path_buf(),
            reader,
            last: None,
            line_number: 1,
            peeked: None,
        })
    }

    /// The next row (design, line with its newline), or None at the end.
    pub fn next_row(&mut self) -> Result<Option<(u64, String)>, StudyError> {
        if let Some(p) = self.peeked.take() {
            return Ok(Some(p));
        }
        let mut line = String::new();
        let n = self
            .reader
            .read_line(&mut line)
            .map_err(|source| StudyError::Io {
                path: self.path.clone(),
                source,
            })?;
        if n == 0 || !line.ends_with('\n') {
            return Ok(None);
        }
        self.line_number += 1;
        let Some(d) = design_of(&line) else {
            return Err(StudyError::Mismatch {
                path: self.path.clone(),
                reason: format!("line {} has no design index", self.line_number),
            });
        };
        if let Some(l) = self.last
            && d <= l
        {
            return Err(StudyError::Mismatch {
                path: self.path.clone(),
                reason: format!(
                    "design {d} on line {} is out of order (after {l})",
                    self.line_number
                ),
            });
        }
        self.last = Some(d);
        Ok(Some((d, line)))
    }

    /// The next row's design without taking it.
    pub fn peek_design(&mut self) -> Result<Option<u64>, StudyError> {
        if self.peeked.is_none() {
            self.peeked = self.next_row()?;
        }
        Ok(self.peeked.as_ref().map(|(d, _)| *d))
    }
}
