//! Studies against independent references and their invariants: a grid's modes and peaks
//! against a closed-form 6-DOF dashpot hexapod written here (not mvis's linear model); the
//! optimiser against a dense scan; byte-identical CSVs across shards, threads and resumes;
//! bad input named before any design runs, and failed designs kept as rows.
#![allow(missing_docs, clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use mvis_model::transmissibility::Method;
use mvis_study::run::Silent;
use mvis_study::{Observer, RunOptions, Shard, Study, StudyError};
use nalgebra::{DMatrix, SymmetricEigen, Vector3};
use num_complex::Complex64;

const MASS_KG: f64 = 24.0;
const INERTIA: [f64; 3] = [0.42, 0.45, 0.36];
const COM_M: [f64; 3] = [0.0, 0.0, 0.10];

/// A classic 6-6 hexapod: base anchors at radius 0.15 m, ±12° about 0°, 120°, 240°, z = 0;
/// payload anchors at radius 0.10 m, ±18° about 60°, 180°, 300°, z = 0.16 m; strut i joins
/// base anchor i to payload anchor i (each base pair splits to its two neighbours).
fn anchors() -> ([[f64; 3]; 6], [[f64; 3]; 6]) {
    let at = |r: f64, deg: f64, z: f64| {
        let a = deg.to_radians();
        [r * a.cos(), r * a.sin(), z]
    };
    let base: [[f64; 3]; 6] = std::array::from_fn(|i| {
        let centre = 120.0 * (i / 2) as f64;
        at(0.15, centre + if i % 2 == 0 { -12.0 } else { 12.0 }, 0.0)
    });
    let payload: [[f64; 3]; 6] = std::array::from_fn(|i| {
        // Base pair k (around 120k°) meets payload anchors around 120k° − 60° and + 60°.
        let k = (i / 2) as f64;
        let centre = 120.0 * k + if i % 2 == 0 { -60.0 } else { 60.0 };
        at(0.10, centre + if i % 2 == 0 { 18.0 } else { -18.0 }, 0.16)
    });
    (base, payload)
}

fn fmt3(p: &[f64; 3]) -> String {
    format!("[{:?}, {:?}, {:?}]", p[0], p[1], p[2])
}

