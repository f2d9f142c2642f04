//! Ctrl-C, SIGTERM and SIGHUP. A command that polls [`requested`] between units of work
//! (the fit between candidates, a sweep between chunks) marks itself [`cancellable`]: a
//! signal then stops it there, its temporary files are dropped and it exits with 130.
//! Any other command exits with 130 at once (it holds no temporary file while it computes;
//! its outputs are written only at the end). A second signal always exits at once.

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);
static CANCELLABLE: AtomicBool = AtomicBool::new(false);

/// Install the handler (once, at start).
pub fn install() {
    let _ = ctrlc::set_handler(|| {
        if REQUESTED.swap(true, Ordering::SeqCst) || !CANCELLABLE.load(Ordering::SeqCst) {
            std::process::exit(130);
        }
    });
}

/// The running command stops by itself when [`requested`] turns true.
pub fn cancellable() {
    CANCELLABLE.store(true, Ordering::SeqCst);
}

/// Whether a stop was asked for.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}
