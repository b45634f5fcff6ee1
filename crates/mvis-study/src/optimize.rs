//! An optimize study: COBYLA (Powell 1994, the `cobyla` crate's translation of NLopt's) over
//! the parameters' `low`–`high` boxes, minimising (or maximising) the objective metric
//! subject to the constraints, each `min ≤ metric ≤ max` handled by COBYLA as its own
//! linear approximation (no penalty lumping).
//!
//! The variables are the parameters scaled to [0, 1] over their boxes; the start is the
//! middle of the box, the initial trust radius 0.25 and the final one 1e-4 (so the optimum is
//! located to about 1e-4 of each box, relative). Every evaluation is a design, numbered in
//! order, written to study.csv as it finishes. The sequence is deterministic: the same study
//! gives the same evaluations (the seed is not used). A design that fails counts as an
//! objective of [`FAILED_OBJECTIVE`] with every constraint violated by 1, which steers the
//! search away from it. `resume` replays the sequence, taking the rows already in the file
//! (they must match the replayed parameters exactly) instead of evaluating them again.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::time::Instant;

use serde::Serialize;

use crate::StudyError;
use crate::evaluate::evaluate;
use crate::file::{Domain, Study};
use crate::run::{Observer, RunOptions, RunOutcome, Staged, format_of};
use crate::table::{ExistingRows, Format, Row};

/// The objective a failed design is given.
pub const FAILED_OBJECTIVE: f64 = 1e12;

/// How near a bound (in the box's unit width) a best parameter is said to sit on it.
const AT_BOUND: f64 = 1e-3;

/// One evaluation of the history.
#[derive(Clone, Debug, Serialize)]
pub struct Evaluation {
    /// Design index.
    pub design: u64,
    /// The objective metric's value (None if the design failed).
    pub objective: Option<f64>,
    /// Whether every constraint holds.
    pub feasible: bool,
    /// The best feasible objective so far.
    pub best_so_far: Option<f64>,
}

/// The result of an optimize study.
#[derive(Clone, Debug, Serialize)]
pub struct Optimum {
    /// The best feasible design (None if no evaluated design met the constraints).
    pub best_design: Option<u64>,
    /// Its parameters, by key.
    pub parameters: BTreeMap<String, f64>,
    /// Its metrics, by name.
    pub metrics: BTreeMap<String, f64>,
    /// How COBYLA ended (`XtolReached`, `MaxEvalReached`, …).
    pub termination: String,
    /// The best design's parameters that sit on their box's bound (within 1e-3 of its width,
    /// in ln x for a log box), as `key = value (lower|upper bound)`: the optimum may lie
    /// beyond the box. Without a feasible design, the nearest one's.
    pub at_bounds: Vec<String>,
    /// Without a feasible design: the one nearest to feasibility (the least summed violation
    /// of the constraints, in their metrics' units).
    pub nearest_infeasible_design: Option<u64>,
    /// Every evaluation, in order.
    pub history: Vec<Evaluation>,
}

/// A row already in the file (resume): its line, parameters and outcome.
type CachedRow = (String, Vec<f64>, Result<Vec<f64>, String>);
/// The last scaled point evaluated (its bits) and its outcome.
type LastPoint = (Vec<u64>, Result<Vec<f64>, String>);

struct State<'a> {
    staged: Staged,
    format: Format,
    cached: BTreeMap<u64, CachedRow>,
    next: u64,
    history: Vec<Evaluation>,
    rows: Vec<(u64, Vec<f64>, Vec<f64>)>,
    best: Option<(f64, u64)>,
    last: Option<LastPoint>,
    /// Every point evaluated: COBYLA may ask for one again, which is not a new design.
    memo: std::collections::HashMap<Vec<u64>, Result<Vec<f64>, String>>,
    ok: u64,
    failed: u64,
    resumed: u64,
    evaluated: u64,
    stopped: bool,
    error: Option<StudyError>,
    observer: &'a dyn Observer,
}

fn bounds(study: &Study) -> Vec<(f64, f64, bool)> {
    study
        .parameters
        .iter()
        .map(|p| match p.domain {
            Domain::Bounds { low, high, log } => (low, high, log),
            _ => (0.0, 1.0, false),
        })
        .collect()
}

fn read_cache(
    path: &std::path::Path,
    format: &Format,
) -> Result<BTreeMap<u64, CachedRow>, StudyError> {
    let mut rows = ExistingRows::open(path, format)?;
    let mut out = BTreeMap::new();
    while let Some((d, line)) = rows.next_row()? {
        let cells = crate::table::numeric_cells(&line, format);
        let values = cells[..format.parameters].to_vec();
        let outcome = if crate::table::status_ok(&line, format) {
            Ok(cells[format.parameters..].to_vec())
        } else {
            Err("failed".to_string())
        };
        out.insert(d, (line, values, outcome));
    }
    Ok(out)
}