fn dashpot_scenario(dir: &Path) -> PathBuf {
    let (b, p) = anchors();
    let list = |a: &[[f64; 3]; 6]| a.iter().map(fmt3).collect::<Vec<_>>().join(", ");
    let text = format!(
        r#"title = "dashpot hexapod (study test)"
[payload]
mass_kg = {MASS_KG:?}
com_m = {com}
inertia_kg_m2 = [[{ixx:?}, 0.0, 0.0], [0.0, {iyy:?}, 0.0], [0.0, 0.0, {izz:?}]]
[hexapod]
geometry = "explicit"
base_anchors_m = [{b}]
payload_anchors_m = [{p}]
[strut]
law = "dashpot"
stiffness_n_per_m = 2.0e4
damping_n_s_per_m = 60.0
[transmissibility]
kind = "force"
methods = ["linear"]
start_hz = 0.5
stop_hz = 200.0
points = 200
"#,
        com = fmt3(&COM_M),
        ixx = INERTIA[0],
        iyy = INERTIA[1],
        izz = INERTIA[2],
        b = list(&b),
        p = list(&p),
    );
    let path = dir.join("dashpot.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn write_study(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn rows(csv: &Path) -> Vec<std::collections::BTreeMap<String, String>> {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            header
                .iter()
                .zip(l.splitn(header.len(), ','))
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

/// The closed-form 6-DOF model: J rows [nᵢᵀ, ((pᵢ − c) × nᵢ)ᵀ], K = k·JᵀJ, C = c·JᵀJ,
/// M = diag(m, m, m, I). Returns (undamped natural frequencies [rad/s] ascending, a function
/// giving |T_fz,fz(ω)|).
fn closed_form(k: f64, c: f64) -> (Vec<f64>, impl Fn(f64) -> f64) {
    let (b, p) = anchors();
    let com = Vector3::from(COM_M);
    let mut jtj = DMatrix::<f64>::zeros(6, 6);
    for i in 0..6 {
        let (bi, pi) = (Vector3::from(b[i]), Vector3::from(p[i]));
        let n = (pi - bi).normalize();
        let r = (pi - com).cross(&n);
        let row = [n.x, n.y, n.z, r.x, r.y, r.z];
        for a in 0..6 {
            for bb in 0..6 {
                jtj[(a, bb)] += row[a] * row[bb];
            }
        }
    }
    let m_diag = [
        MASS_KG, MASS_KG, MASS_KG, INERTIA[0], INERTIA[1], INERTIA[2],
    ];
    // M^-1/2 K M^-1/2 is symmetric; its eigenvalues are ω_n².
    let s = DMatrix::from_fn(6, 6, |a, bb| {
        k * jtj[(a, bb)] / (m_diag[a] * m_diag[bb]).sqrt()
    });
    let mut w: Vec<f64> = SymmetricEigen::new(s)
        .eigenvalues
        .iter()
        .map(|l| l.sqrt())
        .collect();
    w.sort_by(f64::total_cmp);
    let t = move |omega: f64| {
        let z = DMatrix::from_fn(6, 6, |a, bb| {
            Complex64::new(
                k * jtj[(a, bb)]
                    - if a == bb {
                        omega * omega * m_diag[a]
                    } else {
                        0.0
                    },
                omega * c * jtj[(a, bb)],
            )
        });
        let mut e = DMatrix::<Complex64>::zeros(6, 1);
        e[(2, 0)] = Complex64::new(1.0, 0.0);
        let q = z.lu().solve(&e).unwrap();
        let kc = DMatrix::from_fn(6, 6, |a, bb| {
            Complex64::new(k * jtj[(a, bb)], omega * c * jtj[(a, bb)])
        });
        (kc * q)[(2, 0)].norm()
    };
    (w, t)
}

#[test]
fn grid_modes_and_peaks_of_a_dashpot_hexapod_match_the_closed_form_six_dof_model() {
    let dir = tempfile::tempdir().unwrap();
    dashpot_scenario(dir.path());
    let mut text = String::from(
        r#"title = "k × c"
[study]
scenario = "dashpot.toml"
kind = "grid"
[[parameter]]
key = "strut.stiffness_n_per_m"
values = [1.0e4, 2.0e4, 4.0e4]
[[parameter]]
key = "strut.damping_n_s_per_m"
values = [15.0, 40.0, 90.0]
[[metric]]
name = "peak_z_db"
kind = "peak_db"
pair = "fz>fz"
[[metric]]
name = "peak_z_hz"
kind = "peak_hz"
pair = "fz>fz"
"#,
    );
    for i in 1..=6 {
        text.push_str(&format!(
            "[[metric]]\nname = \"mode{i}_hz\"\nkind = \"mode_hz\"\nindex = {i}\n[[metric]]\nname = \"zeta{i}\"\nkind = \"mode_damping_ratio\"\nindex = {i}\n"
        ));
    }
    let path = write_study(dir.path(), "grid.toml", &text);
    let study = Study::load(&path).unwrap();
    assert_eq!(study.designs, 9);
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    let outcome = mvis_study::run::run(
        &study,
        &RunOptions {
            out_dir: out.clone(),
            ..Default::default()
        },
        &Silent,
    )
    .unwrap();
    assert_eq!((outcome.ok, outcome.failed), (9, 0));
    for row in rows(&out.join("study.csv")) {
        let k: f64 = row["strut.stiffness_n_per_m"].parse().unwrap();
        let c: f64 = row["strut.damping_n_s_per_m"].parse().unwrap();
        let (w, t) = closed_form(k, c);
        // Proportional damping (C = (c/k)·K): the modes are the undamped ones, with
        // ζ = c·ω_n/(2k), and |λ| = ω_n exactly (all underdamped here).
        for (i, wn) in w.iter().enumerate() {
            assert!(c * wn / (2.0 * k) < 1.0);
            let f: f64 = row[&format!("mode{}_hz", i + 1)].parse().unwrap();
            let want = wn / std::f64::consts::TAU;
            assert!(
                (f / want - 1.0).abs() < 1e-9,
                "k {k}, c {c}, mode {}: {f} vs {want} Hz",
                i + 1
            );
            let zeta: f64 = row[&format!("zeta{}", i + 1)].parse().unwrap();
            let want = c * wn / (2.0 * k);
            assert!(
                (zeta - want).abs() < 1e-9,
                "k {k}, c {c}, mode {}: ζ {zeta} vs {want}",
                i + 1
            );
        }
        // The peak of |T_fz,fz| by a dense scan and golden-section refinement of the closed
        // form.
        let g = |x: f64| t(std::f64::consts::TAU * x.exp());
        let grid: Vec<f64> = (0..4000)
            .map(|i| (0.5f64).ln() + (400f64).ln() * i as f64 / 3999.0)
            .collect();
        let i = (0..grid.len())
            .max_by(|a, b| g(grid[*a]).total_cmp(&g(grid[*b])))
            .unwrap();
        let (mut a, mut b) = (grid[i.saturating_sub(1)], grid[(i + 1).min(grid.len() - 1)]);
        for _ in 0..100 {
            let (m1, m2) = (a + (b - a) / 3.0, b - (b - a) / 3.0);
            if g(m1) < g(m2) { a = m1 } else { b = m2 }
        }
        let (f_pk, t_pk) = ((0.5 * (a + b)).exp(), g(0.5 * (a + b)));
        let peak_db: f64 = row["peak_z_db"].parse().unwrap();
        let peak_hz: f64 = row["peak_z_hz"].parse().unwrap();
        assert!(
            (peak_db - 20.0 * t_pk.log10()).abs() < 1e-6,
            "k {k}, c {c}: peak {peak_db} dB vs {} dB",
            20.0 * t_pk.log10()
        );
        assert!(
            (peak_hz / f_pk - 1.0).abs() < 1e-4,
            "k {k}, c {c}: peak at {peak_hz} Hz vs {f_pk} Hz"
        );
    }
}

/// Stops the run after `limit` designs.
struct StopAfter {
    limit: u64,
    done: AtomicU64,
}

impl Observer for StopAfter {
    fn design_done(&self, _ok: bool) {
        self.done.fetch_add(1, Ordering::SeqCst);
    }
    fn keep_going(&self) -> bool {
        self.done.load(Ordering::SeqCst) < self.limit
    }
}

fn monte_carlo(dir: &Path, kind: &str) -> Study {
    dashpot_scenario(dir);
    let path = write_study(
        dir,
        "mc.toml",
        &format!(
            r#"[study]
scenario = "dashpot.toml"
kind = "{kind}"
samples = 150
seed = 7
[[parameter]]
key = "strut.stiffness_n_per_m"
distribution = "uniform"
low = 1.5e4
high = 2.5e4
[[parameter]]
key = "strut.damping_n_s_per_m"
distribution = "normal"
mean = 60.0
std = 30.0
[[parameter]]
key = "payload.mass_kg"
distribution = "lognormal"
median = 24.0
sigma = 0.1
[[metric]]
name = "peak_z_db"
kind = "peak_db"
pair = "fz>fz"
[[metric]]
name = "mode1_hz"
kind = "mode_hz"
index = 1
"#
        ),
    );
    Study::load(&path).unwrap()
}

fn run_into(
    study: &Study,
    out: &Path,
    shard: Option<Shard>,
    threads: usize,
    resume: bool,
    observer: &dyn Observer,
) -> mvis_study::RunOutcome {
    std::fs::create_dir_all(out).unwrap();
    mvis_study::run::run(
        study,
        &RunOptions {
            out_dir: out.to_path_buf(),
            shard,
            resume,
            threads: Some(threads),
        },
        observer,
    )
    .unwrap()
}

/// Writes the shard record `mvis study --shard` writes beside a shard's CSV.
fn write_record(study: &Study, dir: &Path, index: u64, count: u64, o: &mvis_study::RunOutcome) {
    let record = mvis_study::merge::ShardRecord {
        study: study.path.clone(),
        fingerprint: study.fingerprint.clone(),
        title: study.title.clone(),
        kind: study.kind.as_str().into(),
        designs: study.designs,
        shard_index: index,
        shard_count: count,
        columns: study.columns(),
        parameters: study.parameters.len(),
        metrics: study.metrics.len(),
        complete: o.complete,
        wall_time_s: o.wall_time_s,
        evaluated: o.evaluated,
    };
    std::fs::write(
        dir.join(mvis_study::merge::record_name(index, count)),
        serde_json::to_string(&record).unwrap(),
    )
    .unwrap();
}

#[test]
fn sharded_threaded_and_resumed_studies_are_byte_identical() {
    let dir = tempfile::tempdir().unwrap();
    let study = monte_carlo(dir.path(), "monte_carlo");
    let whole = dir.path().join("whole");
    let o = run_into(&study, &whole, None, 2, false, &Silent);
    let reference = std::fs::read(whole.join("study.csv")).unwrap();
    // A normal with mean 60 and std 30 draws some negative dampings: failed rows, kept.
    assert!(
        o.failed > 0 && o.ok > 100,
        "{} ok, {} failed",
        o.ok,
        o.failed
    );
    let text = String::from_utf8(reference.clone()).unwrap();
    let failed = text.lines().find(|l| l.contains(",failed,")).unwrap();
    assert!(failed.contains("strut.damping_n_s_per_m"), "{failed}");
    assert_eq!(text.lines().count(), 151);

    let one = dir.path().join("one_thread");
    run_into(&study, &one, None, 1, false, &Silent);
    assert_eq!(
        std::fs::read(one.join("study.csv")).unwrap(),
        reference,
        "threads change study.csv"
    );

    // Three shards, merged.
    let sharded = dir.path().join("sharded");
    for i in 0..3 {
        let s = Shard { index: i, count: 3 };
        let o = run_into(&study, &sharded, Some(s), 1, false, &Silent);
        write_record(&study, &sharded, i, 3, &o);
        if i == 1 {
            // Merging with a shard missing names the missing designs and writes nothing.
            let e = mvis_study::merge::merge(&sharded).unwrap_err();
            assert!(matches!(e, StudyError::Missing { count: 50, .. }), "{e}");
            assert!(e.to_string().contains("2, 5, 8"), "{e}");
            assert!(!sharded.join("study.csv").exists());
        }
    }
    mvis_study::merge::merge(&sharded).unwrap();
    assert_eq!(
        std::fs::read(sharded.join("study.csv")).unwrap(),
        reference,
        "shards change study.csv"
    );

    // Stopped after 40 designs, then resumed.
    let resumed = dir.path().join("resumed");
    let stop = StopAfter {
        limit: 40,
        done: AtomicU64::new(0),
    };
    let o = run_into(&study, &resumed, None, 2, false, &stop);
    assert!(!o.complete);
    let kept = std::fs::read_to_string(resumed.join("study.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert!((40..150).contains(&kept), "{kept} rows kept");
    // Every kept row is the reference's row for that design (the threads may leave gaps).
    let whole_text = String::from_utf8(reference.clone()).unwrap();
    let partial = std::fs::read_to_string(resumed.join("study.csv")).unwrap();
    assert!(partial.lines().all(|l| whole_text.lines().any(|w| w == l)));
    let o = run_into(&study, &resumed, None, 2, true, &Silent);
    assert!(o.complete);
    assert_eq!(o.resumed as usize, kept);
    assert_eq!(o.evaluated as usize, 150 - kept);
    assert_eq!(
        std::fs::read(resumed.join("study.csv")).unwrap(),
        reference,
        "resume changes study.csv"
    );
}

#[test]
fn latin_hypercube_draws_each_stratum_of_each_parameter_once() {
    let dir = tempfile::tempdir().unwrap();
    let study = monte_carlo(dir.path(), "latin_hypercube");
    let strata = mvis_study::design::Strata::new(&study);
    let n = study.designs as usize;
    let mut seen = vec![vec![false; n]; 3];
    for i in 0..n as u64 {
        let v = mvis_study::design::values(&study, &strata, i).unwrap();
        // Uniform: (v − low)/(high − low); normal and lognormal through their CDFs via the
        // stratum of the standard normal quantile.
        let u = [
            (v[0] - 1.5e4) / 1.0e4,
            normal_cdf((v[1] - 60.0) / 30.0),
            normal_cdf((v[2] / 24.0).ln() / 0.1),
        ];
        for (p, u) in u.iter().enumerate() {
            let s = (u * n as f64).floor() as usize;
            assert!(!seen[p][s], "parameter {p}: stratum {s} twice");
            seen[p][s] = true;
        }
    }
    assert!(seen.iter().all(|s| s.iter().all(|x| *x)));
}

/// Φ by the complementary error function's continued fraction-free series (Abramowitz &
/// Stegun 26.2.17 is too coarse for strata of 1/150; this uses erfc by Chebyshev fitting
/// from Numerical Recipes, relative error < 1.2e-7, ample for locating a stratum's middle).
fn normal_cdf(z: f64) -> f64 {
    let x = z / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.5 * x.abs());
    let y = t
        * (-x * x - 1.26551223
            + t * (1.00002368
                + t * (0.37409196
                    + t * (0.09678418
                        + t * (-0.18628806
                            + t * (0.27886807
                                + t * (-1.13520398
                                    + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277)))))))))
            .exp();
    let erfc = if x >= 0.0 { y } else { 2.0 - y };
    1.0 - 0.5 * erfc
}

#[test]
fn the_optimiser_finds_the_three_parameter_isolators_optimal_damping_of_a_dense_scan() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::env::var_os("CARGO_MANIFEST_DIR")
        .map_or_else(
            || std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")),
            std::path::PathBuf::from,
        )
        .join("../../scenarios/reference/three_parameter_cubic.toml");
    std::fs::copy(&base, dir.path().join("three.toml")).unwrap();
    let head = r#"[study]
scenario = "three.toml"
"#;
    let metric = r#"[[metric]]
name = "peak_z_db"
kind = "peak_db"
pair = "fz>fz"
"#;
    let opt = write_study(
        dir.path(),
        "opt.toml",
        &format!(
            "{head}kind = \"optimize\"\n[[parameter]]\nkey = \"strut.damping_n_s_per_m\"\nlow = 20.0\nhigh = 2000.0\n{metric}[objective]\nminimize = \"peak_z_db\"\nmax_evaluations = 80\n"
        ),
    );
    let scan = write_study(
        dir.path(),
        "scan.toml",
        &format!(
            "{head}kind = \"grid\"\n[[parameter]]\nkey = \"strut.damping_n_s_per_m\"\nstart = 20.0\nstop = 2000.0\npoints = 1500\nspacing = \"log\"\n{metric}"
        ),
    );
    let out_opt = dir.path().join("opt");
    let o = run_into(
        &Study::load(&opt).unwrap(),
        &out_opt,
        None,
        1,
        false,
        &Silent,
    );
    let best = o.optimum.unwrap();
    let c_opt = best.parameters["strut.damping_n_s_per_m"];
    let out_scan = dir.path().join("scan");
    run_into(
        &Study::load(&scan).unwrap(),
        &out_scan,
        None,
        2,
        false,
        &Silent,
    );
    let (c_scan, pk_scan) = rows(&out_scan.join("study.csv"))
        .iter()
        .map(|r| {
            (
                r["strut.damping_n_s_per_m"].parse::<f64>().unwrap(),
                r["peak_z_db"].parse::<f64>().unwrap(),
            )
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    // The scan's spacing is 0.31 %: its best point is within 0.16 % of the optimum.
    assert!(
        (c_opt / c_scan - 1.0).abs() < 0.01,
        "optimiser {c_opt} vs scan {c_scan} N·s/m"
    );
    assert!(
        best.metrics["peak_z_db"] <= pk_scan + 1e-6,
        "{} vs {pk_scan}",
        best.metrics["peak_z_db"]
    );
    // An interior optimum, not a bound.
    assert!(c_scan > 25.0 && c_scan < 1900.0, "{c_scan}");
    assert!(best.history.len() <= 80 && best.history.len() > 5);
}

#[test]
fn a_constraint_moves_the_optimum_to_its_boundary() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::env::var_os("CARGO_MANIFEST_DIR")
        .map_or_else(
            || std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")),
            std::path::PathBuf::from,
        )
        .join("../../scenarios/reference/three_parameter_cubic.toml");
    std::fs::copy(&base, dir.path().join("three.toml")).unwrap();
    let study_text = |max: f64| {
        format!(
            r#"[study]
scenario = "three.toml"
kind = "optimize"
[[parameter]]
key = "strut.damping_n_s_per_m"
low = 20.0
high = 2000.0
[[metric]]
name = "peak_z_db"
kind = "peak_db"
pair = "fz>fz"
[[metric]]
name = "att_100_db"
kind = "attenuation_db"
pair = "fz>fz"
frequency_hz = 100.0
[objective]
minimize = "peak_z_db"
max_evaluations = 80
[[constraint]]
metric = "att_100_db"
max = {max:?}
"#
        )
    };
    // The study of `text` run into a folder of `name`.
    let optimise = |name: &str, text: &str| {
        let path = write_study(dir.path(), &format!("{name}.toml"), text);
        run_into(
            &Study::load(&path).unwrap(),
            &dir.path().join(name),
            None,
            1,
            false,
            &Silent,
        )
    };
    // Unconstrained optimum first, then a bound on the attenuation tighter than it meets.
    let free = write_study(dir.path(), "free.toml", &study_text(100.0));
    let o = run_into(
        &Study::load(&free).unwrap(),
        &dir.path().join("free"),
        None,
        1,
        false,
        &Silent,
    );
    let free_best = o.optimum.unwrap();
    let att_free = free_best.metrics["att_100_db"];
    let bound = att_free - 1.0;
    let tight = write_study(dir.path(), "tight.toml", &study_text(bound));
    let o = run_into(
        &Study::load(&tight).unwrap(),
        &dir.path().join("tight"),
        None,
        1,
        false,
        &Silent,
    );
    let best = o.optimum.unwrap();
    let att = best.metrics["att_100_db"];
    assert!(att <= bound + 1e-9, "constraint violated: {att} > {bound}");
    assert!(
        att > bound - 0.05,
        "the optimum should sit on the constraint: {att} vs {bound}"
    );
    assert!(best.metrics["peak_z_db"] > free_best.metrics["peak_z_db"]);
    assert!(best.at_bounds.is_empty(), "{:?}", best.at_bounds);
    assert!(free_best.at_bounds.is_empty(), "{:?}", free_best.at_bounds);
    // Pins a review finding: an optimum on its box's bound was reported as any other. A box
    // below the free optimum's damping puts the best design on its upper bound, said so.
    let c_free = free_best.parameters["strut.damping_n_s_per_m"];
    let low_box = study_text(100.0)
        .replace("low = 20.0", &format!("low = {:?}", c_free / 4.0))
        .replace("high = 2000.0", &format!("high = {:?}", c_free / 2.0));
    let o = optimise("low_box", &low_box);
    let best = o.optimum.unwrap();
    assert_eq!(best.at_bounds.len(), 1, "{:?}", best.at_bounds);
    assert!(
        best.at_bounds[0].starts_with("strut.damping_n_s_per_m = ")
            && best.at_bounds[0].ends_with("(upper bound)"),
        "{:?}",
        best.at_bounds
    );
    // Pins a review finding: a stop at max_evaluations = 15 after 13 designs (the
    // optimiser asked for two points again) read as if 15 had run.
    let infeasible = study_text(-300.0).replace("max_evaluations = 80", "max_evaluations = 15");
    let o = optimise("infeasible", &infeasible);
    let best = o.optimum.unwrap();
    assert!(best.best_design.is_none());
    assert!(best.nearest_infeasible_design.is_some());
    let distinct = o.ok + o.failed;
    assert!(distinct < 15, "{distinct}");
    assert!(
        best.termination.contains("15 evaluations by the optimiser")
            && best.termination.contains(&format!(
                "{distinct} distinct designs ({} points",
                15 - distinct
            )),
        "{}",
        best.termination
    );
    // A second review: an infeasible study said nothing of the box. att_100 falls with the
    // damping here, so with evaluations enough the search ends on the box's lower bound,
    // and the design nearest to feasibility is said to sit there.
    let o = optimise("infeasible80", &study_text(-300.0));
    let best = o.optimum.unwrap();
    assert!(best.best_design.is_none());
    assert!(best.nearest_infeasible_design.is_some());
    assert!(
        best.at_bounds.len() == 1 && best.at_bounds[0].ends_with("(lower bound)"),
        "{:?}",
        best.at_bounds
    );
}

#[test]
fn bad_study_input_is_named_before_any_design_runs() {
    let dir = tempfile::tempdir().unwrap();
    dashpot_scenario(dir.path());
    let cases = [
        (
            "key = \"strut.damper_typo_m\"\nvalues = [1.0]",
            "parameter[0].key",
            "not a key of the scenario schema",
        ),
        (
            "key = \"strut.damping_n_s_per_m\"\nlow = 5.0\nhigh = 1.0",
            "parameter[0]",
            "must be below high",
        ),
        (
            "key = \"strut.damping_n_s_per_m\"\nvalues = [1.0]\nstep = 3",
            "unknown field",
            "step",
        ),
    ];
    for (kind, (param, field, reason)) in ["grid", "optimize", "grid"].iter().zip(cases) {
        let objective = if *kind == "optimize" {
            "[objective]\nminimize = \"peak_z_db\"\n"
        } else {
            ""
        };
        let text = format!(
            "[study]\nscenario = \"dashpot.toml\"\nkind = \"{kind}\"\n[[parameter]]\n{param}\n[[metric]]\nname = \"peak_z_db\"\nkind = \"peak_db\"\npair = \"fz>fz\"\n{objective}"
        );
        let path = write_study(dir.path(), "bad.toml", &text);
        let e = Study::load(&path).unwrap_err().to_string();
        assert!(
            e.contains("bad.toml") && e.contains(field) && e.contains(reason),
            "{e}"
        );
        // Located: file:line:column.
        assert!(e.contains("bad.toml:"), "{e}");
    }
    // A pair whose input is not among the transmissibility inputs.
    let scenario = std::fs::read_to_string(dir.path().join("dashpot.toml")).unwrap();
    std::fs::write(
        dir.path().join("dashpot.toml"),
        scenario.replace("points = 200", "points = 200\ninputs = [\"fx\"]"),
    )
    .unwrap();
    let path = write_study(
        dir.path(),
        "pair.toml",
        "[study]\nscenario = \"dashpot.toml\"\nkind = \"grid\"\n[[parameter]]\nkey = \"strut.damping_n_s_per_m\"\nvalues = [10.0]\n[[metric]]\nname = \"p\"\nkind = \"peak_db\"\npair = \"fz>fz\"\n",
    );
    let e = Study::load(&path).unwrap_err().to_string();
    assert!(
        e.contains("metric[0].pair")
            && e.contains("not among the base scenario's transmissibility inputs (fx)"),
        "{e}"
    );
}

/// Pins a review finding: a study's designs dropped their scenario's warnings, so oil at
/// 2000 °C was a column of `ok` rows (`mvis check` warns "outside −60–150 °C"). The warnings
/// the parameters reach at the ends of their ranges are now in study.json and on stderr.
#[test]
fn warnings_the_parameters_reach_are_kept() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::env::var_os("CARGO_MANIFEST_DIR")
        .map_or_else(
            || std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")),
            std::path::PathBuf::from,
        )
        .join("../../scenarios/default.toml")
        .canonicalize()
        .unwrap();
    let text = |values: &str| {
        format!(
            "[study]\nscenario = {:?}\nkind = \"grid\"\n[[parameter]]\nkey = \"strut.damper.temperature_c\"\nvalues = {values}\n[[metric]]\nname = \"f1\"\nkind = \"mode_hz\"\nindex = 1\n",
            base.display().to_string()
        )
    };
    let hot = Study::load(&write_study(
        dir.path(),
        "hot.toml",
        &text("[25.0, 2000.0]"),
    ))
    .unwrap();
    let w = mvis_study::evaluate::range_warnings(&hot);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].starts_with("at strut.damper.temperature_c = 2000: ")
            && w[0].contains("outside -60–150 °C"),
        "{w:?}"
    );
    let mild = Study::load(&write_study(dir.path(), "mild.toml", &text("[0.0, 60.0]"))).unwrap();
    assert!(mvis_study::evaluate::range_warnings(&mild).is_empty());
    // A second review: the warnings hung on the list's first value (a refused one dropped
    // them all), and a value inside the list was not checked. −300 °C is refused (its design
    // fails, with the reason in its row); −100 °C is warned about.
    let cold = Study::load(&write_study(
        dir.path(),
        "cold.toml",
        &text("[-300.0, -100.0, 25.0]"),
    ))
    .unwrap();
    let cw = mvis_study::evaluate::range_warnings(&cold);
    assert_eq!(cw.len(), 1, "{cw:?}");
    assert!(
        cw[0].starts_with("at strut.damper.temperature_c = -100: "),
        "{cw:?}"
    );
    // In study.json.
    let out = dir.path().join("hot");
    let o = run_into(&hot, &out, None, 1, false, &Silent);
    let summary =
        mvis_study::plots::summary(&hot, &o, &[], mvis_study::evaluate::range_warnings(&hot))
            .unwrap();
    assert_eq!(summary.warnings, w);
}

