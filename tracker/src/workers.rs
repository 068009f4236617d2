//! The threads one frame's work is split over (`--threads`): the calling thread and
//! a rayon pool of helpers.
//!
//! The calling thread always takes a share itself and runs everything that is not
//! split (the model, the mouth), so the tracker's state stays in its core's cache;
//! handing the whole frame to the pool (`ThreadPool::install`) moved it between
//! cores from frame to frame and made the unsplit stages slower by a third.

use std::sync::Arc;

/// No helpers (one thread), or a shared pool of them.
#[derive(Clone, Default)]
pub struct Workers {
    pool: Option<Arc<rayon::ThreadPool>>,
}

impl Workers {
    /// `threads` in all, the calling thread included (0 and 1: the calling thread
    /// alone). Errs when the operating system cannot start the helpers.
    pub fn new(threads: usize) -> Result<Workers, String> {
        if threads < 2 {
            return Ok(Workers::default());
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads - 1)
            .thread_name(|k| format!("mimic-track-{}", k + 1))
            .build()
            .map_err(|e| format!("cannot start {threads} threads: {e}"))?;
        Ok(Workers {
            pool: Some(Arc::new(pool)),
        })
    }

    /// Threads in all, the calling thread included.
    pub fn threads(&self) -> usize {
        1 + self.pool.as_ref().map_or(0, |p| p.current_num_threads())
    }

    pub fn is_parallel(&self) -> bool {
        self.pool.is_some()
    }

    /// `here` on the calling thread beside `there` on a helper; one after the
    /// other without helpers. Returns when both are done.
    pub fn both(&self, here: impl FnOnce() + Send, there: impl FnOnce() + Send) {
        match &self.pool {
            None => {
                here();
                there();
            }
            Some(pool) => pool.in_place_scope(|s| {
                s.spawn(move |_| there());
                here();
            }),
        }
    }

    /// `f(k, item)` for every item: the first on the calling thread, the others on
    /// the helpers; in order without helpers. Returns when all are done.
    pub fn each<T: Send>(&self, items: impl IntoIterator<Item = T>, f: impl Fn(usize, T) + Sync) {
        let mut items = items.into_iter().enumerate();
        match &self.pool {
            None => items.for_each(|(k, item)| f(k, item)),
            Some(pool) => pool.in_place_scope(|s| {
                let Some((k0, first)) = items.next() else {
                    return;
                };
                let f = &f;
                for (k, item) in items {
                    s.spawn(move |_| f(k, item));
                }
                f(k0, first);
            }),
        }
    }
}

impl std::fmt::Debug for Workers {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Workers({} threads)", self.threads())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn every_item_runs_once_with_its_index_and_on_the_helpers() {
        for threads in [1, 2, 4] {
            let w = Workers::new(threads).unwrap();
            assert_eq!(w.threads(), threads);
            assert_eq!(w.is_parallel(), threads > 1);
            let seen: Vec<AtomicUsize> = (0..9).map(|_| AtomicUsize::new(0)).collect();
            let here = std::thread::current().id();
            let away = AtomicUsize::new(0);
            w.each(10..19, |k, item| {
                assert_eq!(item, 10 + k);
                seen[k].fetch_add(1, Ordering::Relaxed);
                if std::thread::current().id() != here {
                    away.fetch_add(1, Ordering::Relaxed);
                }
            });
            assert!(seen.iter().all(|s| s.load(Ordering::Relaxed) == 1));
            // The first item is the caller's; with helpers the rest are theirs.
            let expected = if threads > 1 { 8 } else { 0 };
            assert_eq!(away.load(Ordering::Relaxed), expected, "{threads} threads");
            let (mut a, mut b) = (0, 0);
            w.both(|| a = 1, || b = 2);
            assert_eq!((a, b), (1, 2));
        }
    }
}
