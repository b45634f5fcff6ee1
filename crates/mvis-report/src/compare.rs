//! `mvis compare`: a transmissibility regression check between two `transmissibility.csv`
//! files, for users' CI.
//!
//! Rows are matched on (kind, method, input, output, excitation_amplitude, frequency_hz),
//! amplitude and frequency within a relative tolerance (an Excel round trip keeps 15
//! digits). Magnitudes are compared on the scale of the curve: a golden row at or above
//! `floor_db` below its input column's peak (the largest |T| of the same kind, method, input
//! and amplitude) is compared in dB, with its phase and THD; a row below the floor is
//! compared in absolute terms, |T_new − T_golden| ≤ 10^(−floor/20)·peak, and its phase and
//! THD are not compared (they are round-off there). Every failing row is ranked by its
//! significance (deviation over tolerance), so a physical change heads the report.
//!
//! The golden file is read whole into a compact index; the new file is streamed against it,
//! keeping only the worst rows, so memory grows with the golden alone.

use std::collections::{BTreeMap, BinaryHeap, HashMap, HashSet};
use std::io::BufRead;
use std::path::{Path, PathBuf};

use crate::ReportError;

/// Comparison settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompareOptions {
    /// Magnitude tolerance above the floor \[dB\].
    pub tolerance_db: f64,
    /// Phase tolerance above the floor \[deg\].
    pub tolerance_deg: f64,
    /// THD tolerance above the floor (absolute, as a fraction: 0.01 = 1 % THD).
    pub tolerance_thd: f64,
    /// Rows this far below their input column's peak are compared in absolute terms \[dB\].
    pub floor_db: f64,
    /// Rows more than this below the largest output of their input column at their
    /// frequency have their THD left out \[dB\]: the summaries' rule ([`crate::transmissibility_report::THD_FLOOR_DB`]), where a
    /// stepped sine's THD divides its fit's noise by a tiny fundamental.
    pub thd_floor_db: f64,
    /// Relative tolerance for matching frequencies and amplitudes.
    pub match_tolerance: f64,
    /// Whether rows of the new file that the golden lacks fail the comparison.
    pub strict: bool,
    /// How many of the worst rows to keep.
    pub keep_worst: usize,
}

impl Default for CompareOptions {
    fn default() -> Self {
        Self {
            tolerance_db: 0.1,
            tolerance_deg: 1.0,
            tolerance_thd: 0.01,
            floor_db: 80.0,
            thd_floor_db: crate::transmissibility_report::THD_FLOOR_DB,
            match_tolerance: 1e-9,
            strict: false,
            keep_worst: 100,
        }
    }
}

/// The methods a transmissibility CSV may hold.
pub const METHODS: [&str; 4] = [
    "linear",
    "equivalent_linear",
    "time_domain",
    "harmonic_balance",
];

/// One parsed row.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Row {
    pair: u32,
    amplitude: f64,
    frequency_hz: f64,
    magnitude: f64,
    phase_deg: f64,
    /// THD (double: a file compared with itself gives Δ THD = 0, where a single-precision
    /// copy gave its rounding, 5e-7).
    thd: f64,
    line: u32,
    /// The peak |T| of the row's input column (same kind, method, input, amplitude).
    peak: f64,
    /// The largest |T| of the column at the row's frequency (the THD floor's reference, as
    /// summary.json's `max_thd` takes it).
    peak_here: f64,
    status: Status,
}

/// The (kind, method, input, output) names, interned by their "kind,method,input,output"
/// text (looked up without allocating).
#[derive(Default)]
struct Pairs {
    names: Vec<String>,
    ids: HashMap<String, u32>,
}

impl Pairs {
    fn id(&mut self, key: &str) -> u32 {
        if let Some(i) = self.ids.get(key) {
            return *i;
        }
        let i = self.names.len() as u32;
        self.ids.insert(key.to_string(), i);
        self.names.push(key.to_string());
        i
    }

    fn parts(&self, id: u32) -> Vec<&str> {
        self.names[id as usize].split(',').collect()
    }

    fn label(&self, id: u32) -> String {
        let p = self.parts(id);
        format!("{} {} {}→{}", p[0], p[1], p[2], p[3])
    }