/// Pins a review finding: docs/study.md says the metrics come from the base scenario's first
/// method, but `methods` is kept in running order, so ["harmonic_balance", "linear"] took
/// the linear metrics (16.20 dB where harmonic balance gives 15.68).
#[test]
fn the_metrics_come_from_the_first_method_as_written() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dashpot_scenario(dir.path());
    let metric = "[[metric]]\nname = \"p\"\nkind = \"peak_db\"\npair = \"fz>fz\"\n";
    let study_text = format!(
        "[study]\nscenario = \"dashpot.toml\"\nkind = \"grid\"\n[[parameter]]\nkey = \"strut.damping_n_s_per_m\"\nvalues = [60.0]\n{metric}"
    );
    let text = std::fs::read_to_string(&scenario).unwrap();
    for (methods, first) in [
        ("[\"time_domain\", \"linear\"]", Method::TimeDomain),
        ("[\"linear\", \"time_domain\"]", Method::Linear),
        (
            "[\"equivalent_linear\", \"linear\"]",
            Method::EquivalentLinear,
        ),
    ] {
        std::fs::write(
            &scenario,
            text.replace("methods = [\"linear\"]", &format!("methods = {methods}")),
        )
        .unwrap();
        let path = write_study(dir.path(), "first.toml", &study_text);
        let study = Study::load(&path).unwrap();
        assert_eq!(study.request.unwrap().methods, [first], "{methods}");
    }
    // And the numbers are that method's (a second review found them linear's under an
    // equivalent_linear label: each design's request is re-resolved in running order). At
    // 5000 N on fluid struts the equivalent-linear peak differs from the linear one.
    let base = std::env::var_os("CARGO_MANIFEST_DIR")
        .map_or_else(
            || std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")),
            std::path::PathBuf::from,
        )
        .join("../../scenarios/reference/fluid_entrance_cubic.toml");
    let fluid = std::fs::read_to_string(base)
        .unwrap()
        .replace("points = 120", "points = 30");
    let peak = |methods: &str| {
        std::fs::write(
            dir.path().join("fluid.toml"),
            fluid.replace(
                "methods = [\"linear\", \"equivalent_linear\"]",
                &format!("methods = {methods}"),
            ),
        )
        .unwrap();
        let path = write_study(
            dir.path(),
            "fluid_study.toml",
            &format!(
                "[study]\nscenario = \"fluid.toml\"\nkind = \"grid\"\n[[parameter]]\nkey = \"transmissibility.excitation_amplitude\"\nvalues = [5000.0]\n{metric}"
            ),
        );
        let out = dir.path().join(format!("o{}", methods.len()));
        run_into(&Study::load(&path).unwrap(), &out, None, 1, false, &Silent);
        rows(&out.join("study.csv"))[0]["p"].parse::<f64>().unwrap()
    };
    let eq_first = peak("[\"equivalent_linear\", \"linear\"]");
    let eq_only = peak("[\"equivalent_linear\"]");
    let linear = peak("[\"linear\"]");
    assert_eq!(eq_first, eq_only);
    assert!((eq_first - linear).abs() > 1e-3, "{eq_first} vs {linear}");
}

