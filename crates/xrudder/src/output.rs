//! The one writer of every file xrudder writes (CSV logs, metrics, figures, reports,
//! tables), in two forms:
//!
//! - [`Staging`], for a command's outputs: every file goes into a hidden staging directory
//!   inside the output directory (`.xrudder-staging-<pid>-<n>`), and [`Staging::commit`]
//!   renames them all into place (the same file system, so each rename is atomic) together
//!   with the directory's list of outputs, [`MANIFEST`] (`outputs.json`), and removes the
//!   files the list says are stale. A command that fails, or is dropped without a commit,
//!   removes its staging directory and leaves the earlier outputs exactly as they were; a
//!   commit that fails half-way puts back what it had moved.
//! - [`AtomicFile`] / [`write_file`], for a single file: `<path>.tmp`, synced, renamed onto
//!   `path`.
//!
//! Every staging directory and temporary file is registered while it exists, and every
//! file-system change of the commit happens under one lock; [`discard_pending`] (for a
//! signal handler: Ctrl-C) takes that lock, removes what is registered and keeps the lock,
//! so nothing is created or renamed after it and the process can end with nothing left
//! behind and the earlier outputs intact.
//!
//! The list of outputs is grouped by producer: each group (a command, with its controller
//! for `simulate`) names the files it wrote last; a file belongs to the last group that
//! wrote it. A command replaces its own group: the files of its earlier list that it did not
//! write again (and that no other group owns) are removed. A file the list does not name (a
//! user's own) is never touched; a list that cannot be read is refused, never guessed at.

use std::collections::{BTreeMap, BTreeSet};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard, PoisonError};

use crate::error::{Error, Result};

/// The name of the list of outputs in each output directory.
pub const MANIFEST: &str = "outputs.json";

/// The `format` tag of [`MANIFEST`].
pub const MANIFEST_FORMAT: &str = "xrudder-outputs-1";

/// The name prefix of staging directories (hidden, inside the output directory).
pub const STAGING_PREFIX: &str = ".xrudder-staging-";

/// The largest list of outputs read (a larger one is refused as malformed).
const MANIFEST_MAX_BYTES: u64 = 16 << 20;

// -----------------------------------------------------------------------------------------
// What exists only while a command runs: registered, removed by `discard_pending`.
// -----------------------------------------------------------------------------------------

struct Pending {
    /// Staging directories.
    dirs: Vec<PathBuf>,
    /// Temporary files.
    files: Vec<PathBuf>,
    /// Output directories a staging created (outermost first): removed if left empty.
    made: Vec<PathBuf>,
}

static PENDING: Mutex<Pending> = Mutex::new(Pending {
    dirs: Vec::new(),
    files: Vec::new(),
    made: Vec::new(),
});

fn pending() -> MutexGuard<'static, Pending> {
    PENDING.lock().unwrap_or_else(PoisonError::into_inner)
}

fn forget(list: &mut Vec<PathBuf>, p: &Path) {
    if let Some(i) = list.iter().position(|q| q == p) {
        list.remove(i);
    }
}

/// Proof that the pending outputs were removed; holding it holds the writers' lock, so no
/// file is created, renamed or committed until it is dropped (a signal handler keeps it
/// until the process ends).
#[must_use = "dropping it lets the writers go on"]
pub struct Discarded {
    _guard: MutexGuard<'static, Pending>,
}

impl std::fmt::Debug for Discarded {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Discarded")
    }
}

/// Remove every registered staging directory and temporary file (what a command would leave
/// if it ended now) and return the writers' lock. Meant for a signal handler's thread: it
/// waits for a commit in progress to finish (so the outputs are all old or all new), then
/// removes what is pending, and the caller ends the process while holding the result.
pub fn discard_pending() -> Discarded {
    let mut g = pending();
    discard(&mut g);
    Discarded { _guard: g }
}

fn discard(p: &mut Pending) {
    for d in std::mem::take(&mut p.dirs) {
        let _ = std::fs::remove_dir_all(d);
    }
    for f in std::mem::take(&mut p.files) {
        let _ = std::fs::remove_file(f);
    }
    remove_empty(&std::mem::take(&mut p.made));
}

// -----------------------------------------------------------------------------------------
// A single file: <path>.tmp, renamed.
// -----------------------------------------------------------------------------------------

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
        let file = {
            let mut g = pending();
            let f = std::fs::File::create(&tmp).map_err(|error| Error::Output {
                file: path.to_path_buf(),
                error,
            })?;
            g.files.push(tmp.clone());
            f
        };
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
        let synced = f
            .into_inner()
            .map_err(|e| e.into_error())
            .and_then(|f| f.sync_all());
        let mut g = pending();
        let done = synced.and_then(|()| std::fs::rename(&self.tmp, &self.path));
        if done.is_err() {
            let _ = std::fs::remove_file(&self.tmp);
        }
        forget(&mut g.files, &self.tmp);
        drop(g);
        done.map_err(|e| self.err(e))?;
        Ok(self.path.clone())
    }
}

