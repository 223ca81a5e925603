//! Progress of long runs, reported to whoever runs them (the CLI draws a bar; a library user may
//! log or ignore it). Libraries never print.

/// Receives the progress of a long run. Every method has an empty default.
pub trait Progress: Sync {
    /// A stage of `total` items starts.
    fn begin(&self, _stage: &str, _total: usize) {}
    /// One item of the current stage is done.
    fn advance(&self) {}
    /// The current stage is done.
    fn end(&self) {}
}

/// Progress that goes nowhere.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {}
