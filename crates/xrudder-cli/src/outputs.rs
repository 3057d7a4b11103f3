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
    let out = st.out().to_path_buf();
    let done = st.commit(&Producer::new(group, args))?;
    if !done.removed.is_empty() {
        let names: Vec<String> = done
            .removed
            .iter()
            .map(|f| f.strip_prefix(&out).unwrap_or(f).display().to_string())
            .collect();
        eprintln!(
            "removed {} file(s) that an earlier `{group}` wrote to {} and this one did not: {}",
            names.len(),
            out.display(),
            names.join(", ")
        );
    }
    Ok(done.files)
}
