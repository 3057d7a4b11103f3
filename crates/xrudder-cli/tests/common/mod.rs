//! Helpers shared by the CLI's integration tests: where the shipped files are, running the
//! binary, fresh temporary directories and a readable account of a run.
//!
//! Each test binary compiles this module on its own (`mod common;`) and uses only part of
//! it, hence the `dead_code` allowance.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The `xrudder` binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_xrudder");

/// The workspace root (where `vehicles/` and `scenarios/` live), canonical.
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("workspace root")
}

/// The binary with `args`, to be run from the workspace root.
fn command<I, S>(args: I) -> Command
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let mut c = Command::new(BIN);
    c.args(args).current_dir(workspace_root());
    c
}

/// Runs the binary with `args` from the workspace root.
pub fn run<I, S>(args: I) -> Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    command(args).output().expect("run xrudder")
}

/// (exit code, stdout, stderr) of a run; −1 when killed by a signal.
pub fn run_text<I, S>(args: I) -> (i32, String, String)
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let o = run(args);
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A path for a fresh temporary directory, unique to this process, call and `tag` (not
/// created; anything already there is removed).
pub fn temp_dir(prefix: &str, tag: &str) -> PathBuf {
    let n = COUNTER.fetch_add(1, Ordering::SeqCst);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let d = std::env::temp_dir().join(format!("{prefix}-{}-{n}-{nanos}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Exit status, stdout and stderr of a run, for assertion messages.
pub fn describe(out: &Output) -> String {
    format!(
        "status: {:?}\n--- stdout ---\n{}\n--- stderr ---\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// Starts the binary with `args` from the workspace root: stdin empty, stdout and stderr
/// piped.
pub fn spawn<I, S>(args: I) -> std::process::Child
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    use std::process::Stdio;
    command(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn xrudder")
}

/// Spawns the binary with `args` from the workspace root, its stdout a pipe whose read end
/// is already closed (so its first write to stdout fails, however fast or slow it starts),
/// stdin null and stderr piped.
pub fn spawn_with_closed_stdout<I, S>(args: I) -> std::process::Child
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    use std::process::Stdio;
    let (reader, writer) = std::io::pipe().expect("pipe");
    drop(reader);
    command(args)
        .stdin(Stdio::null())
        .stdout(writer)
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn xrudder")
}

/// Runs the binary with `args` from the workspace root like [`run`], but kills it and fails
/// the test if it has not ended after `limit` (for inputs that could make it hang).
pub fn run_within<I, S>(args: I, limit: std::time::Duration) -> Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let mut child = spawn(args);
    let t0 = std::time::Instant::now();
    loop {
        if child.try_wait().expect("poll xrudder").is_some() {
            return child.wait_with_output().expect("collect xrudder's output");
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let out = child.wait_with_output().expect("collect xrudder's output");
            panic!("xrudder did not end within {limit:?}:\n{}", describe(&out));
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// A temporary copy of the shipped `vehicles/` and `scenarios/` (their `.toml` files), removed
/// on drop: a test edits its own copy.
pub struct Sandbox {
    /// The copy's root.
    pub root: PathBuf,
}

impl Sandbox {
    /// A fresh copy under a temporary directory named by `prefix` and `tag`.
    pub fn new(prefix: &str, tag: &str) -> Sandbox {
        let root = temp_dir(prefix, tag);
        let ws = workspace_root();
        for sub in ["vehicles", "scenarios"] {
            let dst = root.join(sub);
            std::fs::create_dir_all(&dst).expect("create sandbox dir");
            for entry in std::fs::read_dir(ws.join(sub)).expect("read shipped dir") {
                let p = entry.expect("dir entry").path();
                if p.extension().is_some_and(|e| e == "toml") {
                    std::fs::copy(&p, dst.join(p.file_name().unwrap())).expect("copy shipped file");
                }
            }
        }
        Sandbox { root }
    }

    /// The copy of a shipped vehicle file.
    pub fn vehicle(&self, name: &str) -> PathBuf {
        self.root.join("vehicles").join(name)
    }

    /// The copy of a shipped scenario file.
    pub fn scenario(&self, name: &str) -> PathBuf {
        self.root.join("scenarios").join(name)
    }

    /// An output directory inside the sandbox.
    pub fn out_dir(&self) -> PathBuf {
        self.root.join("out")
    }

    /// `xrudder simulate SCENARIO --out <sandbox>/out`.
    pub fn simulate(&self, scenario: &Path) -> Output {
        run([
            "simulate".as_ref(),
            scenario.as_os_str(),
            "--out".as_ref(),
            self.out_dir().as_os_str(),
        ])
    }
}

impl Drop for Sandbox {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.root);
    }
}

/// Replace exactly one occurrence of `from` by `to` in the file (fails if `from` is not there
/// exactly once, so that a change of the shipped files does not silently void a test).
pub fn replace_once(path: &Path, from: &str, to: &str) {
    let text = std::fs::read_to_string(path).expect("read toml");
    let n = text.matches(from).count();
    assert_eq!(
        n,
        1,
        "expected `{from}` exactly once in {}, found {n}",
        path.display()
    );
    std::fs::write(path, text.replacen(from, to, 1)).expect("write toml");
}
