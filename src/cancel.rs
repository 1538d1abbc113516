//! Cooperative cancellation (Ctrl-C).
//!
//! A bake can run for minutes; interrupting it must leave no partial output.
//! The binary's signal handler calls [`request`]; the long loops (CPU rows, GPU
//! batches, ray rows) stop early once [`requested`] is true, and the pipeline then
//! returns [`crate::BakeError::Cancelled`], which removes what the run wrote
//! (maps are written atomically, so nothing half-written exists at any time).
//! One process-wide flag: a signal handler has no other place to put it.

use std::sync::atomic::{AtomicBool, Ordering};

static CANCELLED: AtomicBool = AtomicBool::new(false);

/// Asks every running bake to stop as soon as possible.
pub fn request() {
    CANCELLED.store(true, Ordering::SeqCst);
}

/// Whether a stop was asked for.
pub fn requested() -> bool {
    CANCELLED.load(Ordering::Relaxed)
}

/// Clears the flag (for a new bake in the same process).
pub fn reset() {
    CANCELLED.store(false, Ordering::SeqCst);
}