/// Runs the optimisation (see the module docs).
pub fn run(
    study: &Study,
    options: &RunOptions,
    observer: &dyn Observer,
) -> Result<RunOutcome, StudyError> {
    let started = Instant::now();
    let Some(objective) = study.objective.clone() else {
        return Err(StudyError::Request(
            "an optimize study needs [objective]".into(),
        ));
    };
    let path = options.out_dir.join("study.csv");
    let format = format_of(study);
    let cached = if options.resume && path.exists() {
        crate::run::check_fingerprint(&path, study)?;
        read_cache(&path, &format)?
    } else {
        BTreeMap::new()
    };
    observer.started(study.designs, cached.len() as u64);
    let mut staged = Staged::create(&path)?;
    staged.write(&format.header())?;
    let boxes = bounds(study);
    let state = RefCell::new(State {
        staged,
        format,
        cached,
        next: 0,
        history: Vec::new(),
        rows: Vec::new(),
        best: None,
        last: None,
        memo: std::collections::HashMap::new(),
        ok: 0,
        failed: 0,
        resumed: 0,
        evaluated: 0,
        stopped: false,
        error: None,
        observer,
    });
    // The design at scaled x, evaluated once (COBYLA asks the objective, then each
    // constraint, at the same x).
    let metrics_at = |x: &[f64]| -> Result<Vec<f64>, String> {
        let key: Vec<u64> = x.iter().map(|v| v.to_bits()).collect();
        let mut s = state.borrow_mut();
        if let Some((k, m)) = &s.last
            && *k == key
        {
            return m.clone();
        }
        if let Some(m) = s.memo.get(&key) {
            return m.clone();
        }
        if s.stopped || s.error.is_some() || s.next >= study.designs {
            return Err("stopped".into());
        }
        let values: Vec<f64> = x
            .iter()
            .zip(&boxes)
            .map(|(u, (lo, hi, log))| Domain::from_unit_box(*lo, *hi, *log, u.clamp(0.0, 1.0)))
            .collect();
        let design = s.next;
        let outcome = match s.cached.remove(&design) {
            Some((line, old_values, outcome)) => {
                if old_values
                    .iter()
                    .zip(&values)
                    .any(|(a, b)| crate::table::number(*a) != crate::table::number(*b))
                {
                    s.error = Some(StudyError::Mismatch {
                        path: options.out_dir.join("study.csv"),
                        reason: format!(
                            "design {design} holds other parameters than the optimiser's replay gives (the file belongs to another study)"
                        ),
                    });
                    return Err("stopped".into());
                }
                if let Err(e) = s.staged.write(&line) {
                    s.error = Some(e);
                }
                s.resumed += 1;
                outcome
            }
            None => {
                drop(s);
                let keep_going = || observer.keep_going();
                let outcome = evaluate(study, &values, &keep_going);
                s = state.borrow_mut();
                if outcome.is_err() && !observer.keep_going() {
                    s.stopped = true;
                    return Err("stopped".into());
                }
                let row = Row {
                    design,
                    values: values.clone(),
                    outcome: outcome.clone(),
                };
                let line = s.format.line(&row);
                if let Err(e) = s.staged.write(&line).and_then(|_| s.staged.flush()) {
                    s.error = Some(e);
                }
                s.evaluated += 1;
                s.observer.design_done(outcome.is_ok());
                outcome
            }
        };
        if outcome.is_ok() {
            s.ok += 1;
        } else {
            s.failed += 1;
        }
        let feasible = outcome.as_ref().is_ok_and(|m| {
            study.constraints.iter().all(|c| {
                let v = m[c.metric];
                c.min.is_none_or(|lo| v >= lo) && c.max.is_none_or(|hi| v <= hi)
            })
        });
        let value = outcome.as_ref().ok().map(|m| m[objective.metric]);
        if let (Some(v), true) = (value, feasible) {
            let better = s
                .best
                .is_none_or(|(b, _)| if objective.maximize { v > b } else { v < b });
            if better {
                s.best = Some((v, design));
            }
        }
        if let Ok(m) = &outcome {
            s.rows.push((design, values.clone(), m.clone()));
        }
        let best_so_far = s.best.map(|b| b.0);
        s.history.push(Evaluation {
            design,
            objective: value,
            feasible,
            best_so_far,
        });
        s.next += 1;
        if !observer.keep_going() {
            s.stopped = true;
        }
        s.memo.insert(key.clone(), outcome.clone());
        s.last = Some((key, outcome.clone()));
        outcome
    };
    let sign = if objective.maximize { -1.0 } else { 1.0 };
    // COBYLA's evaluations of the objective (a point it asks for again is no new design).
    let calls = std::cell::Cell::new(0u64);
    let f = |x: &[f64], _: &mut ()| -> f64 {
        calls.set(calls.get() + 1);
        match metrics_at(x) {
            Ok(m) => sign * m[objective.metric],
            Err(_) => FAILED_OBJECTIVE,
        }
    };
    // One constraint function per bound, c(x) ≥ 0: max − metric and metric − min.
    let limits: Vec<(usize, f64, f64)> = study
        .constraints
        .iter()
        .flat_map(|c| {
            let mut v = Vec::new();
            if let Some(hi) = c.max {
                v.push((c.metric, -1.0, hi));
            }
            if let Some(lo) = c.min {
                v.push((c.metric, 1.0, -lo));
            }
            v
        })
        .collect();
    let make = |(metric, s, offset): (usize, f64, f64)| {
        let metrics_at = &metrics_at;
        move |x: &[f64], _: &mut ()| -> f64 {
            match metrics_at(x) {
                Ok(m) => s * m[metric] + offset,
                Err(_) => -1.0,
            }
        }
    };
    let constraints: Vec<_> = limits.iter().copied().map(make).collect();
    let n = study.parameters.len();
    let unit = vec![(0.0, 1.0); n];
    let result = cobyla::minimize(
        f,
        &vec![0.5; n],
        &unit,
        &constraints,
        (),
        objective.max_evaluations,
        cobyla::RhoBeg::All(0.25),
        Some(cobyla::StopTols {
            xtol_abs: vec![1e-4; n],
            ..Default::default()
        }),
    );
    let distinct = state.borrow().next;
    let repeats = calls.get().saturating_sub(distinct);
    let termination = match result {
        Ok((cobyla::SuccessStatus::XtolReached, _, _)) => {
            "converged: the step fell below 1e-4 of each box".to_string()
        }
        // The optimiser counts every point it asks for; one asked for again is evaluated once
        // (15 allowed gave 13 designs, and the stop read as if all 15 had run).
        Ok((cobyla::SuccessStatus::MaxEvalReached, _, _)) if repeats > 0 => format!(
            "max_evaluations reached: {} evaluations by the optimiser, {distinct} distinct designs ({repeats} points asked for again)",
            calls.get()
        ),
        Ok((cobyla::SuccessStatus::MaxEvalReached, _, _)) => "max_evaluations reached".to_string(),
        Ok((status, _, _)) => format!("{status:?}"),
        Err((status, _, _)) => format!("COBYLA failed: {status:?}"),
    };
    drop(constraints);
    let s = state.into_inner();
    if let Some(e) = s.error {
        return Err(e);
    }
    let best = s.best.map(|b| b.1);
    let (parameters, metrics) = match best.and_then(|d| s.rows.iter().find(|r| r.0 == d)) {
        Some((_, v, m)) => (
            study
                .parameters
                .iter()
                .zip(v)
                .map(|(p, x)| (p.key.clone(), *x))
                .collect(),
            study
                .metrics
                .iter()
                .zip(m)
                .map(|(k, x)| (k.name.clone(), *x))
                .collect(),
        ),
        None => (BTreeMap::new(), BTreeMap::new()),
    };
    // Without a feasible design, the one nearest to feasibility (the least summed violation
    // of the constraints, in their metrics' units): where the search ended up, and whether a
    // bound held it there (an infeasible study said nothing of the box).
    let nearest = if best.is_none() {
        s.rows
            .iter()
            .map(|(d, _, m)| {
                let v: f64 = study
                    .constraints
                    .iter()
                    .map(|c| {
                        let x = m[c.metric];
                        c.max.map_or(0.0, |hi| (x - hi).max(0.0))
                            + c.min.map_or(0.0, |lo| (lo - x).max(0.0))
                    })
                    .sum();
                (*d, v)
            })
            .filter(|(_, v)| v.is_finite())
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
            .map(|(d, _)| d)
    } else {
        None
    };
    let at_bounds = match best
        .or(nearest)
        .and_then(|d| s.rows.iter().find(|r| r.0 == d))
    {
        Some((_, v, _)) => study
            .parameters
            .iter()
            .zip(v)
            .zip(&boxes)
            .filter_map(|((p, &x), &(lo, hi, log))| {
                let u = if log {
                    (x / lo).ln() / (hi / lo).ln()
                } else {
                    (x - lo) / (hi - lo)
                };
                let side = if u <= AT_BOUND {
                    "lower"
                } else if u >= 1.0 - AT_BOUND {
                    "upper"
                } else {
                    return None;
                };
                Some(format!("{} = {x} ({side} bound)", p.key))
            })
            .collect(),
        None => Vec::new(),
    };
    let (ok, failed, resumed, evaluated, stopped) =
        (s.ok, s.failed, s.resumed, s.evaluated, s.stopped);
    let total = s.next;
    s.staged.commit_for(study)?;
    Ok(RunOutcome {
        csv: path,
        total,
        ok,
        failed,
        resumed,
        evaluated,
        complete: !stopped,
        wall_time_s: started.elapsed().as_secs_f64(),
        threads: 1,
        optimum: Some(Optimum {
            best_design: best,
            parameters,
            metrics,
            termination,
            at_bounds,
            nearest_infeasible_design: nearest,
            history: s.history,
        }),
    })
}
