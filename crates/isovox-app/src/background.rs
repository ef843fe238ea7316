//! Work on a thread of its own (a model, a time level, the levels' ranges read from disk), so
//! that the window keeps painting: the outcome is polled by the UI pass, or waited for by tests
//! and scripts. A job whose thread stops without an answer reports that as its error.

use std::sync::mpsc::{Receiver, TryRecvError};

/// A job's outcome, its error as the message shown.
pub type Outcome<T> = Result<T, String>;

/// One job in flight.
#[derive(Debug)]
pub struct Job<T> {
    rx: Receiver<Outcome<T>>,
}

impl<T: Send + 'static> Job<T> {
    /// Runs `work` on a new thread; `wake` is called when it is done (a repaint request).
    pub fn spawn(
        work: impl FnOnce() -> Outcome<T> + Send + 'static,
        wake: impl FnOnce() + Send + 'static,
    ) -> Self {
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let _ = tx.send(work());
            wake();
        });
        Self::new(rx)
    }
}

impl<T> Job<T> {
    /// The job whose outcome arrives on `rx`.
    pub fn new(rx: Receiver<Outcome<T>>) -> Self {
        Self { rx }
    }

    /// The outcome once done: `None` while it runs, unless `wait` (then it blocks until done).
    pub fn poll(&self, wait: bool) -> Option<Outcome<T>> {
        let stopped = || Err("the loading thread stopped".to_string());
        if wait {
            return Some(self.rx.recv().unwrap_or_else(|_| stopped()));
        }
        match self.rx.try_recv() {
            Ok(r) => Some(r),
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => Some(stopped()),
        }
    }
}
