//! `mvis run`: flags to the pipeline (`mvis_pipeline`), its reports to the terminal.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use indicatif::ProgressBar;
use mvis_model::IsolatorScenario;
use mvis_pipeline::{Observer, RunError, RunOptions, RunSummary, Sinks};

use crate::{Cli, Failure, out_dir_for, progress};

/// The signal that asked the run to stop (SIGINT from Ctrl-C, SIGTERM from a batch
/// scheduler at its time limit), 0 while none has: long loops stop, the recordings are
/// finalised and marked incomplete, and the exit code is 128 + the signal (130, 143).
static STOP_SIGNAL: std::sync::LazyLock<std::sync::Arc<std::sync::atomic::AtomicUsize>> =
    std::sync::LazyLock::new(|| std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0)));

/// Installs the SIGINT and SIGTERM handlers once; a handler that cannot be installed is
/// reported (the run goes on, but that signal then kills it without finalising).
///
/// The first signal asks the run to stop where it can (between points, frames or designs)
/// and finalise its files. With `second_stops`, a second one stops the process at once, with
/// 130 (SIGINT) or 143 (SIGTERM): a way out when finishing hangs (a filesystem that does not
/// answer). What it leaves (`.partial` files, the folder's lock) the next run into the folder
/// removes. A study passes `false`: its finished rows are written when the designs in
/// progress end, and a second Ctrl-C would lose them.
pub(crate) fn install_signal_handlers(second_stops: bool) {
    static ONCE: std::sync::Once = std::sync::Once::new();
    static SIGNALLED: std::sync::LazyLock<std::sync::Arc<std::sync::atomic::AtomicBool>> =
        std::sync::LazyLock::new(|| std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false)));
    ONCE.call_once(|| {
        for (name, signal, code) in [
            ("SIGINT", signal_hook::consts::SIGINT, 130),
            ("SIGTERM", signal_hook::consts::SIGTERM, 143),
        ] {
            // Registered first, so that it sees the flag as the previous signal left it.
            let second = if !second_stops {
                Ok(())
            } else {
                signal_hook::flag::register_conditional_shutdown(
                signal,
                code,
                std::sync::Arc::clone(&SIGNALLED),
            )
            .and_then(|_| {
                signal_hook::flag::register(signal, std::sync::Arc::clone(&SIGNALLED))
            })
            .map(|_| ())
            };
            if let Err(e) = second {
                eprintln!(
                    "warning: cannot install the second-{name} handler ({e}): a second {name} will not stop mvis at once"
                );
            }
            let flag = std::sync::Arc::clone(&STOP_SIGNAL);
            if let Err(e) = signal_hook::flag::register_usize(signal, flag, signal as usize) {
                eprintln!(
                    "warning: cannot install the {name} handler ({e}): that signal will stop mvis without finalising the recordings"
                );
            }
        }
    });
}

/// The signal that stopped the run (0: none).
pub(crate) fn stop_signal() -> usize {
    STOP_SIGNAL.load(std::sync::atomic::Ordering::SeqCst)
}

/// The terminal's view of a pipeline: warnings and notes on stderr (not with `--quiet`),
/// one progress bar per loop, the recorded files, and the stop signal.
pub(crate) struct Terminal<'a> {
    cli: &'a Cli,
    path: &'a Path,
    bar: Mutex<Option<ProgressBar>>,
}

impl<'a> Terminal<'a> {
    pub(crate) fn new(cli: &'a Cli, path: &'a Path) -> Self {
        Self {
            cli,
            path,
            bar: Mutex::new(None),
        }
    }