/// Pins a review finding: a grid from −1.7e308 to 1.7e308 gave −inf and inf (the weighted
/// ends overflowed), and a lognormal of sigma = 800 drew inf: study.csv then held cells its
/// own reader refused, so the study died on its own table (exit 2, no study.json). Grid
/// values stay finite; draws that could overflow are refused before any design runs.
#[test]
fn draws_that_would_overflow_are_refused_and_extreme_grid_ends_stay_finite() {
    let dir = tempfile::tempdir().unwrap();
    dashpot_scenario(dir.path());
    let metric = "[[metric]]\nname = \"p\"\nkind = \"peak_db\"\npair = \"fz>fz\"\n";
    let grid = write_study(
        dir.path(),
        "grid.toml",
        &format!(
            "[study]\nscenario = \"dashpot.toml\"\nkind = \"grid\"\n[[parameter]]\nkey = \"strut.damping_n_s_per_m\"\nstart = -1.7e308\nstop = 1.7e308\npoints = 3\n[[parameter]]\nkey = \"strut.stiffness_n_per_m\"\nstart = 1e-300\nstop = 1e300\npoints = 3\nspacing = \"log\"\n{metric}"
        ),
    );
    let study = Study::load(&grid).unwrap();
    let values = |k: usize| match &study.parameters[k].domain {
        mvis_study::file::Domain::Values(v) => v.clone(),
        d => panic!("{d:?}"),
    };
    assert_eq!(values(0), [-1.7e308, 0.0, 1.7e308]);
    let log = values(1);
    assert!(log.iter().all(|v| v.is_finite()), "{log:?}");
    assert!((log[1] - 1.0).abs() < 1e-9, "{log:?}");
    let cases = [
        (
            "distribution = \"lognormal\"\nmedian = 1000.0\nsigma = 800.0",
            "parameter[0].sigma",
            "beyond the largest float",
        ),
        (
            "distribution = \"normal\"\nmean = 0.0\nstd = 1e308",
            "parameter[0].std",
            "beyond the largest float",
        ),
        (
            "distribution = \"uniform\"\nlow = -1.7e308\nhigh = 1.7e308",
            "parameter[0].low",
            "wider than the largest float",
        ),
    ];
    for (param, field, reason) in cases {
        let path = write_study(
            dir.path(),
            "mc_bad.toml",
            &format!(
                "[study]\nscenario = \"dashpot.toml\"\nkind = \"monte_carlo\"\nsamples = 4\nseed = 1\n[[parameter]]\nkey = \"strut.damping_n_s_per_m\"\n{param}\n{metric}"
            ),
        );
        let e = Study::load(&path).unwrap_err().to_string();
        assert!(
            e.contains("mc_bad.toml:") && e.contains(field) && e.contains(reason),
            "{e}"
        );
    }
}