    /// "kind,method,input" of a pair: its input column. A sensor output's column is its
    /// quantity's at that input ("kind,method,input,sensor:<name>:<quantity>", the three
    /// axes of one unit): the outputs of one input are in different units there, and a jitter
    /// in rad 100 dB below an acceleration in m/s² must still be compared in dB.
    fn column(&self, id: u32) -> &str {
        let n = &self.names[id as usize];
        let cut = n.rfind(',').unwrap_or(n.len());
        if n[cut..].starts_with(",sensor:") {
            // Drop the axis suffix `_x|_y|_z`.
            &n[..n.len().saturating_sub(2)]
        } else {
            &n[..cut]
        }
    }
}

/// A streaming reader of a transmissibility CSV: checks the header, yields rows.
struct CsvReader<R: BufRead> {
    path: PathBuf,
    input: R,
    buf: String,
    key: String,
    line_no: usize,
    width: usize,
    /// The index of the `settled` column, if the file has one.
    settled_col: Option<usize>,
    /// The index of the `stable` column, if the file has one.
    stable_col: Option<usize>,
}

fn bad(path: &Path, line: usize, reason: impl Into<String>) -> ReportError {
    ReportError::Csv {
        path: path.to_path_buf(),
        line,
        reason: reason.into(),
    }
}

/// What a row's numbers are: a steady response, or not (`settled` and `stable` columns).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Status {
    /// A steady response (or a file without the columns).
    Settled,
    /// A stepped sine's last estimate (`settled = false`, with numbers).
    Unsettled,
    /// An unstable periodic solution of harmonic balance (`stable = false`, with numbers).
    Unstable,
    /// No numbers (harmonic balance without convergence: empty magnitude, phase and THD).
    Failed,
}

impl Status {
    fn name(self) -> &'static str {
        match self {
            Self::Settled => "settled",
            Self::Unsettled => "did not settle",
            Self::Unstable => "unstable",
            Self::Failed => "failed (no numbers)",
        }
    }
}

/// The numbers of one data row (its key is the reader's `key`).
#[derive(Clone, Copy)]
struct Fields {
    frequency_hz: f64,
    amplitude: f64,
    magnitude: f64,
    phase_deg: f64,
    thd: f64,
    /// The `settled` and `stable` columns.
    status: Status,
}

impl CsvReader<std::io::BufReader<std::fs::File>> {
    fn open(path: &Path) -> Result<Self, ReportError> {
        let file = std::fs::File::open(path).map_err(|source| ReportError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let mut r = Self {
            path: path.to_path_buf(),
            input: std::io::BufReader::with_capacity(1 << 16, file),
            buf: String::new(),
            key: String::new(),
            line_no: 0,
            width: 0,
            settled_col: None,
            stable_col: None,
        };
        r.header()?;
        Ok(r)
    }
}

impl<R: BufRead> CsvReader<R> {
    /// Reads the next line into `buf` (without its line ending); false at the end.
    fn read_line(&mut self) -> Result<bool, ReportError> {
        self.buf.clear();
        match self.input.read_line(&mut self.buf) {
            Ok(0) => Ok(false),
            Ok(_) => {
                self.line_no += 1;
                while self.buf.ends_with('\n') || self.buf.ends_with('\r') {
                    self.buf.pop();
                }
                Ok(true)
            }
            Err(e) => Err(bad(
                &self.path,
                self.line_no + 1,
                format!("cannot be read as UTF-8 text: {e}"),
            )),
        }
    }

    fn header(&mut self) -> Result<(), ReportError> {
        let path = self.path.clone();
        if !self.read_line()? {
            return Err(bad(&path, 1, "the file is empty (no header)"));
        }
        // Excel's "CSV UTF-8" starts with a byte-order mark.
        let first = self.buf.trim_start_matches('\u{feff}').to_string();
        if first.contains('\r') {
            return Err(bad(
                &path,
                1,
                "the lines end with a carriage return only (classic Mac line endings): save the file with \\n or \\r\\n line endings",
            ));
        }
        let cols: Vec<&str> = first.split(',').map(str::trim).collect();
        let contract = crate::transmissibility_report::CONTRACT_COLUMNS;
        if cols.len() < contract.len() || cols[..contract.len()] != contract {
            return Err(bad(
                &path,
                1,
                format!(
                    "expected a header starting `{}`, found `{}`",
                    contract.join(","),
                    first.chars().take(120).collect::<String>()
                ),
            ));
        }
        self.width = cols.len();
        self.settled_col = cols.iter().position(|c| *c == "settled");
        self.stable_col = cols.iter().position(|c| *c == "stable");
        Ok(())
    }

