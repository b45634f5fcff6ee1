//! A seeded mutation fuzzer over every shipped scenario, the URDF and the harmonics CSV,
//! through the real `mvis` executable.
//!
//! Every input must end in one of:
//! - exit 0 with finite outputs (no NaN or infinity in a CSV or in the JSON on stdout);
//! - exit 2 (bad input) with a message that names the file and a line (`file:line:col`, the
//!   TOML parser's "line N, column M", a CSV's "line N"), or the key when it is a default the
//!   file does not hold (`file: simulation.duration_s: …`);
//! - exit 1 from the modal analysis (`modes: …`), which names why no eigenvalue can be trusted
//!   (an ill-conditioned or overflowing model: no key to point at), or from the finiteness
//!   check of every result file (`… is not finite (NaN or infinite)`, naming the quantity).
//!
//! and never in a panic (101), an abort (134), a signal, or a hang (a per-case timeout).
//!
//! `MVIS_FUZZ_CASES` sets the number of generated inputs (default 2000, CI; 100000 for the long
//! mode), `MVIS_FUZZ_SEED` the seed (default 1), `MVIS_FUZZ_ONLY` one case to run alone (its
//! mutated file printed, for reproducing a failure). Each input runs `check`; those that pass and
//! whose `check --json` `expected_work` is small also run `modes`, `disturbance` (for a
//! disturbance) and `run --no-mcap --no-rerun` or `damper`. The counts are printed.
#![allow(clippy::unwrap_used, missing_docs)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

use mvis_test_support::repo_path;

const EXE: &str = env!("CARGO_BIN_EXE_mvis");
/// A case that takes longer than this hangs. A hang detector, not a timing test: case 368 (a three_parameter strut of k_b = 3.7 N/m, whose
/// 108 s time constant keeps its stepped sine from settling before max_windows) takes 20 s
/// alone and was killed at 30 s on a loaded two-core machine.
const TIMEOUT_S: u32 = 90;
/// Runs are only tried for inputs whose expected work is below this.
const SMALL_WORK_STEPS: f64 = 3e5;

/// SplitMix64: a tiny deterministic generator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[self.below(v.len())]
    }
}

const EXTREMES: [&str; 22] = [
    "0",
    "0.0",
    "-1.0",
    "-0.0",
    "1e300",
    "-1e300",
    "1e-300",
    "1e-9",
    "1e9",
    "nan",
    "inf",
    "-inf",
    "1e400",
    "9223372036854775807",
    "-5",
    "1e6",
    "2",
    "0.5",
    "1e-3",
    "1e12",
    "3.7",
    "100000",
];
const TYPE_SWAPS: [&str; 8] = [
    "\"x\"",
    "[1.0, 2.0]",
    "true",
    "{ a = 1 }",
    "[]",
    "\"\"",
    "[[1.0]]",
    "1979-05-27",
];

/// Byte ranges of the numeric literals of a text (a digit run with its sign, point and
/// exponent).
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit()
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'));
        if starts {
            let mut s = i;
            if s > 0 && (b[s - 1] == b'-' || b[s - 1] == b'+') {
                s -= 1;
            }
            let mut e = i;
            while e < b.len()
                && (b[e].is_ascii_digit()
                    || b[e] == b'.'
                    || b[e] == b'e'
                    || b[e] == b'E'
                    || ((b[e] == b'-' || b[e] == b'+') && (b[e - 1] == b'e' || b[e - 1] == b'E')))
            {
                e += 1;
            }
            out.push((s, e));
            i = e;
        } else {
            i += 1;
        }
    }
    out
}

