//! A command's outputs: its staging directory and its group in the output directory's list
//! of outputs (`outputs.json`, see `xrudder::output`).

use std::path::{Path, PathBuf};

use anyhow::Result;
use xrudder::output::{Producer, Staging};

/// Begin a command's outputs in `out` (created if needed; a malformed `outputs.json`
/// there is refused before any work).
pub fn begin(out: &Path) -> Result<Staging> {
    Ok(Staging::begin(out)?)
}

/// Put the staged files in place as group `group` (recording the command line's
/// arguments), and tell on stderr which stale files of the group's earlier run were removed.
/// Returns the files written (not counting `outputs.json`).
pub fn commit(st: Staging, group: &str) -> Result<Vec<PathBuf>> {
    let args = std::env::args_os()
        .skip(1)
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    let done = st.commit(&Producer::new(group, args))?;
    for f in &done.removed {
        eprintln!(
            "removed {} (written by an earlier `{group}` here, not by this one)",
            f.display()
        );
    }
    Ok(done.files)
}