#[test]
fn resume_and_merge_refuse_rows_of_another_study_or_a_corrupted_row() {
    let dir = tempfile::tempdir().unwrap();
    let study = monte_carlo(dir.path(), "monte_carlo");
    let out = dir.path().join("run");
    run_into(&study, &out, None, 2, false, &Silent);
    let csv = out.join("study.csv");
    let good = std::fs::read_to_string(&csv).unwrap();
    // The same file with another seed: its rows are not this study's.
    let text = std::fs::read_to_string(&study.path)
        .unwrap()
        .replace("seed = 7", "seed = 8");
    std::fs::write(&study.path, text).unwrap();
    let other = Study::load(&study.path).unwrap();
    assert_ne!(other.fingerprint, study.fingerprint);
    let e = mvis_study::run::run(
        &other,
        &RunOptions {
            out_dir: out.clone(),
            resume: true,
            ..Default::default()
        },
        &Silent,
    )
    .unwrap_err();
    assert!(
        e.is_bad_input() && e.to_string().contains("another version of the study"),
        "{e}"
    );
    assert_eq!(
        std::fs::read_to_string(&csv).unwrap(),
        good,
        "a refused resume must not touch the file"
    );
    // A row cut short (but ending in a newline) is refused, naming its line.
    let mut lines: Vec<&str> = good.lines().collect();
    let cut = &lines[5][..lines[5].len() / 2];
    lines[5] = cut;
    std::fs::write(&csv, lines.join("\n") + "\n").unwrap();
    let e = mvis_study::run::run(
        &study,
        &RunOptions {
            out_dir: out.clone(),
            resume: true,
            ..Default::default()
        },
        &Silent,
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("line 6 is not a row of this study"),
        "{e}"
    );
    // Shards of two fingerprints do not merge.
    let sh = dir.path().join("sh");
    for (i, s) in [(0, &study), (1, &other)] {
        let o = run_into(
            s,
            &sh,
            Some(Shard { index: i, count: 2 }),
            1,
            false,
            &Silent,
        );
        write_record(s, &sh, i, 2, &o);
    }
    let e = mvis_study::merge::merge(&sh).unwrap_err();
    assert!(e.to_string().contains("not of the same study"), "{e}");
    assert!(!sh.join("study.csv").exists());
}