/// One random mutation of a text file of kind `ext` (`toml`, `urdf`, `csv`).
fn mutate(rng: &mut Rng, text: &str, ext: &str) -> String {
    let nums = numbers(text);
    let lines: Vec<&str> = text.lines().collect();
    match rng.below(10) {
        // A numeric extreme in place of a number (the most common mutation).
        0..=3 if !nums.is_empty() => {
            let (s, e) = *rng.pick(&nums);
            format!("{}{}{}", &text[..s], rng.pick(&EXTREMES), &text[e..])
        }
        // A value of another type.
        4 if !nums.is_empty() && ext == "toml" => {
            let (s, e) = *rng.pick(&nums);
            format!("{}{}{}", &text[..s], rng.pick(&TYPE_SWAPS), &text[e..])
        }
        // A line deleted or duplicated.
        5 | 6 if !lines.is_empty() => {
            let k = rng.below(lines.len());
            let mut v: Vec<&str> = lines.clone();
            if rng.below(2) == 0 {
                v.remove(k);
            } else {
                v.insert(k, lines[k]);
            }
            v.join("\n") + "\n"
        }
        // Truncated.
        7 => {
            let mut cut = rng.below(text.len().max(1));
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            text[..cut].to_string()
        }
        // An unknown key, or deep nesting.
        8 => match ext {
            "toml" => {
                let k = rng.below(lines.len().max(1));
                let mut v: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
                let junk = if rng.below(2) == 0 {
                    "unknown_key_m = 1.0".to_string()
                } else {
                    format!("deep = {}1{}", "[".repeat(5000), "]".repeat(5000))
                };
                v.insert(k.min(v.len()), junk);
                v.join("\n") + "\n"
            }
            "urdf" => {
                let at = text.find("<link").unwrap_or(0);
                let depth = 1 + rng.below(20_000);
                format!(
                    "{}{}{}{}",
                    &text[..at],
                    "<a>".repeat(depth),
                    "</a>".repeat(depth),
                    &text[at..]
                )
            }
            _ => text.replace(',', if rng.below(2) == 0 { ";" } else { ",," }),
        },
        // Several mutations at once.
        _ => {
            let once = mutate(rng, text, ext);
            mutate(rng, &once, ext)
        }
    }
}

/// The inputs: every shipped scenario, and the shipped URDF and CSV under the scenarios that
/// use them.
fn corpus() -> Vec<(PathBuf, String)> {
    let mut files = Vec::new();
    let mut stack = vec![repo_path("scenarios")];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "toml") {
                files.push(p);
            }
        }
    }
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let rel = p
                .strip_prefix(repo_path(""))
                .unwrap()
                .to_string_lossy()
                .into_owned();
            (p, rel)
        })
        .collect()
}

/// Copies `scenarios/` and `models/` into `dir` so that relative paths resolve.
fn mirror(dir: &Path) {
    for top in ["scenarios", "models"] {
        let mut stack = vec![repo_path(top)];
        while let Some(d) = stack.pop() {
            let rel = d.strip_prefix(repo_path("")).unwrap();
            std::fs::create_dir_all(dir.join(rel)).unwrap();
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else {
                    std::fs::copy(&p, dir.join(p.strip_prefix(repo_path("")).unwrap())).unwrap();
                }
            }
        }
    }
}

struct Outcome {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

fn mvis(args: &[&str], cwd: &Path) -> Outcome {
    let o = Command::new("timeout")
        .arg("--signal=KILL")
        .arg(TIMEOUT_S.to_string())
        .arg(EXE)
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap();
    Outcome {
        code: o.status.code(),
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
    }
}

fn located(stderr: &str, file: &str) -> bool {
    let has_file = stderr.contains(file);
    let colon_loc = stderr.match_indices(file).any(|(i, _)| {
        let rest = &stderr[i + file.len()..];
        let mut parts = rest.splitn(4, ':');
        parts.next() == Some("")
            && parts
                .next()
                .is_some_and(|l| !l.is_empty() && l.chars().all(|c| c.is_ascii_digit()))
            && parts
                .next()
                .is_some_and(|c| !c.is_empty() && c.chars().all(|c| c.is_ascii_digit()))
    });
    let toml_loc = stderr.contains("TOML parse error at line");
    // A CSV's line ("harmonic table: line 7: …").
    let csv_line = stderr.contains(": line ");
    // A key with its default, which the file does not hold ("file: simulation.duration_s: …"):
    // named, but there is no line to point at.
    let default_key = stderr.match_indices(file).any(|(i, _)| {
        let rest = &stderr[i + file.len()..];
        rest.strip_prefix(": ").is_some_and(|r| {
            let key = r.split(':').next().unwrap_or("");
            !key.is_empty()
                && key.contains('.')
                && key
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "._[]".contains(c))
        })
    });
    has_file && (colon_loc || toml_loc || csv_line || default_key)
}

