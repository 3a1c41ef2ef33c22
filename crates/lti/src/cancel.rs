//! A flag that stops a long computation at its next check: what Ctrl-C sets in Python, where
//! the computation runs on its own thread while the caller waits for it or for a signal.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Shared between the caller, who sets it, and the computation, which checks it between
/// its pieces (a design checks before every candidate and every observer order). Clones share
/// the flag. Two flags compare equal: a flag is not a setting, so settings that hold one
/// compare by their settings.
#[derive(Debug, Clone, Default)]
pub struct Cancel(Arc<AtomicBool>);

impl Cancel {
    /// A flag not set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks the computation to stop.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether it was asked to stop.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

impl PartialEq for Cancel {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clones_share_the_flag() {
        let a = Cancel::new();
        let b = a.clone();
        assert!(!b.is_cancelled());
        a.cancel();
        assert!(b.is_cancelled());
        assert_eq!(Cancel::new(), a);
    }
}