    /// The next data row: its line number and numbers; its key is left in `self.key`.
    fn next_row(&mut self) -> Result<Option<(usize, Fields)>, ReportError> {
        loop {
            if !self.read_line()? {
                return Ok(None);
            }
            let n = self.line_no;
            let line = self.buf.as_str();
            if line.trim().is_empty() {
                continue;
            }
            let mut c: [&str; 9] = [""; 9];
            let mut settled_cell = "";
            let mut stable_cell = "";
            let mut count = 0;
            for (k, part) in line.split(',').enumerate() {
                if k < 9 {
                    c[k] = part.trim();
                }
                if Some(k) == self.settled_col {
                    settled_cell = part.trim();
                }
                if Some(k) == self.stable_col {
                    stable_cell = part.trim();
                }
                count = k + 1;
            }
            if count != self.width {
                return Err(bad(
                    &self.path,
                    n,
                    format!("expected {} columns, found {count}", self.width),
                ));
            }
            for (v, what) in [
                (c[0], "kind"),
                (c[1], "method"),
                (c[2], "input"),
                (c[3], "output"),
            ] {
                if v.is_empty() {
                    return Err(bad(&self.path, n, format!("{what} is empty")));
                }
            }
            if c[0] != "force" && c[0] != "motion" {
                return Err(bad(
                    &self.path,
                    n,
                    format!("kind `{}` is not force or motion", c[0]),
                ));
            }
            if !METHODS.contains(&c[1]) {
                return Err(bad(
                    &self.path,
                    n,
                    format!("method `{}` is not one of {}", c[1], METHODS.join(", ")),
                ));
            }
            let axes: [&str; 6] = if c[0] == "force" {
                ["fx", "fy", "fz", "mx", "my", "mz"]
            } else {
                ["x", "y", "z", "rx", "ry", "rz"]
            };
            for (v, what) in [(c[2], "input"), (c[3], "output")] {
                // An output may be a sensor's (`sensor:<name>:<quantity>`, issue 16).
                if !(axes.contains(&v) || what == "output" && is_sensor_output(v)) {
                    return Err(bad(
                        &self.path,
                        n,
                        format!(
                            "{what} `{v}` is not a {} axis ({}){}",
                            c[0],
                            axes.join(" "),
                            if what == "output" {
                                " nor a sensor output (sensor:<name>:<quantity>)"
                            } else {
                                ""
                            }
                        ),
                    ));
                }
            }
            let settled = match (self.settled_col, settled_cell) {
                (None, _) | (Some(_), "true") => true,
                (Some(_), "false") => false,
                (Some(_), other) => {
                    return Err(bad(
                        &self.path,
                        n,
                        format!("settled `{other}` is not true or false"),
                    ));
                }
            };
            // An unstable periodic solution (`stable = false`) is not a response the system
            // settles on: a status of its own, compared with the golden's.
            let unstable = match stable_cell {
                "" | "true" => false,
                "false" => true,
                other => {
                    return Err(bad(
                        &self.path,
                        n,
                        format!("stable `{other}` is not true, false or empty"),
                    ));
                }
            };
            let path = &self.path;
            let num = |s: &str, what: &str| -> Result<f64, ReportError> {
                let v: f64 = s
                    .parse()
                    .map_err(|_| bad(path, n, format!("{what} `{s}` is not a number")))?;
                if !v.is_finite() {
                    return Err(bad(
                        path,
                        n,
                        format!("{what} is {s}: a transmissibility file holds finite numbers only"),
                    ));
                }
                Ok(v)
            };
            // A failed point (harmonic balance without convergence) has no numbers and
            // `settled = false`: a status of its own, never a value.
            let failed = c[6].is_empty() && c[7].is_empty() && c[8].is_empty();
            if failed && settled && !unstable {
                return Err(bad(
                    path,
                    n,
                    "magnitude, phase_deg and thd are empty but settled is not false",
                ));
            }
            let value = |s: &str, what: &str| if failed { Ok(0.0) } else { num(s, what) };
            let status = if failed {
                Status::Failed
            } else if unstable {
                Status::Unstable
            } else if settled {
                Status::Settled
            } else {
                Status::Unsettled
            };
            let f = Fields {
                frequency_hz: num(c[4], "frequency_hz")?,
                amplitude: num(c[5], "excitation_amplitude")?,
                magnitude: value(c[6], "magnitude")?,
                phase_deg: value(c[7], "phase_deg")?,
                thd: value(c[8], "thd")?,
                status,
            };
            if f.thd < 0.0 {
                return Err(bad(path, n, "thd must not be negative"));
            }
            if !(f.frequency_hz > 0.0) {
                return Err(bad(path, n, "frequency_hz must be positive"));
            }
            if f.magnitude < 0.0 {
                return Err(bad(path, n, "magnitude must not be negative"));
            }
            self.key.clear();
            for (k, part) in c[..4].iter().enumerate() {
                if k > 0 {
                    self.key.push(',');
                }
                self.key.push_str(part);
            }
            return Ok(Some((n, f)));
        }
    }
}

/// Checks a transmissibility CSV for what `compare` rejects (non-finite values, malformed
/// rows, duplicate rows): used before a golden file is written.
pub fn validate_csv(path: &Path, match_tolerance: f64) -> Result<usize, ReportError> {
    let (golden, _) = Golden::read(path, match_tolerance)?;
    Ok(golden.rows.len())
}

/// One compared row, as reported.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Deviation {
    /// kind, method, input→output.
    pub pair: String,
    /// \[Hz\].
    pub frequency_hz: f64,
    /// Excitation amplitude.
    pub excitation_amplitude: f64,
    /// Golden |T| \[dB\] (−999 for a structural zero; none for a failed point, which has no
    /// numbers).
    pub golden_db: Option<f64>,
    /// New |T| \[dB\] (as `golden_db`).
    pub new_db: Option<f64>,
    /// New − golden \[dB\] (none where a side has no numbers or is a structural zero).
    pub delta_db: Option<f64>,
    /// New − golden phase, wrapped to ±180 \[deg\] (0 where phase is not compared).
    pub delta_deg: f64,
    /// New − golden THD.
    pub delta_thd: f64,
    /// `db` (above the floor), `absolute` (below it: |Δ|T|| against the floor), `status`
    /// (the row's status changed: a failure, its numbers not compared) or `failed` (no
    /// numbers in either file, as in the golden: not a deviation).
    pub compared: &'static str,
    /// The golden row's status: `settled`, `did not settle` (a stepped sine's last
    /// estimate), `unstable` (harmonic balance's unstable periodic solution) or `failed (no
    /// numbers)`.
    pub golden_status: &'static str,
    /// The new row's status.
    pub new_status: &'static str,
    /// Deviation over tolerance (> 1 fails).
    pub significance: f64,
    /// Line in the golden file.
    pub golden_line: usize,
    /// Line in the new file.
    pub new_line: usize,
}