#[test]
fn each_parameter_key_is_checked_alone_and_blamed_by_its_index() {
    let dir = tempfile::tempdir().unwrap();
    dashpot_scenario(dir.path());
    let cases = [
        ("payload.com_m", "[1.0]", "is an array of the scenario"),
        ("strut", "[1.0]", "is a table of the scenario"),
        (
            "strut.override.9.stiffness_n_per_m",
            "[1.0]",
            "9 is not a strut index",
        ),
        ("strut.override.2.index", "[3.0]", "cannot be varied"),
        (
            "transmissibility.points",
            "[60.0, 2.5]",
            "2.5 does not fit the scenario schema",
        ),
        ("strut.stiffnes", "[1.0]", "strut.stiffnes is not a key"),
    ];
    for (key, values, reason) in cases {
        let text = format!(
            "[study]\nscenario = \"dashpot.toml\"\nkind = \"grid\"\n[[parameter]]\nkey = \"strut.damping_n_s_per_m\"\nvalues = [10.0]\n[[parameter]]\nkey = \"{key}\"\nvalues = {values}\n[[metric]]\nname = \"p\"\nkind = \"peak_db\"\npair = \"fz>fz\"\n"
        );
        let path = write_study(dir.path(), "keys.toml", &text);
        let e = Study::load(&path).unwrap_err().to_string();
        assert!(
            e.contains("keys.toml:8:") && e.contains("parameter[1].key") && e.contains(reason),
            "{key}: {e}"
        );
    }
    // An integer key the base scenario leaves out takes whole values.
    let text = "[study]\nscenario = \"dashpot.toml\"\nkind = \"grid\"\n[[parameter]]\nkey = \"transmissibility.window_cycles\"\nvalues = [4.0]\n[[metric]]\nname = \"p\"\nkind = \"peak_db\"\npair = \"fz>fz\"\n";
    let path = write_study(dir.path(), "int.toml", text);
    Study::load(&path).unwrap();
}

