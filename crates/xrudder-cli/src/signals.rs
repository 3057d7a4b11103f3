//! Ctrl-C (SIGINT) and SIGTERM: the command ends with status 128 + the signal's number (130,
//! 143), its staging directory and temporary files removed, earlier outputs intact.
//!
//! Both signals are blocked in every thread (the mask is set before any other thread exists
//! and threads inherit it) and one thread waits for them with `sigwait`, so no code runs in
//! signal context. On a signal it calls [`xrudder::output::discard_pending`], which waits for
//! a commit in progress (the renames into the output directory), removes what is pending and
//! keeps the writers' lock, and then ends the process with `_exit`: nothing is written or
//! renamed after the clean-up. SIGPIPE is not touched (see `restore_sigpipe`).

/// Block SIGINT and SIGTERM and start the thread that handles them. If the thread cannot be
/// started, the signals are unblocked again (their default action ends the process).
pub fn install() {
    #[cfg(unix)]
    unix::install();
}

#[cfg(unix)]
mod unix {
    pub fn install() {
        // SAFETY: `sigset_t` is plain data, initialised by `sigemptyset` before use; the
        // calls only change this thread's signal mask, before any other thread exists.
        let set = unsafe {
            let mut set: libc::sigset_t = std::mem::zeroed();
            libc::sigemptyset(&mut set);
            libc::sigaddset(&mut set, libc::SIGINT);
            libc::sigaddset(&mut set, libc::SIGTERM);
            if libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut()) != 0 {
                return;
            }
            set
        };
        let started = std::thread::Builder::new()
            .name("signals".into())
            .spawn(move || loop {
                let mut sig: libc::c_int = 0;
                // SAFETY: `set` is a valid signal set, blocked in this thread as `sigwait`
                // requires.
                if unsafe { libc::sigwait(&set, &mut sig) } == 0 {
                    let _held = xrudder::output::discard_pending();
                    // SAFETY: `_exit` ends the process at once (no destructors, no flushing,
                    // which could block on a lock a stopped writer holds).
                    unsafe { libc::_exit(128 + sig) };
                }
            });
        if started.is_err() {
            // SAFETY: as above; undoes the block of this same set.
            unsafe {
                libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut());
            }
        }
    }
}