/// Appends to the temporary file (for writers that take a [`std::io::Write`]).
impl std::io::Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match &mut self.file {
            Some(f) => f.write(buf),
            None => Err(std::io::Error::other("already committed")),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match &mut self.file {
            Some(f) => f.flush(),
            None => Err(std::io::Error::other("already committed")),
        }
    }
}

/// Moves within the temporary file (for writers that go back to fill in a length, as an
/// MCAP writer does for its chunks).
impl std::io::Seek for AtomicFile {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        match &mut self.file {
            Some(f) => f.seek(pos),
            None => Err(std::io::Error::other("already committed")),
        }
    }
}

impl AtomicFile {
    /// Flush and sync the temporary file, keeping it open and unrenamed (a commit of a
    /// [`Staging`] renames it with the command's other files, under the writers' lock).
    fn sync(&mut self) -> Result<()> {
        let Some(f) = self.file.take() else {
            return Err(self.err(std::io::Error::other("already committed")));
        };
        let f = f.into_inner().map_err(|e| self.err(e.into_error()))?;
        f.sync_all().map_err(|e| self.err(e))?;
        self.file = Some(std::io::BufWriter::new(f));
        Ok(())
    }

    /// Record that the temporary file was renamed onto the final path by a commit that
    /// holds the writers' lock `g`.
    fn renamed(&mut self, g: &mut Pending) {
        self.file = None;
        forget(&mut g.files, &self.tmp);
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.file.take().is_some() {
            let mut g = pending();
            let _ = std::fs::remove_file(&self.tmp);
            forget(&mut g.files, &self.tmp);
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

/// A temporary file elsewhere (e.g. under [`std::env::temp_dir`]) that a writer needs for a
/// moment: registered, so that [`discard_pending`] removes it, and removed when dropped.
#[derive(Debug)]
pub struct TempPath {
    path: PathBuf,
}

impl TempPath {
    /// Register `path` (not created here; create it with [`TempPath::create_with`] so the
    /// creation happens under the writers' lock).
    pub fn new(path: PathBuf) -> Self {
        pending().files.push(path.clone());
        TempPath { path }
    }

    /// Run `create` (which creates the file at [`TempPath::path`]) under the writers' lock.
    pub fn create_with<T>(&self, create: impl FnOnce(&Path) -> T) -> T {
        let _g = pending();
        create(&self.path)
    }

    /// The path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for TempPath {
    fn drop(&mut self) {
        let mut g = pending();
        let _ = std::fs::remove_file(&self.path);
        forget(&mut g.files, &self.path);
    }
}

// -----------------------------------------------------------------------------------------
// The list of outputs.
// -----------------------------------------------------------------------------------------

/// Who writes a command's outputs: its group in [`MANIFEST`] and what is recorded of it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Producer {
    /// The group: the files it wrote last are replaced by its next commit (`compare`,
    /// `simulate lqr`, `montecarlo`, ...).
    pub group: String,
    /// The command line's arguments (after the program name), recorded as given.
    pub args: Vec<String>,
}

impl Producer {
    /// A producer of group `group` with arguments `args`.
    pub fn new(group: impl Into<String>, args: Vec<String>) -> Self {
        Producer {
            group: group.into(),
            args,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ManifestFile {
    format: String,
    groups: Vec<GroupEntry>,
}

#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct GroupEntry {
    group: String,
    args: Vec<String>,
    files: Vec<String>,
}

/// The groups of a list, by name, each with its arguments and files.
type Groups = BTreeMap<String, (Vec<String>, BTreeSet<String>)>;

fn manifest_error(file: &Path, reason: impl Into<String>) -> Error {
    Error::Outputs {
        file: file.to_path_buf(),
        reason: reason.into(),
    }
}

/// Check a relative output path: `/`-separated, no empty, `.` or `..` component, not the
/// list itself, not in a staging directory.
fn check_rel(rel: &str) -> std::result::Result<(), String> {
    let bad = |why: &str| Err(format!("output path {rel:?} {why}"));
    if rel.is_empty() {
        return bad("is empty");
    }
    if rel.contains('\\') || rel.contains('\0') {
        return bad("contains a backslash or NUL");
    }
    for c in rel.split('/') {
        if c.is_empty() || c == "." || c == ".." {
            return bad("is not a plain relative path");
        }
    }
    if rel == MANIFEST {
        return bad("is the list of outputs itself");
    }
    if rel.starts_with(STAGING_PREFIX) {
        return bad("is in a staging directory");
    }
    Ok(())
}

fn rel_path(base: &Path, rel: &str) -> PathBuf {
    rel.split('/').fold(base.to_path_buf(), |p, c| p.join(c))
}

/// Read the list of outputs of `dir` (empty if there is none). A list that is not a regular
/// file, cannot be read or is malformed is an error naming it: nothing is removed on a
/// guess.
fn read_manifest(dir: &Path) -> Result<Groups> {
    let file = dir.join(MANIFEST);
    let meta = match std::fs::symlink_metadata(&file) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Groups::new()),
        Err(e) => return Err(manifest_error(&file, format!("cannot read it: {e}"))),
    };
    let refuse = |why: String| {
        manifest_error(
            &file,
            format!(
                "{why}; it lists the files xrudder wrote here and which a new run may \
                 replace, so nothing is written or removed: repair or delete it"
            ),
        )
    };
    if !meta.is_file() {
        return Err(refuse("not a regular file".into()));
    }
    if meta.len() > MANIFEST_MAX_BYTES {
        return Err(refuse(format!("larger than {MANIFEST_MAX_BYTES} bytes")));
    }
    let text = std::fs::read_to_string(&file)
        .map_err(|e| manifest_error(&file, format!("cannot read it: {e}")))?;
    let m: ManifestFile =
        serde_json::from_str(&text).map_err(|e| refuse(format!("not a list of outputs ({e})")))?;
    if m.format != MANIFEST_FORMAT {
        return Err(refuse(format!(
            "format {:?} is not {MANIFEST_FORMAT:?}",
            m.format
        )));
    }
    let mut groups = Groups::new();
    for g in m.groups {
        for f in &g.files {
            check_rel(f).map_err(|e| refuse(format!("group {:?}: {e}", g.group)))?;
        }
        let files: BTreeSet<String> = g.files.into_iter().collect();
        if groups.insert(g.group.clone(), (g.args, files)).is_some() {
            return Err(refuse(format!("group {:?} is listed twice", g.group)));
        }
    }
    Ok(groups)
}

fn manifest_text(groups: &Groups) -> String {
    let m = ManifestFile {
        format: MANIFEST_FORMAT.to_string(),
        groups: groups
            .iter()
            .map(|(group, (args, files))| GroupEntry {
                group: group.clone(),
                args: args.clone(),
                files: files.iter().cloned().collect(),
            })
            .collect(),
    };
    let mut s = serde_json::to_string_pretty(&m).unwrap_or_default();
    s.push('\n');
    s
}

/// The list after `producer` wrote `written`, and the files that became stale: those of the
/// producer's earlier list that it did not write again and no other group owns.
fn updated(
    mut groups: Groups,
    producer: &Producer,
    written: &BTreeSet<String>,
) -> (Groups, Vec<String>) {
    let earlier = groups
        .remove(&producer.group)
        .map(|(_, files)| files)
        .unwrap_or_default();
    for (_, files) in groups.values_mut() {
        files.retain(|f| !written.contains(f));
    }
    groups.retain(|_, (_, files)| !files.is_empty());
    let owned: BTreeSet<&String> = groups.values().flat_map(|(_, f)| f.iter()).collect();
    let stale = earlier
        .into_iter()
        .filter(|f| !written.contains(f) && !owned.contains(f))
        .collect();
    if !written.is_empty() {
        groups.insert(
            producer.group.clone(),
            (producer.args.clone(), written.clone()),
        );
    }
    (groups, stale)
}

// -----------------------------------------------------------------------------------------
// A command's staging directory.
// -----------------------------------------------------------------------------------------

/// Create `dir` and its missing ancestors; returns those it created, outermost first.
fn create_dirs(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut missing = Vec::new();
    let mut p = dir;
    while !p.as_os_str().is_empty() && std::fs::symlink_metadata(p).is_err() {
        missing.push(p.to_path_buf());
        match p.parent() {
            Some(q) => p = q,
            None => break,
        }
    }
    missing.reverse();
    let mut made = Vec::new();
    for d in missing {
        match std::fs::create_dir(&d) {
            Ok(()) => made.push(d),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && d.is_dir() => {}
            Err(e) => {
                remove_empty(&made);
                return Err(e);
            }
        }
    }
    if !dir.is_dir() {
        remove_empty(&made);
        return Err(std::io::Error::new(
            std::io::ErrorKind::NotADirectory,
            "not a directory",
        ));
    }
    Ok(made)
}

/// Remove the directories of `made` (outermost first) that are empty, innermost first.
fn remove_empty(made: &[PathBuf]) {
    for d in made.iter().rev() {
        let _ = std::fs::remove_dir(d);
    }
}

/// What [`Staging::commit`] did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Committed {
    /// The files written, at their final paths, in the order they were staged (the list of
    /// outputs is not among them).
    pub files: Vec<PathBuf>,
    /// The stale files of the producer's earlier list that were removed.
    pub removed: Vec<PathBuf>,
    /// The list of outputs written.
    pub manifest: PathBuf,
}

/// A command's outputs, written into a hidden staging directory inside the output directory
/// and put in place all together by [`Staging::commit`]. Dropped without a commit, the
/// staging directory is removed (and so is an output directory it created and left empty).
///
/// Inside the staging directory, `new/` holds the staged files (and the new list of
/// outputs) and `old/` the files a commit replaced or removed, until it ends.
#[derive(Debug)]
pub struct Staging {
    out: PathBuf,
    dir: PathBuf,
    new: PathBuf,
    created: Vec<PathBuf>,
    order: Vec<String>,
    staged: BTreeSet<String>,
    externals: Vec<AtomicFile>,
    open: bool,
}

impl Staging {
    /// Create the output directory `out` if needed, check its list of outputs (a malformed
    /// one is an error: nothing is written) and create the staging directory in it.
    pub fn begin(out: &Path) -> Result<Self> {
        static N: AtomicU64 = AtomicU64::new(0);
        let mut g = pending();
        let created = create_dirs(out).map_err(|e| Error::Output {
            file: out.to_path_buf(),
            error: std::io::Error::new(
                e.kind(),
                format!("cannot create the output directory: {e}"),
            ),
        })?;
        if let Err(e) = read_manifest(out) {
            remove_empty(&created);
            return Err(e);
        }
        let n = N.fetch_add(1, Ordering::Relaxed);
        let dir = out.join(format!("{STAGING_PREFIX}{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let new = dir.join("new");
        if let Err(error) = std::fs::create_dir(&dir).and_then(|()| std::fs::create_dir(&new)) {
            let _ = std::fs::remove_dir_all(&dir);
            remove_empty(&created);
            return Err(Error::Output { file: dir, error });
        }
        g.dirs.push(dir.clone());
        g.made.extend(created.iter().cloned());
        Ok(Staging {
            out: out.to_path_buf(),
            dir,
            new,
            created,
            order: Vec::new(),
            staged: BTreeSet::new(),
            externals: Vec::new(),
            open: true,
        })
    }

    /// The output directory.
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// The staging directory (inside the output directory).
    pub fn staging_dir(&self) -> &Path {
        &self.dir
    }

    /// The final path of the relative output path `rel` (`/`-separated).
    pub fn final_path(&self, rel: &str) -> PathBuf {
        rel_path(&self.out, rel)
    }

    /// Stage the output `rel` (a `/`-separated path relative to the output directory) and
    /// return the path to write it to, inside the staging directory (its parent directories
    /// are created). Write it there by any means that creates files through this module
    /// ([`AtomicFile`], [`write_file`], a [`crate::sim::log::CsvSink`]) or with
    /// [`Staging::write`].
    pub fn path(&mut self, rel: &str) -> Result<PathBuf> {
        let target = self.final_path(rel);
        check_rel(rel).map_err(|reason| Error::Outputs {
            file: target.clone(),
            reason,
        })?;
        let p = rel_path(&self.new, rel);
        if let Some(parent) = p.parent() {
            let _g = pending();
            std::fs::create_dir_all(parent).map_err(|error| Error::Output {
                file: target.clone(),
                error,
            })?;
        }
        if self.staged.insert(rel.to_string()) {
            self.order.push(rel.to_string());
        }
        Ok(p)
    }

    /// Write the output `rel` (see [`Staging::path`]) with `bytes`, synced. Returns its
    /// final path.
    pub fn write(&mut self, rel: &str, bytes: &[u8]) -> Result<PathBuf> {
        let p = self.path(rel)?;
        let target = self.final_path(rel);
        let err = |error| Error::Output {
            file: target.clone(),
            error,
        };
        let mut f = {
            let _g = pending();
            std::fs::File::create(&p).map_err(&err)?
        };
        f.write_all(bytes)
            .and_then(|()| f.sync_all())
            .map_err(&err)?;
        Ok(target)
    }

    /// Stage the output `rel` (see [`Staging::path`]) as a copy of the file `src`, synced
    /// (for outputs too large to hold in memory). Returns its final path.
    pub fn copy(&mut self, rel: &str, src: &Path) -> Result<PathBuf> {
        let p = self.path(rel)?;
        let target = self.final_path(rel);
        let err = |error| Error::Output {
            file: target.clone(),
            error,
        };
        {
            let _g = pending();
            std::fs::copy(src, &p).map_err(&err)?;
        }
        std::fs::File::open(&p)
            .and_then(|f| f.sync_all())
            .map_err(&err)?;
        Ok(target)
    }

    /// Stage a file outside the output directory (e.g. `reproduce --doc`): written now to
    /// `<path>.tmp`, renamed onto `path` after the output directory's files are in place.
    /// It is not in the list of outputs. Returns `path`.
    pub fn write_external(&mut self, path: &Path, bytes: &[u8]) -> Result<PathBuf> {
        let mut f = AtomicFile::create(path)?;
        f.write_all(bytes)?;
        self.externals.push(f);
        Ok(path.to_path_buf())
    }

    /// Put every staged file in place, write the list of outputs with `producer`'s group
    /// replaced, and remove the group's stale files. All of it or, on a failure, none of it
    /// (what was moved is put back; the error names the file). The staging directory is
    /// removed either way.
    pub fn commit(mut self, producer: &Producer) -> Result<Committed> {
        // The external files (`reproduce --doc`) are synced first and renamed with the
        // others, under the same lock and in the same transaction.
        for f in &mut self.externals {
            f.sync()?;
        }
        let mut g = pending();
        let result = self.commit_locked(producer);
        if result.is_ok() {
            for f in &mut self.externals {
                f.renamed(&mut g);
            }
        }
        // Outcome known: the staging directory goes (with the replaced files kept in it),
        // and the output directory stays if the files are in it.
        self.close(g, result.is_ok());
        result
    }

    fn commit_locked(&mut self, producer: &Producer) -> Result<Committed> {
        let groups = read_manifest(&self.out)?;
        let written: BTreeSet<String> = self.staged.clone();
        let (groups, stale) = updated(groups, producer, &written);
        let manifest_path = self.out.join(MANIFEST);
        let mut f =
            std::fs::File::create(self.new.join(MANIFEST)).map_err(|error| Error::Output {
                file: manifest_path.clone(),
                error,
            })?;
        f.write_all(manifest_text(&groups).as_bytes())
            .and_then(|()| f.sync_all())
            .map_err(|error| Error::Output {
                file: manifest_path.clone(),
                error,
            })?;
        drop(f);

        // Before anything moves: a directory where a file goes is refused (renaming it away
        // would succeed and lose it).
        let mut place: Vec<String> = self.order.clone();
        place.push(MANIFEST.to_string());
        for rel in &place {
            let target = self.final_path(rel);
            if std::fs::symlink_metadata(&target).is_ok_and(|m| m.is_dir()) {
                return Err(Error::Output {
                    file: target,
                    error: std::io::Error::new(
                        std::io::ErrorKind::IsADirectory,
                        "a directory is in the way of this output; nothing was changed",
                    ),
                });
            }
            if !rel_path(&self.new, rel).is_file() {
                return Err(Error::Output {
                    file: target,
                    error: std::io::Error::new(
                        std::io::ErrorKind::NotFound,
                        "staged but never written",
                    ),
                });
            }
        }

        let mut tx = Transaction::new(&self.out, &self.new, self.dir.join("old"));
        let done = (|| -> std::result::Result<(), (PathBuf, std::io::Error)> {
            for rel in &place {
                tx.place(rel)?;
            }
            for rel in &stale {
                tx.remove(rel)?;
            }
            for f in &self.externals {
                tx.place_beside(&f.tmp, &f.path)?;
            }
            Ok(())
        })();
        if let Err((file, error)) = done {
            tx.undo();
            return Err(Error::Output { file, error });
        }
        for backup in std::mem::take(&mut tx.beside) {
            let _ = std::fs::remove_file(backup);
        }
        let removed = tx.removed.clone();
        // Directories left empty by the removal of stale files (never the output directory).
        for rel in &stale {
            let mut p = self.final_path(rel);
            while p.pop() && p != self.out && p.starts_with(&self.out) {
                if std::fs::remove_dir(&p).is_err() {
                    break;
                }
            }
        }
        Ok(Committed {
            files: self.order.iter().map(|r| self.final_path(r)).collect(),
            removed,
            manifest: manifest_path,
        })
    }

    fn close(&mut self, mut g: MutexGuard<'static, Pending>, committed: bool) {
        if self.open {
            self.open = false;
            let _ = std::fs::remove_dir_all(&self.dir);
            forget(&mut g.dirs, &self.dir);
            for d in &self.created {
                forget(&mut g.made, d);
            }
            if !committed {
                remove_empty(&self.created);
            }
        }
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if self.open {
            let g = pending();
            self.close(g, false);
        }
    }
}

/// The renames of a commit, undone in reverse on a failure.
struct Transaction<'a> {
    out: &'a Path,
    staged: &'a Path,
    old: PathBuf,
    log: Vec<Step>,
    made: Vec<PathBuf>,
    removed: Vec<PathBuf>,
    /// Backups of replaced files outside the output directory, next to them (removed once
    /// the transaction is complete).
    beside: Vec<PathBuf>,
}

enum Step {
    /// An existing file moved aside: (final path, backup path).
    Aside(PathBuf, PathBuf),
    /// A staged file put in place: (final path, staged path).
    Placed(PathBuf, PathBuf),
}

impl<'a> Transaction<'a> {
    fn new(out: &'a Path, staged: &'a Path, old: PathBuf) -> Self {
        Transaction {
            out,
            staged,
            old,
            log: Vec::new(),
            made: Vec::new(),
            removed: Vec::new(),
            beside: Vec::new(),
        }
    }