/// What is wrong with an outcome, if anything.
fn verdict(o: &Outcome, file: &str, out_dir: Option<&Path>) -> Option<String> {
    match o.code {
        Some(0) => {
            for s in [&o.stdout] {
                if s.contains("NaN") || s.contains(": inf") || s.contains(":inf") {
                    return Some("exit 0 with NaN or inf on stdout".into());
                }
            }
            if let Some(d) = out_dir {
                for e in std::fs::read_dir(d).into_iter().flatten().flatten() {
                    let p = e.path();
                    let name = p.file_name().unwrap().to_string_lossy().into_owned();
                    if name.contains("partial") || name == ".mvis.lock" {
                        return Some(format!("left {name} behind"));
                    }
                    if p.extension().is_some_and(|x| x == "csv") {
                        let t = std::fs::read_to_string(&p).unwrap_or_default();
                        if t.split([',', '\n']).any(|c| {
                            let c = c.trim().trim_start_matches('-');
                            c.eq_ignore_ascii_case("nan") || c.eq_ignore_ascii_case("inf")
                        }) {
                            return Some(format!("exit 0 with NaN or inf in {name}"));
                        }
                    }
                }
            }
            None
        }
        Some(2) if located(&o.stderr, file) => None,
        Some(2) => Some("exit 2 without a file:line location".into()),
        Some(1) if o.stderr.contains(": modes: ") => None,
        // The last line of defence: a non-finite result refused at write time, named.
        Some(1) if o.stderr.contains("is not finite (NaN or infinite)") => None,
        Some(137) | None => Some(format!("hang (killed after {TIMEOUT_S} s)")),
        Some(c) => Some(format!("exit {c}")),
    }
}

