//! The size check before a run: the expected size of the CSVs it will write, a notice on
//! stderr when it is large, and a refusal (exit 1) when it exceeds the free space of the
//! output directory's file system.

use std::path::{Path, PathBuf};

/// Expected output size from which a notice is printed, bytes (100 MB).
pub const NOTICE_BYTES: u64 = 100_000_000;

/// A size for people, in decimal units: `950 B`, `12.3 kB`, `9.1 GB`.
pub fn human(bytes: u64) -> String {
    const UNITS: [&str; 6] = ["kB", "MB", "GB", "TB", "PB", "EB"];
    if bytes < 1000 {
        return format!("{bytes} B");
    }
    let mut v = bytes as f64 / 1000.0;
    let mut unit = UNITS[0];
    for u in &UNITS[1..] {
        if v < 999.95 {
            break;
        }
        v /= 1000.0;
        unit = u;
    }
    format!("{v:.1} {unit}")
}

/// The directory whose file system will hold `out`: `out`, or its nearest existing ancestor
/// when it is still to be created.
fn existing_ancestor(out: &Path) -> PathBuf {
    let mut p = out.to_path_buf();
    loop {
        if p.as_os_str().is_empty() {
            return PathBuf::from(".");
        }
        if p.exists() {
            return p;
        }
        match p.parent() {
            Some(parent) => p = parent.to_path_buf(),
            None => return PathBuf::from("."),
        }
    }
}

/// The space free for an unprivileged user on the file system of `out` (or of its nearest
/// existing ancestor), bytes; `None` when it cannot be told.
pub fn free_bytes(out: &Path) -> Option<u64> {
    statvfs_free(&existing_ancestor(out))
}

#[cfg(unix)]
fn statvfs_free(dir: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt as _;
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
    let mut st = std::mem::MaybeUninit::<libc::statvfs>::uninit();
    // SAFETY: `c` is a NUL-terminated path and `st` points to writable memory of the size of
    // a `statvfs`, which the call fills when it returns 0.
    let r = unsafe { libc::statvfs(c.as_ptr(), st.as_mut_ptr()) };
    if r != 0 {
        return None;
    }
    // SAFETY: statvfs returned 0, so it initialised `st`.
    let st = unsafe { st.assume_init() };
    #[allow(clippy::useless_conversion)] // the field types differ between platforms
    let (blocks, size) = (u64::from(st.f_bavail), u64::from(st.f_frsize));
    Some(blocks.saturating_mul(size))
}

#[cfg(not(unix))]
fn statvfs_free(_dir: &Path) -> Option<u64> {
    None
}

/// Check an expected output of `expected` bytes into `out` against `free` bytes (`None`:
/// unknown, never refused). `Err` with the message when it does not fit; `Ok(Some(notice))`
/// when it fits but is at least [`NOTICE_BYTES`]; `Ok(None)` otherwise.
pub fn check(
    command: &str,
    out: &Path,
    expected: u64,
    free: Option<u64>,
) -> Result<Option<String>, String> {
    if let Some(free) = free.filter(|f| expected > *f) {
        return Err(format!(
            "{}: the output would take about {}, more than the {} free there; shorten \
             duration_s, keep fewer rows with --log-every N or choose another --out",
            out.display(),
            human(expected),
            human(free)
        ));
    }
    Ok((expected >= NOTICE_BYTES).then(|| {
        let free = free
            .map(|f| format!(" ({} free)", human(f)))
            .unwrap_or_default();
        format!(
            "{command}: expected output about {} in {}{free}",
            human(expected),
            out.display()
        )
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_for_people() {
        assert_eq!(human(0), "0 B");
        assert_eq!(human(999), "999 B");
        assert_eq!(human(1000), "1.0 kB");
        assert_eq!(human(12_345), "12.3 kB");
        assert_eq!(human(999_999), "1.0 MB");
        assert_eq!(human(9_100_000_000), "9.1 GB");
        assert_eq!(human(u64::MAX), "18.4 EB");
    }

    #[test]
    fn a_large_output_is_announced_and_one_larger_than_the_free_space_refused() {
        let out = Path::new("runs/long");
        assert_eq!(
            check("simulate", out, 5_000, Some(10)),
            Err(
                "runs/long: the output would take about 5.0 kB, more than the 10 B free there; \
             shorten duration_s, keep fewer rows with --log-every N or choose another --out"
                    .to_string()
            )
        );
        assert_eq!(check("simulate", out, 5_000, Some(5_000)), Ok(None));
        assert_eq!(check("simulate", out, 5_000, None), Ok(None));
        assert_eq!(
            check("simulate", out, 2 * NOTICE_BYTES, Some(u64::MAX)),
            Ok(Some(
                "simulate: expected output about 200.0 MB in runs/long (18.4 EB free)".into()
            ))
        );
        assert_eq!(
            check("compare", out, NOTICE_BYTES, None),
            Ok(Some(
                "compare: expected output about 100.0 MB in runs/long".into()
            ))
        );
        assert_eq!(check("compare", out, NOTICE_BYTES - 1, None), Ok(None));
    }

    #[test]
    fn the_free_space_of_a_directory_still_to_be_created_is_its_ancestors() {
        let here = std::env::temp_dir();
        let deep = here.join("xrudder-no-such-dir/a/b");
        assert_eq!(existing_ancestor(&deep), here);
        assert_eq!(
            existing_ancestor(Path::new("no-such-dir-xrudder")),
            Path::new(".")
        );
        #[cfg(unix)]
        assert!(free_bytes(&deep).is_some_and(|f| f > 0));
    }
}
