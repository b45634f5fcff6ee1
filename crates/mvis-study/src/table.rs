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
            s.push_str(&number(*v));
        }
        match &row.outcome {
            Ok(m) => {
                for v in m {
                    s.push(',');
                    s.push_str(&number(*v));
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

/// A number as study.csv writes it: Rust's shortest round-trip form, in scientific notation
/// below 1e-5 and from 1e16 on (so that 5e-324 is not a 320-digit decimal).
pub fn number(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || (1e-5..1e16).contains(&a) {
        v.to_string()
    } else {
        format!("{v:e}")
    }
}

/// Checks that a row of an existing CSV is one this study would write: the design index,
/// every parameter and (for `ok`) metric a number in study.csv's form, the status `ok` with
/// an empty error or `failed` with empty metrics and a reason.
pub fn check_line(line: &str, format: &Format) -> Result<(), String> {
    let body = line.strip_suffix('\n').unwrap_or(line);
    let fixed = 2 + format.parameters + format.metrics;
    let cells: Vec<&str> = body.splitn(fixed + 1, ',').collect();
    if cells.len() != fixed + 1 {
        return Err(format!(
            "{} cells where {} are expected",
            cells.len(),
            fixed + 1
        ));
    }
    let canonical = |c: &str| {
        c.parse::<f64>()
            .is_ok_and(|v| v.is_finite() && number(v) == c)
    };
    if cells[0].parse::<u64>().map(|d| d.to_string()) != Ok(cells[0].to_string()) {
        return Err(format!("{:?} is not a design index", cells[0]));
    }
    let params = &cells[1..1 + format.parameters];
    if let Some(c) = params.iter().find(|c| !canonical(c)) {
        return Err(format!(
            "parameter cell {c:?} is not a number as study.csv writes it"
        ));
    }
    let metrics = &cells[1 + format.parameters..fixed - 1];
    let (status, error) = (cells[fixed - 1], cells[fixed]);
    match status {
        "ok" if metrics.iter().all(|c| canonical(c)) && error.is_empty() => Ok(()),
        "failed"
            if metrics.iter().all(|c| c.is_empty())
                && !error.is_empty()
                && (!error.starts_with('"') || (error.len() >= 2 && error.ends_with('"'))) =>
        {
            Ok(())
        }
        "ok" => Err("an ok row needs every metric as a number and an empty error".into()),
        "failed" => Err("a failed row needs empty metrics and its reason".into()),
        other => Err(format!("status {other:?} is neither ok nor failed")),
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
    format: Format,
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
                    "its header {:?} is not this study's {:?}",
                    header,
                    format.header()
                ),
            });
        }
        Ok(Self {
            path: path.to_path_buf(),
            reader,
            last: None,
            line_number: 1,
            peeked: None,
            format: format.clone(),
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
        if let Err(why) = check_line(&line, &self.format) {
            return Err(StudyError::Mismatch {
                path: self.path.clone(),
                reason: format!(
                    "line {} is not a row of this study ({why}); remove the file or choose another --out",
                    self.line_number
                ),
            });
        }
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
