//! A latest-wins channel on crossbeam: one slot; a send into a full slot drops the older
//! message (counted) instead of blocking or queueing.

use std::ops::Deref;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use crossbeam_channel::{Receiver, Sender, TrySendError, bounded};

/// The sending side of a latest-wins channel.
#[derive(Debug)]
pub struct Latest<T> {
    tx: Sender<T>,
    /// The sender's own handle on the slot, to take a stale message out.
    rx: Receiver<T>,
    dropped: Arc<AtomicU64>,
    /// Set when the receiving side is dropped (the sender's own receiver keeps the channel
    /// connected).
    closed: Arc<AtomicBool>,
}

impl<T> Clone for Latest<T> {
    fn clone(&self) -> Self {
        Self {
            tx: self.tx.clone(),
            rx: self.rx.clone(),
            dropped: self.dropped.clone(),
            closed: self.closed.clone(),
        }
    }
}

/// The receiving side of a latest-wins channel: a crossbeam receiver (through `Deref`) that
/// tells the sender when it is dropped.
#[derive(Debug)]
pub struct LatestReceiver<T> {
    rx: Receiver<T>,
    closed: Arc<AtomicBool>,
}

impl<T> Deref for LatestReceiver<T> {
    type Target = Receiver<T>;
    fn deref(&self) -> &Receiver<T> {
        &self.rx
    }
}

impl<T> Drop for LatestReceiver<T> {
    fn drop(&mut self) {
        self.closed.store(true, Ordering::SeqCst);
    }
}

/// A latest-wins channel.
pub fn latest<T>() -> (Latest<T>, LatestReceiver<T>) {
    let (tx, rx) = bounded(1);
    let closed = Arc::new(AtomicBool::new(false));
    let sender =
        Latest { tx, rx: rx.clone(), dropped: Arc::new(AtomicU64::new(0)), closed: closed.clone() };
    (sender, LatestReceiver { rx, closed })
}

impl<T> Latest<T> {
    /// Puts `message` in the slot, dropping the message still there. `Err` when every receiver
    /// is gone.
    pub fn send(&self, mut message: T) -> Result<(), T> {
        if self.closed.load(Ordering::SeqCst) {
            return Err(message);
        }
        loop {
            match self.tx.try_send(message) {
                Ok(()) => return Ok(()),
                Err(TrySendError::Disconnected(m)) => return Err(m),
                Err(TrySendError::Full(m)) => {
                    message = m;
                    if self.rx.try_recv().is_ok() {
                        self.dropped.fetch_add(1, Ordering::Relaxed);
                    }
                }
            }
        }
    }

    /// Messages dropped so far.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_latest_message_wins_and_drops_are_counted() {
        let (tx, rx) = latest();
        for k in 0..5 {
            tx.send(k).unwrap();
        }
        assert_eq!(rx.try_recv(), Ok(4));
        assert!(rx.try_recv().is_err());
        assert_eq!(tx.dropped(), 4);
        drop(rx);
        assert_eq!(tx.send(9), Err(9));
    }
}
