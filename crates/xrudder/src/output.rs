//! The one atomic writer: every file xrudder writes (CSV logs, metrics, figures, reports,
//! tables) goes to `<path>.tmp` first and is renamed onto `path` only when complete, so a
//! failure never leaves a half-written file or a `.tmp` behind, and a previous file survives.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// A file written through a temporary file next to it (`<path>.tmp`), renamed onto `path`
/// by [`AtomicFile::commit`]. Dropped without a commit (a failed run or write), the
/// temporary file is removed and `path` is left as it was.
#[derive(Debug)]
pub struct AtomicFile {
    path: PathBuf,
    tmp: PathBuf,
    file: Option<std::io::BufWriter<std::fs::File>>,
}

impl AtomicFile {
    /// Create the temporary file for `path`.
    pub fn create(path: &Path) -> Result<Self> {
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let tmp = PathBuf::from(tmp);
        let file = std::fs::File::create(&tmp).map_err(|error| Error::Output {
            file: path.to_path_buf(),
            error,
        })?;
        Ok(AtomicFile {
            path: path.to_path_buf(),
            tmp,
            file: Some(std::io::BufWriter::new(file)),
        })
    }

    /// The final path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn err(&self, error: std::io::Error) -> Error {
        Error::Output {
            file: self.path.clone(),
            error,
        }
    }

    /// Append `bytes`.
    pub fn write_all(&mut self, bytes: &[u8]) -> Result<()> {
        let r = match &mut self.file {
            Some(f) => f.write_all(bytes),
            None => Err(std::io::Error::other("already committed")),
        };
        r.map_err(|e| self.err(e))
    }

    /// Flush, sync to disk, close and rename onto the final path. Returns the path. On any
    /// failure the temporary file is removed and the final path is left as it was.
    pub fn commit(&mut self) -> Result<PathBuf> {
        let Some(f) = self.file.take() else {
            return Err(self.err(std::io::Error::other("already committed")));
        };
        let done = f
            .into_inner()
            .map_err(|e| e.into_error())
            .and_then(|f| f.sync_all())
            .and_then(|()| std::fs::rename(&self.tmp, &self.path));
        if let Err(e) = done {
            let _ = std::fs::remove_file(&self.tmp);
            return Err(self.err(e));
        }
        Ok(self.path.clone())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.file.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Write `bytes` to `path` through a temporary file next to it, so a failed write leaves
/// any previous file intact. Returns the path.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<PathBuf> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)?;
    f.commit()
}