#[test]
fn generated_inputs_end_in_success_or_a_located_error_never_a_crash_hang_or_nan() {
    let cases: usize = std::env::var("MVIS_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2000);
    let seed: u64 = std::env::var("MVIS_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let corpus = corpus();
    let root = tempfile::tempdir().unwrap();
    let counts: Mutex<BTreeMap<String, usize>> = Mutex::new(BTreeMap::new());
    let failures: Mutex<Vec<String>> = Mutex::new(Vec::new());
    let threads = std::thread::available_parallelism()
        .map_or(2, |n| n.get())
        .min(4);
    std::thread::scope(|s| {
        for t in 0..threads {
            let (corpus, counts, failures, root) = (&corpus, &counts, &failures, root.path());
            s.spawn(move || {
                let work = root.join(format!("w{t}"));
                mirror(&work);
                let count = |k: &str| *counts.lock().unwrap().entry(k.into()).or_default() += 1;
                let only: Option<usize> =
                    std::env::var("MVIS_FUZZ_ONLY").ok().and_then(|v| v.parse().ok());
                for case in (t..cases).step_by(threads) {
                    if only.is_some_and(|o| o != case) {
                        continue;
                    }
                    let mut rng = Rng(seed ^ (case as u64).wrapping_mul(0x2545_F491_4F6C_DD1D));
                    // Which file to mutate: mostly a scenario; sometimes the URDF or the CSV
                    // under a scenario that reads it.
                    let (scenario_path, rel) = rng.pick(corpus).clone();
                    let pristine = |rel: &str| {
                        std::fs::copy(repo_path(rel), work.join(rel)).unwrap();
                    };
                    pristine(&rel);
                    pristine("models/cmg_isolator.urdf");
                    pristine("models/wheel_harmonics_example.csv");
                    let which = rng.below(10);
                    let (target, ext) = match which {
                        0 => ("models/cmg_isolator.urdf".to_string(), "urdf"),
                        1 => ("models/wheel_harmonics_example.csv".to_string(), "csv"),
                        _ => (rel.clone(), "toml"),
                    };
                    let text = std::fs::read_to_string(work.join(&target)).unwrap();
                    let mutated = mutate(&mut rng, &text, ext);
                    if only.is_some() {
                        eprintln!("case {case}: {target} mutated:\n{mutated}");
                    }
                    std::fs::write(work.join(&target), mutated).unwrap();
                    let _ = &scenario_path;
                    // The file a message should name: the mutated one.
                    let named = Path::new(&target)
                        .file_name()
                        .unwrap()
                        .to_string_lossy()
                        .into_owned();
                    let record = |cmd: &str, o: &Outcome, out: Option<&Path>| {
                        count(&format!(
                            "{cmd} exit {}",
                            o.code.map_or("signal".into(), |c| c.to_string())
                        ));
                        let file = if o.stderr.contains(&named) {
                            named.as_str()
                        } else {
                            Path::new(&rel).file_name().unwrap().to_str().unwrap()
                        };
                        let half_written = (cmd == "damper"
                            && o.code == Some(1)
                            && out.is_some_and(|d| {
                                std::fs::read_dir(d).into_iter().flatten().flatten().any(|e| {
                                    e.file_name() != ".mvis.lock"
                                })
                            }))
                        .then(|| {
                            "a failed damper run left result files (the set is written whole or not at all)".to_string()
                        });
                        if let Some(why) = half_written.or_else(|| verdict(o, file, out)) {
                            failures.lock().unwrap().push(format!(
                                "case {case} ({target} mutated, {cmd} {rel}): {why}\n{}",
                                o.stderr.lines().take(4).collect::<Vec<_>>().join("\n")
                            ));
                        }
                    };
                    let check = mvis(&["check", &rel, "--json"], &work);
                    record("check", &check, None);
                    if check.code != Some(0) {
                        continue;
                    }
                    let v: serde_json::Value =
                        serde_json::from_str(&check.stdout).unwrap_or(serde_json::Value::Null);
                    let kind = v["kind"].as_str().unwrap_or("");
                    let out = work.join("out");
                    let _ = std::fs::remove_dir_all(&out);
                    let out_s = out.to_string_lossy().into_owned();
                    if kind == "damper" {
                        // Damper cases run whole; only small ones.
                        if rng.below(4) == 0 {
                            let o = mvis(&["damper", &rel, "--out", &out_s, "--quiet"], &work);
                            record("damper", &o, Some(&out));
                        }
                        continue;
                    }
                    let w = &v["expected_work"];
                    // null: no disturbance, no CMG run.
                    let steps = w["cmg_run_steps"].as_f64().unwrap_or(0.0)
                        + w["time_domain_sweep_steps"].as_f64().unwrap_or(0.0);
                    let o = mvis(&["modes", &rel, "--out", &out_s, "--quiet"], &work);
                    record("modes", &o, Some(&out));
                    if steps < SMALL_WORK_STEPS && rng.below(3) == 0 {
                        let _ = std::fs::remove_dir_all(&out);
                        let o = mvis(
                            &[
                                "run",
                                &rel,
                                "--out",
                                &out_s,
                                "--quiet",
                                "--no-mcap",
                                "--no-rerun",
                            ],
                            &work,
                        );
                        record("run", &o, Some(&out));
                    }
                    if rel.contains("disturbance") && rng.below(2) == 0 {
                        let _ = std::fs::remove_dir_all(&out);
                        let o = mvis(&["disturbance", &rel, "--out", &out_s, "--quiet"], &work);
                        record("disturbance", &o, Some(&out));
                    }
                }
            });
        }
    });
    let counts = counts.into_inner().unwrap();
    let total: usize = counts
        .iter()
        .filter(|(k, _)| k.starts_with("check"))
        .map(|(_, n)| n)
        .sum();
    eprintln!("fuzz: {total} inputs (seed {seed}); outcomes per command: {counts:#?}");
    let only = std::env::var("MVIS_FUZZ_ONLY").is_ok();
    assert_eq!(total, if only { 1 } else { cases });
    let failures = failures.into_inner().unwrap();
    assert!(
        failures.is_empty(),
        "{} of the generated inputs failed:\n{}",
        failures.len(),
        failures
            .iter()
            .take(30)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n\n")
    );
}