/// The largest change of one diagonal pair (input = output), in dB.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PairChange {
    /// kind, method, input→output.
    pub pair: String,
    /// Excitation amplitude.
    pub excitation_amplitude: f64,
    /// The largest |new − golden| over the pair's rows compared in dB, with its sign \[dB\].
    pub delta_db: f64,
    /// Where \[Hz\].
    pub frequency_hz: f64,
    /// The golden's peak |T| of the pair \[dB\].
    pub golden_peak_db: f64,
    /// The new file's peak |T| of the pair, over the rows matched \[dB\].
    pub new_peak_db: f64,
}

/// The comparison.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Comparison {
    /// Rows compared.
    pub compared: usize,
    /// … of which in dB (above the floor).
    pub compared_db: usize,
    /// … of which in absolute terms (below the floor).
    pub compared_absolute: usize,
    /// Rows whose phase and THD were not compared (below the floor).
    pub phase_skipped: usize,
    /// Rows compared in dB whose THD was not compared (more than `thd_floor_db` below the
    /// largest output of their input column at their frequency).
    pub thd_skipped: usize,
    /// Rows whose status (settled, did not settle, unstable, failed) differs from the
    /// golden's: each a failure.
    pub status_changed: usize,
    /// Rows beyond tolerance.
    pub failures: usize,
    /// How many golden rows the new file lacks.
    pub missing_count: usize,
    /// The first missing rows, with the nearest frequency the new file has for the pair.
    pub missing: Vec<String>,
    /// How many rows of the new file the golden lacks.
    pub extra_count: usize,
    /// The first extra rows.
    pub extra: Vec<String>,
    /// The worst rows, most significant first.
    pub worst: Vec<Deviation>,
    /// Each diagonal pair's largest change and peaks, in the golden's order: the design's own
    /// response, which the worst rows (ranked by deviation over tolerance, so often
    /// cross-couplings far below it) may not show.
    pub diagonal: Vec<PairChange>,
    /// Set when the two files hold different kinds (force against motion).
    pub kinds_differ: Option<String>,
    /// How many rows of the new file did not settle (`settled` false, or `stable` false: an
    /// unstable periodic solution, or no numbers) where the golden's did, or where the
    /// golden has no row: their numbers are not a steady response, so the comparison fails
    /// on them. A row as unsettled (or unstable, or failed) as the golden's is compared on
    /// its numbers (a golden may hold a jump's unstable branch).
    pub unsettled_count: usize,
    /// The first unsettled rows.
    pub unsettled: Vec<String>,
    /// Whether the comparison passes.
    pub pass: bool,
}