    /// Rename `src` onto `target`, a file outside the output directory (possibly on another
    /// file system than the staging directory): an existing `target` is first moved aside
    /// next to itself, so the rename back on an undo stays on its file system.
    fn place_beside(
        &mut self,
        src: &Path,
        target: &Path,
    ) -> std::result::Result<(), (PathBuf, std::io::Error)> {
        let meta = std::fs::symlink_metadata(target);
        if meta.as_ref().is_ok_and(|m| m.is_dir()) {
            return Err((
                target.to_path_buf(),
                std::io::Error::new(std::io::ErrorKind::IsADirectory, "is a directory"),
            ));
        }
        if meta.is_ok() {
            let mut b = target.as_os_str().to_owned();
            b.push(format!(".xrudder-old-{}", std::process::id()));
            let backup = PathBuf::from(b);
            std::fs::rename(target, &backup).map_err(|e| (target.to_path_buf(), e))?;
            self.log
                .push(Step::Aside(target.to_path_buf(), backup.clone()));
            self.beside.push(backup);
        }
        std::fs::rename(src, target).map_err(|e| (target.to_path_buf(), e))?;
        self.log
            .push(Step::Placed(target.to_path_buf(), src.to_path_buf()));
        Ok(())
    }

    /// Move the file at `target` (if there is one) to `old/<area>/<rel>`.
    fn aside(
        &mut self,
        area: &str,
        rel: &str,
        target: &Path,
    ) -> std::result::Result<bool, (PathBuf, std::io::Error)> {
        match std::fs::symlink_metadata(target) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
            Err(e) => Err((target.to_path_buf(), e)),
            Ok(m) if m.is_dir() => Err((
                target.to_path_buf(),
                std::io::Error::new(std::io::ErrorKind::IsADirectory, "is a directory"),
            )),
            Ok(_) => {
                let backup = rel_path(&self.old.join(area), rel);
                if let Some(parent) = backup.parent() {
                    std::fs::create_dir_all(parent).map_err(|e| (target.to_path_buf(), e))?;
                }
                std::fs::rename(target, &backup).map_err(|e| (target.to_path_buf(), e))?;
                self.log.push(Step::Aside(target.to_path_buf(), backup));
                Ok(true)
            }
        }
    }

