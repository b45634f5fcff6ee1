//! # mvis-report
//!
//! Tables and figures: `summary.json`, CSV, SVG plots. Every file is written atomically
//! (temporary sibling, then rename), so a failed run never leaves a half-written table.
//!
//! ```
//! use mvis_report::plot::{Chart, Series, render_svg};
//! let chart = Chart::new("t", "x [m]", "y [N]", vec![Series::solid("a", vec![(0.0, 0.0), (1.0, 2.0)])]);
//! let svg = render_svg(&[chart], 400, 300).unwrap();
//! assert!(svg.starts_with("<svg"));
//! ```

mod atomic;
pub mod campbell_report;
pub mod compare;
pub mod damper_report;
pub mod disturbance_report;
pub mod finite;
pub mod modes_report;
pub mod plot;
pub mod run_report;
pub mod transmissibility_report;
pub mod waterfall_report;

pub use atomic::{json_checked, process_alive, temporary_of, temporary_sibling, write_atomic};

use std::path::PathBuf;

/// Errors writing reports.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file could not be written. The OS error is the source (shown once, by the chain).
    #[error("{path}: cannot write")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A file could not be read. The OS error is the source.
    #[error("{path}: cannot read")]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A result is NaN or infinite: nothing meaningless is written.
    #[error(
        "{path}: {field} is not finite (NaN or infinite): the analysis produced a meaningless number, so the file is not written"
    )]
    NonFinite {
        /// The file that would have held it.
        path: PathBuf,
        /// Where in it (a JSON path, or a CSV column and line).
        field: String,
    },
    /// A CSV file is malformed.
    #[error("{path}: line {line}: {reason}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// Why.
        reason: String,
    },
    /// A figure or JSON document could not be rendered.
    #[error("rendering failed: {0}")]
    Plot(String),
}