struct Golden {
    pairs: Pairs,
    /// By pair, rows sorted by (amplitude, frequency).
    rows: Vec<Row>,
    by_pair: HashMap<u32, std::ops::Range<usize>>,
    kinds: BTreeMap<String, usize>,
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs())
}

impl Golden {
    fn read(path: &Path, rel: f64) -> Result<(Self, usize), ReportError> {
        let mut r = CsvReader::open(path)?;
        let mut pairs = Pairs::default();
        let mut rows = Vec::new();
        let mut kinds = BTreeMap::new();
        while let Some((line, f)) = r.next_row()? {
            let kind = r.key.split(',').next().unwrap_or("").to_string();
            *kinds.entry(kind).or_insert(0) += 1;
            let pair = pairs.id(&r.key);
            rows.push(Row {
                pair,
                amplitude: f.amplitude,
                frequency_hz: f.frequency_hz,
                magnitude: f.magnitude,
                phase_deg: f.phase_deg,
                thd: f.thd,
                line: line as u32,
                peak: 0.0,
                peak_here: 0.0,
                status: f.status,
            });
        }
        if rows.is_empty() {
            return Err(bad(
                path,
                r.line_no.max(1),
                "the file has a header but no data rows",
            ));
        }
        // In place (a stable sort would need half the rows again in memory).
        rows.sort_unstable_by(|a, b| {
            a.pair
                .cmp(&b.pair)
                .then(a.amplitude.total_cmp(&b.amplitude))
                .then(a.frequency_hz.total_cmp(&b.frequency_hz))
        });
        for w in rows.windows(2) {
            if w[0].pair == w[1].pair
                && close(w[0].amplitude, w[1].amplitude, rel)
                && close(w[0].frequency_hz, w[1].frequency_hz, rel)
            {
                return Err(bad(
                    path,
                    w[1].line.max(w[0].line) as usize,
                    format!(
                        "duplicate row: {} at {} Hz, amplitude {} is also on line {}",
                        pairs.label(w[0].pair),
                        w[0].frequency_hz,
                        w[0].amplitude,
                        w[1].line.min(w[0].line)
                    ),
                ));
            }
        }
        let mut by_pair = HashMap::new();
        let mut start = 0;
        for i in 1..=rows.len() {
            if i == rows.len() || rows[i].pair != rows[start].pair {
                by_pair.insert(rows[start].pair, start..i);
                start = i;
            }
        }
        // Each input column's peak over its frequencies (the magnitude floor's reference) and
        // at each frequency (the THD floor's), in one pass.
        let mut peak: HashMap<(&str, u64), f64> = HashMap::new();
        let mut here: HashMap<(&str, u64, u64), f64> = HashMap::new();
        for row in &rows {
            let (col, amp) = (pairs.column(row.pair), row.amplitude.to_bits());
            for e in [
                peak.entry((col, amp)).or_insert(0.0),
                here.entry((col, amp, row.frequency_hz.to_bits()))
                    .or_insert(0.0),
            ] {
                *e = e.max(row.magnitude);
            }
        }
        for row in &mut rows {
            let (col, amp) = (pairs.column(row.pair), row.amplitude.to_bits());
            row.peak = peak[&(col, amp)];
            row.peak_here = here[&(col, amp, row.frequency_hz.to_bits())];
        }
        let n = rows.len();
        Ok((
            Self {
                pairs,
                rows,
                by_pair,
                kinds,
            },
            n,
        ))
    }

