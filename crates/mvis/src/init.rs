//! `mvis init`: writes a starter scenario.

use std::path::Path;

use anyhow::Context;

use crate::{Cli, Failure};

/// The commented starter scenario that `mvis init` writes.
pub const STARTER: &str = include_str!("starter.toml");

pub fn init(cli: &Cli, dir: Option<&Path>, force: bool) -> Result<(), Failure> {
    let dir = dir.unwrap_or(Path::new("."));
    // Named as init's own (the output folder's message names --out, which init has not).
    // The folder, or the first of its parents that exists (`afile/sub` under a file).
    if let Some((blocker, _)) = dir
        .ancestors()
        .filter(|a| !a.as_os_str().is_empty())
        .find_map(|a| std::fs::metadata(a).ok().map(|m| (a, m)))
        .filter(|(_, m)| !m.is_dir())
    {
        return Err(Failure::bad_input(anyhow::anyhow!(
            "{}: is not a folder: give mvis init a folder to write scenario.toml into",
            blocker.display()
        )));
    }
    let _out_lock = crate::create_out_dir(dir)?;
    let path = dir.join("scenario.toml");
    // A folder (or anything not a file) at the name is bad input, not a failed write.
    if std::fs::symlink_metadata(&path).is_ok_and(|m| !m.is_file()) {
        return Err(Failure::bad_input(anyhow::anyhow!(
            "{}: is not a regular file, so mvis init cannot write the starter there (--force replaces a file only)",
            path.display()
        )));
    }
    if path.exists() && !force {
        return Err(Failure::bad_input(anyhow::anyhow!(
            "{} exists; use --force to overwrite it",
            path.display()
        )));
    }
    mvis_report::write_atomic(&path, STARTER.as_bytes()).context("writing the starter scenario")?;
    if !cli.quiet {
        outln!(
            "wrote {}\nnext: mvis check {0}   then   mvis run {0} --out {1}",
            path.display(),
            path.parent()
                .unwrap_or(Path::new("."))
                .join("out")
                .display()
        );
    }
    Ok(())
}
