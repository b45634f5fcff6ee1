//! The workspace's layering, from the manifests: physics (damper, cmg, hexapod) → model →
//! solvers (sim, analysis) → output (record, rerun, report) → studies and pipelines (study,
//! pipeline) → front end (mvis). No crate
//! depends on a crate of a layer to its right; the physics crates use no simulation engine,
//! file format or plotting crate; the recorders do not pull in the rigid-body engine. See
//! ARCHITECTURE.md.

#![allow(clippy::unwrap_used, missing_docs)]

use std::collections::{BTreeMap, BTreeSet};

use mvis_test_support::repo_path;

/// Each workspace crate's layer (0 = physics … 5 = front end).
const LAYERS: [(&str, u8); 12] = [
    ("mvis-damper", 0),
    ("mvis-cmg", 0),
    ("mvis-hexapod", 0),
    ("mvis-model", 1),
    ("mvis-sim", 2),
    ("mvis-analysis", 2),
    ("mvis-record", 3),
    ("mvis-rerun", 3),
    ("mvis-report", 3),
    ("mvis-study", 4),
    ("mvis-pipeline", 4),
    ("mvis", 5),
];

/// Outside crates the physics layer must not use.
const NOT_IN_PHYSICS: [&str; 7] = [
    "rapier3d-f64",
    "toml",
    "mcap",
    "foxglove",
    "rerun",
    "plotters",
    "urdf-rs",
];

/// The `[dependencies]` names of every workspace crate's manifest.
fn dependencies() -> BTreeMap<String, BTreeSet<String>> {
    let mut out = BTreeMap::new();
    let mut manifests = vec![repo_path("Cargo.toml")];
    for e in std::fs::read_dir(repo_path("crates")).unwrap().flatten() {
        let m = e.path().join("Cargo.toml");
        if m.exists() {
            manifests.push(m);
        }
    }
    for m in manifests {
        let t: toml::Table = std::fs::read_to_string(&m).unwrap().parse().unwrap();
        let name = t["package"]["name"].as_str().unwrap().to_string();
        let deps = t
            .get("dependencies")
            .and_then(|d| d.as_table())
            .map(|d| d.keys().cloned().collect())
            .unwrap_or_default();
        out.insert(name, deps);
    }
    out
}

fn layer(name: &str) -> Option<u8> {
    LAYERS.iter().find(|(n, _)| *n == name).map(|(_, l)| *l)
}

#[test]
fn every_workspace_crate_has_a_layer() {
    let deps = dependencies();
    for name in deps.keys() {
        assert!(layer(name).is_some(), "{name} has no layer in LAYERS");
    }
    assert_eq!(deps.len(), LAYERS.len(), "{:?}", deps.keys());
}

#[test]
fn no_crate_depends_on_a_crate_to_its_right() {
    for (name, deps) in dependencies() {
        let own = layer(&name).unwrap();
        for d in &deps {
            if let Some(l) = layer(d) {
                assert!(l <= own, "{name} (layer {own}) depends on {d} (layer {l})");
            }
        }
    }
}

#[test]
fn physics_crates_use_no_engine_format_or_plotting_crate() {
    for (name, deps) in dependencies() {
        if layer(&name) == Some(0) {
            for d in NOT_IN_PHYSICS {
                assert!(!deps.contains(d), "{name} depends on {d}");
            }
        }
    }
}

/// The recorders sit below the solvers' data types: neither `mvis-record` nor `mvis-rerun`
/// reaches the rigid-body engine through any workspace crate.
#[test]
fn the_recorders_do_not_pull_in_rapier() {
    let deps = dependencies();
    for root in ["mvis-record", "mvis-rerun"] {
        let mut seen = BTreeSet::new();
        let mut todo = vec![root.to_string()];
        while let Some(c) = todo.pop() {
            if !seen.insert(c.clone()) {
                continue;
            }
            if let Some(ds) = deps.get(&c) {
                todo.extend(ds.iter().cloned());
            }
        }
        assert!(
            !seen.contains("rapier3d-f64") && !seen.contains("mvis-sim"),
            "{root} reaches {seen:?}"
        );
    }
}

/// `cargo tree` with every edge kind's features, one `package|features` line per package.
fn features(args: &[&str]) -> BTreeMap<String, BTreeSet<String>> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let o = std::process::Command::new(cargo)
        .current_dir(repo_path(""))
        .args(["tree", "--offline", "--prefix", "none", "-f", "{p}|{f}"])
        .args(args)
        .output()
        .expect("cargo tree runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut out: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for line in String::from_utf8_lossy(&o.stdout).lines() {
        let line = line.replace(" (*)", "");
        if let Some((p, f)) = line.split_once('|') {
            out.entry(p.trim().to_string())
                .or_default()
                .insert(f.to_string());
        }
    }
    out
}

/// Pins the README's claim: after `cargo run --release -- run`, `cargo test --release
/// --workspace` reuses its build. Measured false before: the tests' dev-dependencies turned
/// on more features of serde and rustix, and 81 crates (rerun's among them) recompiled.
/// Every package of the binary's graph has the same features in the test graph.
#[test]
fn the_run_and_the_test_builds_resolve_the_same_features() {
    let run = features(&["-p", "mvis", "-e", "normal,build"]);
    let test = features(&["--workspace", "-e", "normal,build,dev"]);
    assert!(run.len() > 100, "{}", run.len());
    let differ: Vec<_> = run
        .iter()
        .filter(|(p, f)| test.get(*p).is_some_and(|t| t != *f))
        .map(|(p, f)| format!("{p}: run {f:?}, test {:?}", test[p]))
        .collect();
    assert!(differ.is_empty(), "{differ:#?}");
}

/// The `.rs` files under `dir`, recursively.
fn rust_files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Pins a CI failure: the build cache is shared between clones (`.ci/run`), and cargo reuses
/// a test binary built in another clone of the same sources, with that clone's manifest
/// folder compiled in (the `env!` of `CARGO_MANIFEST_DIR`). Once that clone was deleted, seven tests of
/// mvis-analysis, mvis-model and mvis-study could not find their scenarios. Tests and benches
/// take the folder that cargo gives them when they run; the compile-time one is only a
/// fallback for a binary started by hand.
#[test]
fn tests_find_the_repository_at_run_time() {
    let mut files = Vec::new();
    rust_files(&repo_path("crates"), &mut files);
    rust_files(&repo_path("tests"), &mut files);
    let compile_time = concat!("env!(\"", "CARGO_MANIFEST_DIR", "\")");
    let run_time = concat!("var_os(\"", "CARGO_MANIFEST_DIR", "\")");
    let mut bad = Vec::new();
    for f in files {
        // The binary's own lookup of the repository's examples, guarded by `exists()`.
        if f.ends_with("crates/mvis/src/main.rs") {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap();
        for (at, _) in text.match_indices(compile_time) {
            let before = &text[at.saturating_sub(120)..at];
            if !before.contains(run_time) {
                let line = text[..at].lines().count();
                bad.push(format!("{}:{line}", f.display()));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "compile-time CARGO_MANIFEST_DIR in: {bad:?}"
    );
}
