//! A newest-only hand-over between a subscriber and a slower consumer: [`Latest::put`] replaces
//! a value not taken yet (counting it dropped), [`Latest::take`] waits for the next one. The
//! detector node keeps the raw camera messages here, so only the frame it judges is decoded.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, PoisonError};

use tokio::sync::Notify;

/// The newest value put and not taken yet.
#[derive(Debug, Default)]
pub struct Latest<T> {
    slot: Mutex<Option<T>>,
    ready: Notify,
    dropped: AtomicU64,
}

impl<T> Latest<T> {
    /// An empty slot.
    pub fn new() -> Self {
        Self { slot: Mutex::new(None), ready: Notify::new(), dropped: AtomicU64::new(0) }
    }

    /// Puts `value`, dropping the one not taken yet.
    pub fn put(&self, value: T) {
        let replaced = self.slot.lock().unwrap_or_else(PoisonError::into_inner).replace(value);
        if replaced.is_some() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
        self.ready.notify_one();
    }

    /// The value waiting, if any.
    pub fn try_take(&self) -> Option<T> {
        self.slot.lock().unwrap_or_else(PoisonError::into_inner).take()
    }

    /// Waits for a value and takes it.
    pub async fn take(&self) -> T {
        loop {
            if let Some(v) = self.try_take() {
                return v;
            }
            self.ready.notified().await;
        }
    }

    /// Values replaced before they were taken.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn only_the_newest_value_is_taken() {
        let latest = Latest::new();
        latest.put(1);
        latest.put(2);
        latest.put(3);
        assert_eq!(latest.take().await, 3);
        assert_eq!(latest.dropped(), 2);
        assert!(latest.try_take().is_none());
        let shared = std::sync::Arc::new(Latest::new());
        let putter = std::sync::Arc::clone(&shared);
        let task = tokio::spawn(async move { shared.take().await });
        tokio::task::yield_now().await;
        putter.put(7);
        assert_eq!(task.await.unwrap(), 7);
    }
}