    fn place(&mut self, rel: &str) -> std::result::Result<(), (PathBuf, std::io::Error)> {
        let target = rel_path(self.out, rel);
        if let Some(parent) = target.parent() {
            let made = create_dirs(parent).map_err(|e| (target.clone(), e))?;
            self.made.extend(made);
        }
        self.aside("replaced", rel, &target)?;
        let staged = rel_path(self.staged, rel);
        std::fs::rename(&staged, &target).map_err(|e| (target.clone(), e))?;
        self.log.push(Step::Placed(target, staged));
        Ok(())
    }

    fn remove(&mut self, rel: &str) -> std::result::Result<(), (PathBuf, std::io::Error)> {
        let target = rel_path(self.out, rel);
        // A directory now stands where a listed file was: not ours to remove.
        if std::fs::symlink_metadata(&target).is_ok_and(|m| m.is_dir()) {
            return Ok(());
        }
        if self.aside("stale", rel, &target)? {
            self.removed.push(target);
        }
        Ok(())
    }

    fn undo(&mut self) {
        for step in self.log.drain(..).rev() {
            let _ = match step {
                Step::Placed(target, staged) => std::fs::rename(target, staged),
                Step::Aside(target, backup) => std::fs::rename(backup, target),
            };
        }
        remove_empty(&self.made);
        self.removed.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(tag: &str) -> PathBuf {
        static N: AtomicU64 = AtomicU64::new(0);
        let d = std::env::temp_dir().join(format!(
            "xrudder-output-{}-{}-{tag}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    fn producer(group: &str) -> Producer {
        Producer::new(group, vec![group.to_string()])
    }

    fn stage(out: &Path, files: &[(&str, &str)], group: &str) -> Result<Committed> {
        let mut st = Staging::begin(out)?;
        for (rel, text) in files {
            st.write(rel, text.as_bytes())?;
        }
        st.commit(&producer(group))
    }

    #[test]
    fn a_commit_puts_every_file_in_place_with_the_list_and_nothing_else() {
        let out = temp("commit");
        let c = stage(&out, &[("b.csv", "b"), ("sub/a.txt", "a")], "compare").unwrap();
        assert_eq!(
            c.files,
            vec![out.join("b.csv"), out.join("sub").join("a.txt")]
        );
        assert!(c.removed.is_empty());
        assert_eq!(names(&out), ["b.csv", "outputs.json", "sub"]);
        assert_eq!(std::fs::read_to_string(out.join("sub/a.txt")).unwrap(), "a");
        let m = std::fs::read_to_string(out.join(MANIFEST)).unwrap();
        assert_eq!(
            m,
            "{\n  \"format\": \"xrudder-outputs-1\",\n  \"groups\": [\n    {\n      \"group\": \"compare\",\n      \"args\": [\n        \"compare\"\n      ],\n      \"files\": [\n        \"b.csv\",\n        \"sub/a.txt\"\n      ]\n    }\n  ]\n}\n"
        );
        assert!(!pending().dirs.iter().any(|d| d.starts_with(&out)));
        std::fs::remove_dir_all(&out).unwrap();
    }

    #[test]
    fn a_group_replaces_its_own_files_only_and_never_a_users_file() {
        let out = temp("groups");
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(out.join("notes.txt"), "mine").unwrap();
        stage(
            &out,
            &[("lqr.csv", "1"), ("mrac.csv", "1"), ("report.html", "1")],
            "compare",
        )
        .unwrap();
        stage(&out, &[("l1ac.csv", "2")], "simulate l1ac").unwrap();
        // simulate lqr takes lqr.csv over from the compare.
        stage(&out, &[("lqr.csv", "3")], "simulate lqr").unwrap();
        // A second compare without mrac and without the report: both are stale and go; the
        // simulate's files stay, and lqr.csv comes back to the compare.
        let c = stage(&out, &[("lqr.csv", "4"), ("metrics.json", "4")], "compare").unwrap();
        assert_eq!(
            c.removed,
            vec![out.join("mrac.csv"), out.join("report.html")]
        );
        assert_eq!(
            names(&out),
            [
                "l1ac.csv",
                "lqr.csv",
                "metrics.json",
                "notes.txt",
                "outputs.json"
            ]
        );
        assert_eq!(
            std::fs::read_to_string(out.join("notes.txt")).unwrap(),
            "mine"
        );
        let groups = read_manifest(&out).unwrap();
        assert_eq!(
            groups.keys().collect::<Vec<_>>(),
            ["compare", "simulate l1ac"]
        );
        std::fs::remove_dir_all(&out).unwrap();
    }

    #[test]
    fn stale_files_in_subdirectories_go_with_their_empty_directories() {
        let out = temp("subdirs");
        stage(&out, &[("a/x.csv", "1"), ("b/y.csv", "1")], "reproduce").unwrap();
        std::fs::write(out.join("b/mine.txt"), "mine").unwrap();
        let c = stage(&out, &[("c/z.csv", "2")], "reproduce").unwrap();
        assert_eq!(c.removed.len(), 2);
        assert_eq!(names(&out), ["b", "c", "outputs.json"]);
        assert_eq!(names(&out.join("b")), ["mine.txt"]);
        std::fs::remove_dir_all(&out).unwrap();
    }

    #[test]
    fn a_failed_commit_leaves_the_earlier_outputs_exactly_as_they_were() {
        let out = temp("fail");
        stage(
            &out,
            &[("a.csv", "old a"), ("b.csv", "old b"), ("c.csv", "old c")],
            "compare",
        )
        .unwrap();
        let before: Vec<(String, Vec<u8>)> = names(&out)
            .into_iter()
            .map(|n| (n.clone(), std::fs::read(out.join(&n)).unwrap()))
            .collect();
        // A directory (a user's) stands where the second command's file goes.
        std::fs::create_dir(out.join("d.csv")).unwrap();
        std::fs::write(out.join("d.csv/keep"), "k").unwrap();
        let e = stage(&out, &[("a.csv", "new a"), ("d.csv", "new d")], "compare").unwrap_err();
        assert!(e.to_string().contains("d.csv"), "{e}");
        for (n, bytes) in &before {
            assert_eq!(&std::fs::read(out.join(n)).unwrap(), bytes, "{n}");
        }
        assert_eq!(
            names(&out),
            ["a.csv", "b.csv", "c.csv", "d.csv", "outputs.json"]
        );
        assert_eq!(
            std::fs::read_to_string(out.join("d.csv/keep")).unwrap(),
            "k"
        );

        // A failure in the middle of the renames (a parent that is a file, met after a.csv
        // was replaced) is undone too.
        std::fs::remove_dir_all(out.join("d.csv")).unwrap();
        std::fs::write(out.join("e"), "a file").unwrap();
        let before: Vec<(String, Vec<u8>)> = names(&out)
            .into_iter()
            .map(|n| (n.clone(), std::fs::read(out.join(&n)).unwrap()))
            .collect();
        let e = stage(&out, &[("a.csv", "new a"), ("e/f.csv", "new")], "compare").unwrap_err();
        assert!(e.to_string().contains("f.csv"), "{e}");
        for (n, bytes) in &before {
            assert_eq!(&std::fs::read(out.join(n)).unwrap(), bytes, "{n}");
        }
        assert!(!names(&out).iter().any(|n| n.starts_with(STAGING_PREFIX)));
        std::fs::remove_dir_all(&out).unwrap();
    }

    #[test]
    fn an_external_file_is_replaced_with_the_outputs_or_not_at_all() {
        // `reproduce --doc`: the doc outside the output directory goes with the outputs.
        let out = temp("external");
        let doc_dir = temp("external-doc");
        std::fs::create_dir_all(&doc_dir).unwrap();
        let doc = doc_dir.join("table.md");
        std::fs::write(&doc, "old doc").unwrap();
        // A failed commit (a directory in the way of an output) keeps the old doc.
        std::fs::create_dir_all(out.join("x.csv")).unwrap();
        let mut st = Staging::begin(&out).unwrap();
        st.write("x.csv", b"new").unwrap();
        st.write_external(&doc, b"new doc").unwrap();
        assert!(st.commit(&producer("reproduce")).is_err());
        assert_eq!(std::fs::read_to_string(&doc).unwrap(), "old doc");
        assert_eq!(names(&doc_dir), ["table.md"], "no temporary or backup left");
        // A commit that succeeds replaces both, and leaves no backup.
        std::fs::remove_dir_all(out.join("x.csv")).unwrap();
        let mut st = Staging::begin(&out).unwrap();
        st.write("x.csv", b"new").unwrap();
        st.write_external(&doc, b"new doc").unwrap();
        st.commit(&producer("reproduce")).unwrap();
        assert_eq!(std::fs::read_to_string(&doc).unwrap(), "new doc");
        assert_eq!(std::fs::read_to_string(out.join("x.csv")).unwrap(), "new");
        assert_eq!(names(&doc_dir), ["table.md"]);
        assert!(!pending().files.iter().any(|f| f.starts_with(&doc_dir)));
        // The doc's rename fails (a directory stands there) after the outputs were placed:
        // the outputs are put back too.
        let blocked = doc_dir.join("dir.md");
        std::fs::create_dir_all(blocked.join("inside")).unwrap();
        let mut st = Staging::begin(&out).unwrap();
        st.write("x.csv", b"newer").unwrap();
        st.write_external(&blocked, b"doc").unwrap();
        let e = st.commit(&producer("reproduce")).unwrap_err();
        assert!(e.to_string().contains("dir.md"), "{e}");
        assert_eq!(std::fs::read_to_string(out.join("x.csv")).unwrap(), "new");
        assert!(blocked.join("inside").is_dir());
        assert_eq!(names(&doc_dir), ["dir.md", "table.md"]);
        std::fs::remove_dir_all(&out).unwrap();
        std::fs::remove_dir_all(&doc_dir).unwrap();
    }

    #[test]
    fn a_dropped_staging_leaves_nothing_and_removes_the_directory_it_created() {
        let out = temp("drop").join("deeper");
        {
            let mut st = Staging::begin(&out).unwrap();
            st.write("a.csv", b"x").unwrap();
            let mut f = AtomicFile::create(&st.path("b.csv").unwrap()).unwrap();
            f.write_all(b"y").unwrap();
            assert!(st.staging_dir().exists());
        }
        assert!(!out.exists());
        assert!(!out.parent().unwrap().exists());
        assert!(!pending().dirs.iter().any(|d| d.starts_with(&out)));
    }

    #[test]
    fn a_malformed_list_is_refused_before_anything_is_written() {
        for (text, want) in [
            ("{", "not a list of outputs"),
            ("{\"format\":\"xrudder-outputs-1\",\"groups\":[{\"group\":\"g\",\"args\":[],\"files\":[\"../../etc/passwd\"]}]}", "not a plain relative path"),
            ("{\"format\":\"xrudder-outputs-1\",\"groups\":[{\"group\":\"g\",\"args\":[],\"files\":[\"/abs\"]}]}", "not a plain relative path"),
            ("{\"format\":\"other\",\"groups\":[]}", "format"),
            ("{\"format\":\"xrudder-outputs-1\",\"groups\":[{\"group\":\"g\",\"args\":[],\"files\":[]},{\"group\":\"g\",\"args\":[],\"files\":[]}]}", "twice"),
        ] {
            let out = temp("malformed");
            std::fs::create_dir_all(&out).unwrap();
            std::fs::write(out.join(MANIFEST), text).unwrap();
            std::fs::write(out.join("a.csv"), "old").unwrap();
            let e = stage(&out, &[("a.csv", "new")], "compare").unwrap_err();
            assert!(matches!(e, Error::Outputs { .. }), "{e}");
            let msg = e.to_string();
            assert!(msg.contains(MANIFEST) && msg.contains(want), "{msg}");
            assert_eq!(std::fs::read_to_string(out.join("a.csv")).unwrap(), "old");
            assert_eq!(std::fs::read_to_string(out.join(MANIFEST)).unwrap(), text);
            assert_eq!(names(&out), ["a.csv", "outputs.json"]);
            std::fs::remove_dir_all(&out).unwrap();
        }
    }

    #[test]
    fn output_paths_are_plain_and_relative() {
        for bad in [
            "",
            "/a",
            "a//b",
            "../a",
            "a/./b",
            "outputs.json",
            ".xrudder-staging-1-0/a",
            "a\\b",
        ] {
            assert!(check_rel(bad).is_err(), "{bad:?}");
        }
        for good in [
            "a.csv",
            "paper-literal/analysis/bode-vertical.png",
            ".hidden",
        ] {
            assert!(check_rel(good).is_ok(), "{good:?}");
        }
    }

    // `discard_pending` itself would remove the other tests' files (they run in parallel in
    // this process): the CLI's signal tests (crates/xrudder-cli/tests/outputs.rs) run it.
    #[test]
    fn what_is_pending_is_registered_and_discard_removes_it() {
        let out = temp("discard");
        let mut st = Staging::begin(&out).unwrap();
        st.write("a.csv", b"x").unwrap();
        let tmp = AtomicFile::create(&out.join("b.csv")).unwrap();
        let extra = TempPath::new(out.join("c.png"));
        extra.create_with(|p| std::fs::write(p, b"png")).unwrap();
        let mut mine = Pending {
            dirs: Vec::new(),
            files: Vec::new(),
            made: Vec::new(),
        };
        {
            let g = pending();
            mine.dirs = g
                .dirs
                .iter()
                .filter(|d| d.starts_with(&out))
                .cloned()
                .collect();
            mine.files = g
                .files
                .iter()
                .filter(|d| d.starts_with(&out))
                .cloned()
                .collect();
            mine.made = g.made.iter().filter(|d| **d == out).cloned().collect();
        }
        assert_eq!(mine.dirs, [st.staging_dir().to_path_buf()]);
        assert_eq!(mine.files.len(), 2);
        assert_eq!(mine.made, std::slice::from_ref(&out));
        discard(&mut mine);
        assert!(
            !out.exists(),
            "the output directory it created and left empty is removed"
        );
        drop((st, tmp, extra));
        let g = pending();
        assert!(!g
            .dirs
            .iter()
            .chain(&g.files)
            .chain(&g.made)
            .any(|d| d.starts_with(&out)));
    }
}
