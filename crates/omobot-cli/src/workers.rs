//! A fixed pool of worker threads, each with its own state (a loaded pose model), pulling item
//! indices from a shared counter; results come back in item order, so runs are reproducible
//! whatever the scheduling.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use indicatif::ProgressBar;

/// The number of workers to use: `requested`, or every core when 0.
pub fn worker_count(requested: usize) -> usize {
    if requested > 0 { requested } else { std::thread::available_parallelism().map_or(1, |n| n.get()) }
}

/// Runs `work(state, i)` for every `i < n` on `workers` threads, each with a state made by `init`;
/// ticks `bar` once per item. Fails only when a worker's `init` fails.
pub fn parallel_map<S, T, I, W>(n: usize, workers: usize, bar: &ProgressBar, init: I, work: W) -> anyhow::Result<Vec<T>>
where
    I: Fn() -> anyhow::Result<S> + Sync,
    W: Fn(&mut S, usize) -> T + Sync,
    T: Send,
{
    let next = AtomicUsize::new(0);
    let slots: Mutex<Vec<Option<T>>> = Mutex::new((0..n).map(|_| None).collect());
    let workers = workers.clamp(1, n.max(1));
    std::thread::scope(|scope| -> anyhow::Result<()> {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| -> anyhow::Result<()> {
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
                        bar.inc(1);
                    }
                })
            })
            .collect();
        for h in handles {
            h.join().map_err(|_| anyhow::anyhow!("a worker thread panicked"))??;
        }
        Ok(())
    })?;
    let slots = slots.into_inner().map_err(|_| anyhow::anyhow!("worker results were poisoned"))?;
    slots.into_iter().enumerate().map(|(i, s)| s.ok_or_else(|| anyhow::anyhow!("item {i} was not processed"))).collect()
}

/// A progress bar in the workspace's style (hidden for fewer than two items).
pub fn progress_bar(len: usize, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    let style = indicatif::ProgressStyle::with_template("{prefix} {bar:40} {pos}/{len} [{elapsed_precise}, eta {eta}]")
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    bar.set_prefix(what.to_string());
    if len < 2 {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar
}