    fn bar(&self) -> std::sync::MutexGuard<'_, Option<ProgressBar>> {
        // A poisoned lock only means a panicking thread held the bar: keep drawing.
        self.bar
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

impl Observer for Terminal<'_> {
    fn warning(&self, message: &str) {
        if !self.cli.quiet {
            eprintln!("warning: {}: {message}", self.path.display());
        }
    }
    fn note(&self, message: &str) {
        if !self.cli.quiet {
            eprintln!("note: {message}");
        }
    }
    fn serving(&self, url: &str) {
        // Even with --quiet: with port 0 this is the only place the port is said.
        eprintln!(
            "live: Foxglove WebSocket on {url} (Foxglove: Open connection → Foxglove WebSocket); it stops when the run ends"
        );
    }
    fn waiting_for_client(&self) {
        // Even with --quiet: the run does nothing until a client comes, and says why.
        eprintln!("live: waiting for a client to subscribe before the run starts (Ctrl-C to stop)");
    }
    fn begin(&self, what: &str, total: u64) {
        *self.bar() = Some(progress(self.cli, total, what));
    }
    fn advance(&self, units: u64) {
        if let Some(b) = self.bar().as_ref() {
            b.inc(units);
        }
    }
    fn end(&self) {
        if let Some(b) = self.bar().take() {
            b.finish_and_clear();
        }
    }
    fn recorded(&self, files: &[PathBuf], incomplete: Option<&str>) {
        if let Some(reason) = incomplete {
            for f in files {
                eprintln!(
                    "note: {} is finalised and marked incomplete ({reason})",
                    f.display()
                );
            }
        } else if !self.cli.quiet && !files.is_empty() {
            let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
            eprintln!("recorded {}", names.join(", "));
        }
    }
    fn secondary_error(&self, message: &str) {
        eprintln!("error: {message}");
    }
    fn keep_going(&self) -> bool {
        let going = stop_signal() == 0;
        if !going && !self.cli.quiet {
            static SAID: std::sync::Once = std::sync::Once::new();
            SAID.call_once(|| {
                eprintln!(
                    "note: stopping at the next point or frame and finalising the files; a second signal stops at once (the next run into the folder removes what that leaves)"
                );
            });
        }
        going
    }
    fn stopped_by(&self) -> Option<String> {
        match stop_signal() {
            0 => None,
            s if s == signal_hook::consts::SIGTERM as usize => Some("SIGTERM".into()),
            _ => Some("SIGINT".into()),
        }
    }
}

impl From<RunError> for Failure {
    fn from(e: RunError) -> Self {
        match e {
            RunError::BadInput(e) => Self::bad_input(e),
            RunError::Analysis(e) => Self::analysis(e),
            RunError::Interrupted(m) => Self::interrupted(m),
        }
    }
}

/// The scenario `mvis run` runs when none is given.
pub const DEFAULT_RUN_SCENARIO: &str = "scenarios/default.toml";

pub fn run(
    cli: &Cli,
    scenario: Option<&Path>,
    out: Option<&Path>,
    json: bool,
    sinks: Sinks,
) -> Result<(), Failure> {
    install_signal_handlers(true);
    let path: PathBuf = scenario
        .map(Path::to_path_buf)
        .unwrap_or_else(|| crate::default_scenario(DEFAULT_RUN_SCENARIO));
    let sc = IsolatorScenario::load_with(&path, &crate::load_options(cli))?;
    let terminal = Terminal::new(cli, &path);
    let options = RunOptions {
        sinks,
        seed_in_title: cli.seed,
    };
    let prepared = mvis_pipeline::prepare_run(&sc, options, &terminal)?;
    let dir = out_dir_for("run", &path, out);
    let _out_lock = crate::create_out_dir(&dir)?;
    let outcome = prepared.execute(&dir, &terminal)?;
    if json {
        crate::print_json(&outcome.summary)?;
    } else if !cli.quiet {
        print_run(&outcome.summary);
        outln!("\nwrote {}", dir.display());
    }
    Ok(())
}

