//! The API documentation builds without a single rustdoc warning (broken intra-doc links,
//! bad HTML, unclosed code blocks), for every crate of the workspace.
//!
//! It runs `cargo doc --no-deps` with `-D warnings` in its own target folder (under the
//! test's temporary folder of the build cache, so the dependencies are checked once per
//! machine and reused), offline and with the lock file as committed.

#![allow(clippy::unwrap_used, missing_docs)]

use std::process::Command;

use mvis_test_support::repo_path;

#[test]
fn cargo_doc_builds_without_warnings() {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let target = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("doc-target");
    let out = Command::new(cargo)
        .current_dir(repo_path("."))
        .args([
            "doc",
            "--workspace",
            "--no-deps",
            "--release",
            "--locked",
            "--offline",
        ])
        .env("CARGO_TARGET_DIR", &target)
        .env("RUSTDOCFLAGS", "-D warnings")
        .env_remove("RUSTFLAGS")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "cargo doc -D warnings failed:\n{}",
        stderr
            .lines()
            .filter(|l| !l.trim_start().starts_with("Checking")
                && !l.trim_start().starts_with("Compiling"))
            .collect::<Vec<_>>()
            .join("\n")
    );
}
