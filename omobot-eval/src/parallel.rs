//! A fixed pool of worker threads, each with its own state (a loaded pose model), pulling item
//! indices from a shared counter; results come back in item order, so runs are reproducible
//! whatever the scheduling.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::progress::Progress;

/// The most worker threads a run may use (each holds its own loaded pose model, some 100 MB).
pub const MAX_WORKERS: usize = 64;

/// Errors of the worker pool itself (a worker's own error is passed through as `E`).
#[derive(Debug, thiserror::Error)]
pub enum ParallelError<E: std::error::Error + 'static> {
    /// A worker could not start (loading its model failed).
    #[error(transparent)]
    Init(E),
    /// More workers than [`MAX_WORKERS`] were asked for.
    #[error("{0} worker threads requested; the bound is 1..={MAX_WORKERS} workers (0 = every core)")]
    TooManyWorkers(usize),
    /// A worker thread panicked.
    #[error("a worker thread panicked")]
    Panicked,
}

/// The number of workers to use: `requested`, or every core when 0; at most [`MAX_WORKERS`].
pub fn worker_count<E: std::error::Error + 'static>(requested: usize) -> Result<usize, ParallelError<E>> {
    match requested {
        0 => Ok(std::thread::available_parallelism().map_or(1, |n| n.get()).min(MAX_WORKERS)),
        n if n > MAX_WORKERS => Err(ParallelError::TooManyWorkers(n)),
        n => Ok(n),
    }
}

/// Runs `work(state, i)` for every `i < n` on `workers` threads (at most `n`), each with a state
/// made by `init`; advances `progress` once per item. Fails only when a worker's `init` fails.
pub fn parallel_map<S, T, E, I, W>(n: usize, workers: usize, progress: &dyn Progress, init: I, work: W) -> Result<Vec<T>, ParallelError<E>>
where
    I: Fn() -> Result<S, E> + Sync,
    W: Fn(&mut S, usize) -> T + Sync,
    T: Send,
    E: std::error::Error + Send + 'static,
{
    if workers > MAX_WORKERS {
        return Err(ParallelError::TooManyWorkers(workers));
    }
    let next = AtomicUsize::new(0);
    let slots: Mutex<Vec<Option<T>>> = Mutex::new((0..n).map(|_| None).collect());
    let workers = workers.clamp(1, n.max(1));
    std::thread::scope(|scope| -> Result<(), ParallelError<E>> {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| -> Result<(), E> {
                    let mut state = init()?;
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= n {
                            return Ok(());
                        }
                        let out = work(&mut state, i);
                        if let Ok(mut s) = slots.lock() {
                            s[i] = Some(out);
                        }
                        progress.advance();
                    }
                })
            })
            .collect();
        for h in handles {
            h.join().map_err(|_| ParallelError::Panicked)?.map_err(ParallelError::Init)?;
        }
        Ok(())
    })?;
    let slots = slots.into_inner().map_err(|_| ParallelError::Panicked)?;
    // Every index below n was taken by a worker that returned Ok, so every slot is filled.
    slots.into_iter().map(|s| s.ok_or(ParallelError::Panicked)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::progress::NoProgress;

    #[derive(Debug, thiserror::Error)]
    #[error("init failed")]
    struct InitFailed;

    #[test]
    fn results_come_back_in_item_order() {
        let out = parallel_map(
            100,
            4,
            &NoProgress,
            || Ok::<_, InitFailed>(0usize),
            |calls, i| {
                *calls += 1;
                i * i
            },
        )
        .unwrap();
        assert_eq!(out, (0..100).map(|i| i * i).collect::<Vec<_>>());
    }

    #[test]
    fn a_failing_init_is_an_error_and_the_worker_bound_is_stated() {
        let r = parallel_map(3, 2, &NoProgress, || Err::<(), _>(InitFailed), |_, i| i);
        assert!(matches!(r, Err(ParallelError::Init(_))));
        let e = worker_count::<InitFailed>(1_000_000).unwrap_err().to_string();
        assert!(e.contains("1000000") && e.contains("64"), "{e}");
        assert!(worker_count::<InitFailed>(0).unwrap() >= 1);
        // Regression (#13): `--jobs` was unbounded (each worker loads its own model).
        assert_eq!(MAX_WORKERS, 64);
        assert!(worker_count::<InitFailed>(MAX_WORKERS + 1).is_err());
        assert_eq!(worker_count::<InitFailed>(MAX_WORKERS).unwrap(), MAX_WORKERS);
    }
}