pub(crate) fn print_transmissibility(
    s: &mvis_report::transmissibility_report::TransmissibilitySummary,
) {
    outln!(
        "\n{} transmissibility ({}), diagonal pairs",
        s.kind,
        s.methods.join(", ")
    );
    // An amplitude family gets an amplitude column (in the unit the levels are given in).
    let family = s.excitation_amplitudes.len() > 1;
    // Forces and moments (rotations) alike: the header said N on the moment rows.
    let unit = format!(
        "{}|{}",
        mvis_record::amplitude_unit(s.excitation, false),
        mvis_record::amplitude_unit(s.excitation, true)
    );
    let amp_header = format!("amp. [{unit}]");
    let w = amp_header.chars().count().max(12);
    let amplitude = |a: f64| {
        if family {
            format!("{:>w$}", format!("{a}"))
        } else {
            String::new()
        }
    };
    outln!(
        "{}{:>18} {:>7} {:>10} {:>11} {:>11} {:>18} {:>12}",
        if family {
            format!("{amp_header:>w$}")
        } else {
            String::new()
        },
        "method",
        "pair",
        "peak [dB]",
        "at [Hz]",
        "corner [Hz]",
        "|T| at f [dB]",
        "slope dB/dec"
    );
    for p in s.pairs.iter().filter(|p| p.input == p.output) {
        let att = p
            .attenuation_db
            .iter()
            .map(|a| {
                format!(
                    "{:.1}@{}",
                    a.magnitude_db.unwrap_or(f64::NAN),
                    a.frequency_hz
                )
            })
            .collect::<Vec<_>>()
            .join(" ");
        outln!(
            "{}{:>18} {:>7} {:>10.2} {:>11.2} {:>11} {:>18} {:>12}",
            amplitude(p.excitation_amplitude),
            p.method,
            format!("{}>{}", p.input, p.output),
            p.peak_db,
            p.peak_frequency_hz,
            p.corner_frequency_hz
                .map(|c| format!("{c:.2}"))
                .unwrap_or_else(|| "-".into()),
            att,
            p.high_frequency_slope_db_per_decade
                .map(|c| format!("{c:.1}"))
                .unwrap_or_else(|| "-".into()),
        );
    }
    for r in &s.regime {
        outln!(
            "regime ({} at amplitude {} {unit}): peak orifice Re {:.3}, peak c − 1 = {:.2e} at {:.2} Hz: {}",
            r.method,
            r.excitation_amplitude,
            r.peak_orifice_reynolds,
            r.peak_resistance_factor_minus_one,
            r.at_frequency_hz,
            r.regime
        );
    }
    if family {
        outln!(
            "\namplitude family (peak of the diagonal pairs; struts at the peak, by harmonic balance)"
        );
        outln!(
            "{:>w$} {:>17} {:>6} {:>10} {:>9} {:>11} {:>17} {:>17}",
            amp_header,
            "method",
            "input",
            "peak [dB]",
            "at [Hz]",
            "stroke [%]",
            "k_eq [N/m]",
            "c_eq [N·s/m]"
        );
        for a in &s.amplitudes {
            for i in &a.peaks {
                let range = |v: Vec<f64>| match (
                    v.iter().copied().reduce(f64::min),
                    v.iter().copied().reduce(f64::max),
                ) {
                    (Some(lo), Some(hi)) if (hi - lo) <= 5e-4 * hi.abs() => format!("{lo:.4e}"),
                    (Some(lo), Some(hi)) => format!("{lo:.3e}–{hi:.3e}"),
                    _ => "-".into(),
                };
                outln!(
                    "{:>w$} {:>17} {:>6} {:>10.2} {:>9.2} {:>11} {:>17} {:>17}",
                    format!("{}", a.excitation_amplitude),
                    a.method,
                    i.input,
                    i.peak_db,
                    i.peak_frequency_hz,
                    i.peak_stroke_fraction
                        .map(|f| format!("{:.2}", 100.0 * f))
                        .unwrap_or_else(|| "-".into()),
                    range(
                        i.struts
                            .iter()
                            .map(|s| s.equivalent_stiffness_n_per_m)
                            .collect()
                    ),
                    range(
                        i.struts
                            .iter()
                            .map(|s| s.equivalent_damping_n_s_per_m)
                            .collect()
                    ),
                );
            }
        }
    }
}