#[test]
fn log_spacing_draws_log_uniform_values_and_scales_the_optimiser() {
    let dir = tempfile::tempdir().unwrap();
    dashpot_scenario(dir.path());
    let path = write_study(
        dir.path(),
        "log.toml",
        "[study]\nscenario = \"dashpot.toml\"\nkind = \"latin_hypercube\"\nsamples = 100\n[[parameter]]\nkey = \"strut.damping_n_s_per_m\"\ndistribution = \"uniform\"\nlow = 1.0\nhigh = 10000.0\nspacing = \"log\"\n[[metric]]\nname = \"p\"\nkind = \"peak_db\"\npair = \"fz>fz\"\n",
    );
    let study = Study::load(&path).unwrap();
    let strata = mvis_study::design::Strata::new(&study);
    // Log-uniform strata: exactly one draw per decade quarter... each of the 100 strata of
    // ln c holds one design.
    let mut seen = [false; 100];
    for i in 0..100 {
        let c = mvis_study::design::values(&study, &strata, i).unwrap()[0];
        let s = (c.log10() / 4.0 * 100.0).floor() as usize;
        assert!(!seen[s], "stratum {s} twice");
        seen[s] = true;
    }
    // spacing on a normal is refused.
    let bad = write_study(
        dir.path(),
        "bad.toml",
        "[study]\nscenario = \"dashpot.toml\"\nkind = \"monte_carlo\"\nsamples = 3\n[[parameter]]\nkey = \"strut.damping_n_s_per_m\"\ndistribution = \"normal\"\nmean = 60.0\nstd = 1.0\nspacing = \"log\"\n[[metric]]\nname = \"p\"\nkind = \"peak_db\"\npair = \"fz>fz\"\n",
    );
    let e = Study::load(&bad).unwrap_err().to_string();
    assert!(e.contains("parameter[0].spacing"), "{e}");
}

#[test]
fn resume_refuses_a_row_whose_parameters_are_not_the_designs() {
    let dir = tempfile::tempdir().unwrap();
    let study = monte_carlo(dir.path(), "monte_carlo");
    let out = dir.path().join("run");
    run_into(&study, &out, None, 2, false, &Silent);
    let csv = out.join("study.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    // Design 7's stiffness replaced by another valid-looking number.
    let forged: Vec<String> = text
        .lines()
        .map(|l| {
            if l.starts_with("7,") {
                let mut cells: Vec<&str> = l.split(',').collect();
                cells[1] = "20000";
                cells.join(",")
            } else {
                l.to_string()
            }
        })
        .collect();
    std::fs::write(&csv, forged.join("\n") + "\n").unwrap();
    let e = mvis_study::run::run(
        &study,
        &RunOptions {
            out_dir: out.clone(),
            resume: true,
            ..Default::default()
        },
        &Silent,
    )
    .unwrap_err();
    assert!(
        e.is_bad_input() && e.to_string().contains("design 7 holds other parameters"),
        "{e}"
    );
}