    /// The index of the golden row matching (pair, amplitude, frequency).
    fn find(&self, pair: u32, amplitude: f64, f: f64, rel: f64) -> Option<usize> {
        let range = self.by_pair.get(&pair)?.clone();
        let rows = &self.rows[range.clone()];
        // First row with amplitude ≥ a − tol, then scan the (few) rows at that amplitude.
        let lo = rows.partition_point(|r| {
            r.amplitude < amplitude - rel * amplitude.abs()
                || (close(r.amplitude, amplitude, rel) && r.frequency_hz < f * (1.0 - rel))
        });
        rows[lo..]
            .iter()
            .take_while(|r| close(r.amplitude, amplitude, rel) && r.frequency_hz <= f * (1.0 + rel))
            .position(|r| close(r.frequency_hz, f, rel))
            .map(|p| range.start + lo + p)
    }
}

/// A deviation ranked by significance in a bounded min-heap.
struct Ranked(Deviation);

impl PartialEq for Ranked {
    fn eq(&self, o: &Self) -> bool {
        self.0.significance == o.0.significance
    }
}
impl Eq for Ranked {}
impl PartialOrd for Ranked {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Ranked {
    // Reversed: the heap's top is the least significant kept row.
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        o.0.significance
            .total_cmp(&self.0.significance)
            .then(o.0.golden_line.cmp(&self.0.golden_line))
    }
}

fn db(m: f64) -> f64 {
    if m > 0.0 {
        20.0 * m.log10()
    } else {
        f64::NEG_INFINITY
    }
}