/// A number with four significant digits (scientific outside 1e-3…1e5), or `-`.
pub(crate) fn sig(v: Option<f64>) -> String {
    match v {
        Some(0.0) => "0".into(),
        Some(x) if x.is_finite() && (1e-3..1e5).contains(&x.abs()) => {
            // Four significant digits in fixed notation.
            let decimals = (3 - x.abs().log10().floor() as i32).clamp(0, 6) as usize;
            format!("{x:.decimals$}")
        }
        Some(x) if x.is_finite() => format!("{x:.3e}"),
        _ => "-".into(),
    }
}

/// What a mode mostly moves: the payload coordinates within half of its largest (of x y z
/// rx ry rz), and "whirl" where two rotations of near-equal size move 90° apart (a rotor's
/// gyroscopic coupling). `mvis modes` prints the whole shape.
fn mode_motion(m: &mvis_report::modes_report::ModeJson) -> String {
    const NAMES: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];
    let top = m
        .shape_magnitude
        .iter()
        .take(6)
        .copied()
        .fold(0.0, f64::max);
    let main: Vec<usize> = (0..m.shape_magnitude.len().min(6))
        .filter(|&k| m.shape_magnitude[k] >= 0.5 * top)
        .collect();
    let mut text = main.iter().map(|&k| NAMES[k]).collect::<Vec<_>>().join(" ");
    let quadrature = |a: usize, b: usize| {
        let d = (m.shape_phase_deg[a] - m.shape_phase_deg[b]).rem_euclid(180.0);
        (d - 90.0).abs() < 20.0
    };
    let rotations: Vec<usize> = main.iter().copied().filter(|&k| k >= 3).collect();
    if rotations.len() == 2 && quadrature(rotations[0], rotations[1]) {
        text.push_str(" (whirl)");
    }
    text
}