/// Compares `new` against `golden`.
pub fn compare(golden: &Path, new: &Path, o: &CompareOptions) -> Result<Comparison, ReportError> {
    let rel = o.match_tolerance;
    let (mut g, _) = Golden::read(golden, rel)?; // its pair table learns the new file's names
    let mut r = CsvReader::open(new)?;
    let floor = 10f64.powf(-o.floor_db / 20.0);
    let thd_floor = 10f64.powf(-o.thd_floor_db / 20.0);
    let mut matched: Vec<u32> = vec![0; g.rows.len()]; // new-file line of the match
    let mut heap: BinaryHeap<Ranked> = BinaryHeap::new();
    let mut c = Comparison {
        compared: 0,
        compared_db: 0,
        compared_absolute: 0,
        phase_skipped: 0,
        thd_skipped: 0,
        status_changed: 0,
        failures: 0,
        missing_count: 0,
        missing: Vec::new(),
        extra_count: 0,
        extra: Vec::new(),
        worst: Vec::new(),
        diagonal: Vec::new(),
        kinds_differ: None,
        unsettled_count: 0,
        unsettled: Vec::new(),
        pass: false,
    };
    let mut new_kinds: BTreeMap<String, usize> = BTreeMap::new();
    let mut extra_seen: HashSet<(u32, u64, u64)> = HashSet::new();
    let mut any_row = false;
    // Per diagonal (pair, amplitude): the largest |Δ dB| with its frequency, and both peaks.
    let mut diagonal: BTreeMap<(u32, u64), (f64, f64, f64, f64)> = BTreeMap::new();
    while let Some((line, f)) = r.next_row()? {
        any_row = true;
        let kind = r.key.split(',').next().unwrap_or("");
        if !new_kinds.contains_key(kind) {
            new_kinds.insert(kind.to_string(), 0);
        }
        let pair = g.pairs.id(&r.key);
        let gi = g.find(pair, f.amplitude, f.frequency_hz, rel);
        let golden_status = gi.map(|gi| g.rows[gi].status);
        if f.status != Status::Settled && golden_status.is_none_or(|s| s == Status::Settled) {
            c.unsettled_count += 1;
            if c.unsettled.len() < o.keep_worst {
                c.unsettled.push(format!(
                    "{} at {} Hz, amplitude {} (line {line}): {}{}",
                    g.pairs.label(pair),
                    f.frequency_hz,
                    f.amplitude,
                    f.status.name(),
                    if golden_status.is_some() {
                        ", settled in the golden"
                    } else {
                        ""
                    }
                ));
            }
        }
        let Some(gi) = gi else {
            let k = (pair, f.amplitude.to_bits(), f.frequency_hz.to_bits());
            if !extra_seen.insert(k) {
                return Err(bad(
                    new,
                    line,
                    format!(
                        "duplicate row: {} at {} Hz, amplitude {} appears twice",
                        g.pairs.label(pair),
                        f.frequency_hz,
                        f.amplitude
                    ),
                ));
            }
            c.extra_count += 1;
            if c.extra.len() < o.keep_worst {
                c.extra.push(format!(
                    "{} at {} Hz, amplitude {} (line {line})",
                    g.pairs.label(pair),
                    f.frequency_hz,
                    f.amplitude
                ));
            }
            continue;
        };
        if matched[gi] != 0 {
            return Err(bad(
                new,
                line,
                format!(
                    "duplicate row: {} at {} Hz, amplitude {} is also on line {}",
                    g.pairs.label(pair),
                    f.frequency_hz,
                    f.amplitude,
                    matched[gi]
                ),
            ));
        }
        matched[gi] = line as u32;
        let gr = g.rows[gi];
        let peak = gr.peak;
        let floor_abs = floor * peak;
        c.compared += 1;
        let has_numbers = |s: Status| s != Status::Failed;
        let (significance, compared, delta_db, delta_deg, delta_thd) = if f.status != gr.status {
            c.status_changed += 1;
            let d_db = if has_numbers(f.status) && has_numbers(gr.status) {
                db(f.magnitude) - db(gr.magnitude)
            } else {
                f64::NAN
            };
            (f64::INFINITY, "status", d_db, 0.0, 0.0)
        } else if f.status == Status::Failed {
            (0.0, "failed", f64::NAN, 0.0, 0.0)
        } else if gr.magnitude >= floor_abs && gr.magnitude > 0.0 {
            c.compared_db += 1;
            let d_db = db(f.magnitude) - db(gr.magnitude);
            let d_deg = (f.phase_deg - gr.phase_deg + 180.0).rem_euclid(360.0) - 180.0;
            let d_thd = if gr.magnitude >= thd_floor * gr.peak_here {
                f.thd - gr.thd
            } else {
                c.thd_skipped += 1;
                0.0
            };
            let s = (d_db.abs() / o.tolerance_db)
                .max(d_deg.abs() / o.tolerance_deg)
                .max(d_thd.abs() / o.tolerance_thd);
            (s, "db", d_db, d_deg, d_thd)
        } else {
            c.compared_absolute += 1;
            c.phase_skipped += 1;
            let d = (f.magnitude - gr.magnitude).abs();
            let s = if floor_abs > 0.0 {
                d / floor_abs
            } else if d > 0.0 {
                f64::INFINITY
            } else {
                0.0
            };
            (s, "absolute", db(f.magnitude) - db(gr.magnitude), 0.0, 0.0)
        };
        let significance = if significance.is_nan() {
            f64::INFINITY
        } else {
            significance
        };
        let parts = g.pairs.parts(pair);
        if parts[2] == parts[3] && f.status != Status::Failed && gr.status != Status::Failed {
            let e = diagonal.entry((pair, gr.amplitude.to_bits())).or_insert((
                0.0,
                gr.frequency_hz,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ));
            if compared == "db" && delta_db.is_finite() && delta_db.abs() > e.0.abs() {
                (e.0, e.1) = (delta_db, gr.frequency_hz);
            }
            e.2 = e.2.max(db(gr.magnitude));
            e.3 = e.3.max(db(f.magnitude));
        }
        if significance > 1.0 {
            c.failures += 1;
        }
        let dev = Deviation {
            pair: g.pairs.label(pair),
            frequency_hz: gr.frequency_hz,
            excitation_amplitude: gr.amplitude,
            golden_db: (gr.status != Status::Failed).then(|| db(gr.magnitude).max(-999.0)),
            new_db: (f.status != Status::Failed).then(|| db(f.magnitude).max(-999.0)),
            delta_db: delta_db.is_finite().then_some(delta_db),
            delta_deg,
            delta_thd,
            compared,
            golden_status: gr.status.name(),
            new_status: f.status.name(),
            significance,
            golden_line: gr.line as usize,
            new_line: line,
        };
        if heap.len() < o.keep_worst {
            heap.push(Ranked(dev));
        } else if heap
            .peek()
            .is_some_and(|top| top.0.significance < dev.significance)
        {
            heap.pop();
            heap.push(Ranked(dev));
        }
    }
    if !any_row {
        return Err(bad(
            new,
            r.line_no.max(1),
            "the file has a header but no data rows",
        ));
    }
    c.diagonal = diagonal
        .into_iter()
        .map(|((pair, amp), (d, f, gp, np))| PairChange {
            pair: g.pairs.label(pair),
            excitation_amplitude: f64::from_bits(amp),
            delta_db: d,
            frequency_hz: f,
            golden_peak_db: gp.max(-999.0),
            new_peak_db: np.max(-999.0),
        })
        .collect();
    let missing: Vec<usize> = (0..g.rows.len()).filter(|&gi| matched[gi] == 0).collect();
    c.missing_count = missing.len();
    if !missing.is_empty() {
        // A second pass over the new file finds, for the first missing rows, the nearest
        // frequency it has for the pair (kept out of the first pass to keep memory flat).
        let shown: Vec<usize> = missing.iter().copied().take(o.keep_worst).collect();
        let mut nearest: Vec<Option<f64>> = vec![None; shown.len()];
        let mut r2 = CsvReader::open(new)?;
        while let Some((_, f)) = r2.next_row()? {
            let Some(&pair) = g.pairs.ids.get(r2.key.as_str()) else {
                continue;
            };
            for (k, &gi) in shown.iter().enumerate() {
                let row = &g.rows[gi];
                if row.pair == pair
                    && nearest[k].is_none_or(|n| {
                        (f.frequency_hz - row.frequency_hz).abs() < (n - row.frequency_hz).abs()
                    })
                {
                    nearest[k] = Some(f.frequency_hz);
                }
            }
        }
        for (k, &gi) in shown.iter().enumerate() {
            let row = &g.rows[gi];
            c.missing.push(match nearest[k] {
                Some(n) => format!(
                    "{} at {} Hz, amplitude {} (golden line {}; nearest in new: {n} Hz, {:+.3e} relative)",
                    g.pairs.label(row.pair),
                    row.frequency_hz,
                    row.amplitude,
                    row.line,
                    n / row.frequency_hz - 1.0
                ),
                None => format!(
                    "{} at {} Hz, amplitude {} (golden line {}; the new file has no row of this pair)",
                    g.pairs.label(row.pair),
                    row.frequency_hz,
                    row.amplitude,
                    row.line
                ),
            });
        }
    }
    if c.compared == 0 && g.kinds.keys().ne(new_kinds.keys()) {
        c.kinds_differ = Some(format!(
            "kinds differ: the golden holds {} rows, the new file {} rows",
            g.kinds.keys().cloned().collect::<Vec<_>>().join(" and "),
            new_kinds.keys().cloned().collect::<Vec<_>>().join(" and ")
        ));
    }
    let mut worst: Vec<Deviation> = heap.into_iter().map(|r| r.0).collect();
    worst.sort_by(|a, b| {
        b.significance
            .total_cmp(&a.significance)
            .then(a.golden_line.cmp(&b.golden_line))
    });
    c.worst = worst;
    c.pass = c.failures == 0
        && c.missing_count == 0
        && c.compared > 0
        && c.kinds_differ.is_none()
        && c.unsettled_count == 0
        && !(o.strict && c.extra_count > 0);
    Ok(c)
}

/// `sensor:<name>:<quantity>_<axis>`, as `[transmissibility] outputs` names a sensor output.
fn is_sensor_output(v: &str) -> bool {
    let Some((name, q)) = v.strip_prefix("sensor:").and_then(|r| r.split_once(':')) else {
        return false;
    };
    !name.is_empty()
        && name.len() <= 64
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        && ["acceleration", "angular_rate", "jitter"]
            .iter()
            .any(|k| ["x", "y", "z"].iter().any(|a| q == format!("{k}_{a}")))
}