fn print_run(summary: &RunSummary) {
    outln!("{}", summary.title);
    outln!("\nrigid-body modes");
    outln!(
        "{:>3} {:>10} {:>8}   {}",
        "#",
        "f_n [Hz]",
        "zeta",
        "mostly (payload axes; mvis modes gives the shapes)"
    );
    for (i, m) in summary.modes.iter().enumerate() {
        outln!(
            "{:>3} {:>10.3} {:>8.4}   {}",
            i + 1,
            m.frequency_hz,
            m.damping_ratio,
            mode_motion(m)
        );
    }
    if let Some(c) = &summary.cmg_run {
        // summary.json calls it `cmg_run` whatever the disturbance; the console says which
        // (a sine's run was "CMG run: …; seed -").
        outln!(
            "\n{}: {} steps at dt = {:.3e} s ({}){}; regime: {} (steady peak orifice Re {}, c − 1 = {:.2e}; start-up transient Re {} at {:.3} s)",
            if c.seed.is_some() {
                "CMG run"
            } else {
                "sine disturbance run"
            },
            c.steps,
            c.dt_s,
            c.dt_rule,
            c.seed.map(|s| format!("; seed {s}")).unwrap_or_default(),
            c.regime,
            // Four significant digits (".3" printed the default's 1.6e-4 as 0.000).
            sig(Some(c.peak_orifice_reynolds)),
            c.peak_resistance_factor_minus_one,
            sig(Some(c.transient_peak_orifice_reynolds)),
            c.transient_peak_time_s
        );
        match (&c.line_table_note, c.line_resolution_hz) {
            (Some(note), _) => outln!("no line table: {note}"),
            (None, res) => {
                outln!(
                    "lines by least squares over {:.2} s after settle (resolution {} Hz); amplitudes are vector amplitudes (the semi-major axis of the ellipse the vector traces), moments about the base origin; F [dB] and M [dB] = 20·log10(isolated/rigid), negative where the isolator attenuates; predicted integrator error ≤ {} dB",
                    c.line_record_s.unwrap_or(0.0),
                    sig(res),
                    sig(c.predicted_max_line_error_db)
                );
                outln!(
                    "{:>10} {:>28} {:>12} {:>12} {:>8} {:>12} {:>12} {:>8}",
                    "f [Hz]",
                    "kind",
                    "F rigid [N]",
                    "F isol [N]",
                    "F [dB]",
                    "M rigid [N·m]",
                    "M isol [N·m]",
                    "M [dB]"
                );
                for l in &c.lines {
                    let db =
                        |v: Option<f64>| v.map(|x| format!("{x:.1}")).unwrap_or_else(|| "-".into());
                    outln!(
                        "{:>10.2} {:>28} {:>12} {:>12} {:>8} {:>12} {:>12} {:>8}",
                        l.frequency_hz,
                        l.kind,
                        sig(l.rigid_force_n),
                        sig(Some(l.transmitted_force_n)),
                        db(l.force_attenuation_db),
                        sig(l.rigid_moment_n_m),
                        sig(Some(l.transmitted_moment_n_m)),
                        db(l.moment_attenuation_db)
                    );
                }
            }
        }
        let q = &c.quasi_static;
        if c.line_table_note.is_some() {
            outln!(
                "quasi-static moment at the base: not fitted without a line table (during a run-up the motor's reaction −J_s·dΩ/dt acts on the housing: see /base/wrench in the recordings)"
            );
        } else {
            outln!(
                "quasi-static moment at the base: isolated [{}, {}, {}] N·m, rigid [{}, {}, {}] N·m",
                sig(Some(q.moment_n_m[0])),
                sig(Some(q.moment_n_m[1])),
                sig(Some(q.moment_n_m[2])),
                sig(Some(q.rigid_moment_n_m[0])),
                sig(Some(q.rigid_moment_n_m[1])),
                sig(Some(q.rigid_moment_n_m[2]))
            );
        }
        for b in &c.bands {
            outln!(
                "band {:>6.1}–{:<7.1} Hz: force RMS {} N (rigid {}), moment RMS {} N·m (rigid {}), acceleration RMS {} m/s²",
                b.band_hz[0],
                b.band_hz[1],
                sig(Some(b.force_rms_n)),
                sig(Some(b.rigid_force_rms_n)),
                sig(Some(b.moment_rms_n_m)),
                sig(Some(b.rigid_moment_rms_n_m)),
                sig(Some(b.acceleration_rms_m_s2))
            );
        }
        for se in &c.sensors {
            outln!(
                "sensor {} ({} at [{}, {}, {}] m; RMS over x y z, world axes; see cmg_run.sensors for each line){}:",
                se.name,
                se.body,
                se.point_m[0],
                se.point_m[1],
                se.point_m[2],
                if se.rigid_mount_moves {
                    ""
                } else {
                    "; the rigid mount does not move on a fixed base, so no attenuation"
                }
            );
            let db = |v: Option<f64>| {
                v.map_or_else(|| "-".to_string(), |d| format!("{d:+.1} dB re rigid mount"))
            };
            for b in &se.bands {
                let l = &b.levels;
                outln!(
                    "  band {:>6.1}–{:<7.1} Hz: acceleration RMS {} m/s² ({}), angular rate {} rad/s ({}), jitter {} µrad ({})",
                    b.band_hz[0],
                    b.band_hz[1],
                    sig(Some(l.acceleration_m_s2)),
                    db(l.acceleration_attenuation_db),
                    sig(Some(l.angular_rate_rad_s)),
                    db(l.angular_rate_attenuation_db),
                    sig(Some(l.jitter_urad)),
                    db(l.jitter_attenuation_db)
                );
            }
        }
    }
    if let Some(t) = &summary.transmissibility {
        print_transmissibility(t);
    }
}
