//! The threads one frame's work is split over (`--threads`): the calling thread and
//! a rayon pool of helpers.
//!
//! The calling thread always takes a share itself and runs everything that is not
//! split (the model, the mouth), so the tracker's state stays in its core's cache;
//! handing the whole frame to the pool (`ThreadPool::install`) moved it between
//! cores from frame to frame and made the unsplit stages slower by a third.

use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How long a helper stays awake, spinning, after its share of a split, for the
/// next split (see `Share`): the gaps between a frame's splits
/// (a few µs to a few tens), the stages the calling thread does alone (the model,
/// the mouth: about 0.1 ms) and a benchmark's back-to-back frames; at a camera's
/// 30 frames a second, 1% of a helper's core.
pub const WARM: Duration = Duration::from_micros(300);

thread_local! {
    /// Shares of splits this thread is inside (a helper may run one inside another's
    /// wait): the outermost one's end keeps it warm.
    static SHARES: Cell<u32> = const { Cell::new(0) };
}

/// No helpers (one thread), or a shared pool of them.
#[derive(Clone, Default)]
pub struct Workers {
    pool: Option<Arc<rayon::ThreadPool>>,
    /// Splits begun so far: a helper kept warm ([`stay_warm`]) stops at the next.
    splits: Arc<AtomicUsize>,
    /// Shares that kept their helper warm when they ended.
    #[cfg(test)]
    warmed: Arc<AtomicUsize>,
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
            ..Workers::default()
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
    /// other without helpers, and where no helper has taken `there` by the time
    /// `here` is done (one asleep, or busy elsewhere): the calling thread then runs
    /// it itself rather than wait for a helper to wake. Returns when both are done.
    /// The calling thread spins rather than sleeps while it waits for a helper
    /// inside `there` (see `Close`).
    pub fn both(&self, here: impl FnOnce() + Send, there: impl FnOnce() + Send) {
        match &self.pool {
            None => {
                here();
                there();
            }
            Some(pool) => {
                self.splits.fetch_add(1, Ordering::Relaxed);
                let there = std::sync::Mutex::new(Some(there));
                // Whoever comes first runs it; the lock is held only to take it.
                let take = || {
                    let there = there.lock().unwrap_or_else(|p| p.into_inner()).take();
                    if let Some(there) = there {
                        there();
                    }
                };
                self.offer(pool, 1, &take, || {
                    here();
                    take();
                });
            }
        }
    }

    /// `f(k, item)` for every item, each taken in turn by whichever thread comes
    /// first: the calling thread and the helpers that wake in time (a helper that
    /// comes late finds none left, and nothing waits for it); in order without
    /// helpers. Returns when all are done; the calling thread spins while it waits
    /// for a helper inside an item (see `Close`).
    pub fn each<T: Send>(&self, items: impl IntoIterator<Item = T>, f: impl Fn(usize, T) + Sync) {
        match &self.pool {
            None => items
                .into_iter()
                .enumerate()
                .for_each(|(k, item)| f(k, item)),
            Some(pool) => {
                let slots: Vec<std::sync::Mutex<Option<T>>> = items
                    .into_iter()
                    .map(|item| std::sync::Mutex::new(Some(item)))
                    .collect();
                if slots.is_empty() {
                    return;
                }
                self.splits.fetch_add(1, Ordering::Relaxed);
                let next = AtomicUsize::new(0);
                let take = || loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(slot) = slots.get(k) else {
                        break;
                    };
                    let item = slot.lock().unwrap_or_else(|p| p.into_inner()).take();
                    if let Some(item) = item {
                        f(k, item);
                    }
                };
                let helpers = pool.current_num_threads().min(slots.len() - 1);
                self.offer(pool, helpers, &take, take);
            }
        }
    }

    /// `body` here while `share` is offered to `helpers` helpers, each woken with a
    /// job that enters the offer's door if it is still open (the job owns the door,
    /// so one that runs late, after the offer, touches nothing of it). Returns once
    /// no helper is inside `share`; a helper's panic there goes on here.
    fn offer(
        &self,
        pool: &rayon::ThreadPool,
        helpers: usize,
        share: &(dyn Fn() + Sync),
        body: impl FnOnce(),
    ) {
        let door = Arc::new(Door::default());
        door.offering(share, || {
            for _ in 0..helpers {
                let (door, workers) = (door.clone(), self.clone());
                pool.spawn(move || {
                    let _share = Share::begin(&workers);
                    door.enter();
                });
            }
            body();
        });
    }
}

/// Spins, running the pool's jobs, until the next split or for [`WARM`].
fn stay_warm(splits: &AtomicUsize) {
    let split = splits.load(Ordering::Relaxed);
    let until = Instant::now() + WARM;
    let mut spins = 0u32;
    while splits.load(Ordering::Relaxed) == split && Instant::now() < until {
        // The next split's jobs run here, on a helper that is awake.
        if rayon::yield_now() != Some(rayon::Yield::Executed) {
            spin_once(&mut spins);
        }
    }
}

/// A helper's share of a split, while it runs. The outermost share's end queues
/// [`stay_warm`] on the helper's own queue, which it takes as soon as it is back
/// in the pool: rayon's idle helper would fall asleep within a few µs, and the
/// frame's next split, a few µs after this one ends (or its share ends early:
/// the calling thread's share runs on), would wait for it to wake. A share run
/// inside another share's wait (a helper waiting, in `work_until`, for a search
/// that splits again) leaves it to the outer one, which has work of its own to go
/// back to.
struct Share<'a> {
    workers: &'a Workers,
}

impl<'a> Share<'a> {
    fn begin(workers: &'a Workers) -> Share<'a> {
        SHARES.with(|s| s.set(s.get() + 1));
        Share { workers }
    }
}

impl Drop for Share<'_> {
    fn drop(&mut self) {
        let outermost = SHARES.with(|s| {
            s.set(s.get() - 1);
            s.get() == 0
        });
        if outermost {
            #[cfg(test)]
            self.workers.warmed.fetch_add(1, Ordering::Relaxed);
            let splits = self.workers.splits.clone();
            rayon::spawn(move || stay_warm(&splits));
        }
    }
}

/// Counts a job done when dropped: on return and on unwinding alike.
struct CountOnDrop<'a>(&'a AtomicUsize);

impl Drop for CountOnDrop<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Release);
    }
}

/// Sets its flag when dropped: on return and on unwinding alike.
pub(crate) struct SetOnDrop<'a>(pub(crate) &'a AtomicBool);

impl Drop for SetOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Release);
    }
}

/// Spins until `flag` is set (for the tests).
#[cfg(test)]
pub(crate) fn spin_until(flag: &AtomicBool) {
    let mut spins = 0u32;
    while !flag.load(Ordering::Acquire) {
        spin_once(&mut spins);
    }
}

/// One turn of a spin: a pause, and every 64th a yield of the core.
fn spin_once(spins: &mut u32) {
    *spins = spins.wrapping_add(1);
    if spins.is_multiple_of(64) {
        std::thread::yield_now();
    } else {
        std::hint::spin_loop();
    }
}

/// Until `flag` is set: a share offered at `door` first (the thread that offered
/// it waits for it), then, on a helper, the pool's jobs, else one piece of `own`
/// work (false when it has none left), else a spin, so that it takes the next
/// share without waking from a sleep.
pub(crate) fn work_until(flag: &AtomicBool, door: &Door, mut own: impl FnMut() -> bool) {
    let helper = rayon::current_thread_index().is_some();
    let mut spins = 0u32;
    while !flag.load(Ordering::Acquire) {
        if door.enter() {
            continue;
        }
        if helper && rayon::yield_now() == Some(rayon::Yield::Executed) {
            continue;
        }
        if !own() {
            spin_once(&mut spins);
        }
    }
}

/// A share of one thread's work offered to whichever thread comes by: a helper or
/// the calling thread alike (rayon's jobs reach only the pool's threads). The
/// thread that offers runs on ([`Door::offering`]); another takes the share with
/// [`Door::enter`] when it is free. Opening and closing cost a store and a lock,
/// so a share is offered for all of a search, not only once a thread is free.
#[derive(Default)]
pub(crate) struct Door {
    /// Set while a share is on offer: what a free thread polls.
    open: AtomicBool,
    /// The share on offer.
    offer: std::sync::Mutex<Option<Offer>>,
    /// Threads inside the share now: the door closes only once they are out.
    inside: AtomicUsize,
    /// A panic of the share on a thread that entered, for the offering thread.
    panic: std::sync::Mutex<Option<Box<dyn std::any::Any + Send>>>,
}

/// The offered share, its lifetime erased: [`Door::offering`] does not return
/// before every thread that entered has left.
struct Offer(*const (dyn Fn() + Sync + 'static));

// SAFETY: the pointee is `Sync` and outlives every use (see `Door::offering`).
unsafe impl Send for Offer {}

impl Door {
    /// `body` here while `share` is on offer to others; returns once no other thread
    /// is inside `share` (even when `body` panics). `share` may run any number of
    /// times, on any thread, during `body`: it takes what is left of the work. A
    /// panic of `share` on a thread that entered goes on here once the door is
    /// closed.
    pub(crate) fn offering<R>(&self, share: &(dyn Fn() + Sync), body: impl FnOnce() -> R) -> R {
        let share: *const (dyn Fn() + Sync + '_) = share;
        // SAFETY: only the lifetime changes; `Close` below keeps the pointer from
        // outliving this call.
        let share: *const (dyn Fn() + Sync + 'static) = unsafe { std::mem::transmute(share) };
        *self.offer.lock().unwrap_or_else(|p| p.into_inner()) = Some(Offer(share));
        self.open.store(true, Ordering::Release);
        let close = Close(self);
        let r = body();
        drop(close);
        if let Some(p) = self.panic.lock().unwrap_or_else(|p| p.into_inner()).take() {
            std::panic::resume_unwind(p);
        }
        r
    }

    /// Runs the share on offer, if there is one; true when it ran.
    pub(crate) fn enter(&self) -> bool {
        if !self.open.load(Ordering::Acquire) {
            return false;
        }
        let share = {
            let offer = self.offer.lock().unwrap_or_else(|p| p.into_inner());
            match offer.as_ref() {
                Some(o) => {
                    // Counted under the lock: a closing door sees it.
                    self.inside.fetch_add(1, Ordering::Acquire);
                    o.0
                }
                None => return false,
            }
        };
        let _leave = CountOnDrop(&self.inside);
        // SAFETY: the offer's call has not returned (`inside` > 0 holds it back).
        let ran = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| unsafe { (*share)() }));
        if let Err(p) = ran {
            self.panic
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .get_or_insert(p);
        }
        true
    }
}

/// Closes a door when dropped: no new thread enters, and it waits, spinning, for
/// those inside.
///
/// Waits in a frame are microseconds (a few points' searches, a level of the
/// jets), and waking from a sleep takes 10–20 µs in a virtual machine: sleeping
/// made a frame split over two threads slower than one thread.
struct Close<'a>(&'a Door);

impl Drop for Close<'_> {
    fn drop(&mut self) {
        self.0.open.store(false, Ordering::Relaxed);
        // A poisoned lock still closes: the offer must not outlive its call.
        *self.0.offer.lock().unwrap_or_else(|p| p.into_inner()) = None;
        let mut spins = 0u32;
        while self.0.inside.load(Ordering::Acquire) > 0 {
            spin_once(&mut spins);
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

    /// Spins until `f` holds; panics after 10 s (a helper that never came).
    fn wait_for(what: &str, f: impl Fn() -> bool) {
        let until = Instant::now() + Duration::from_secs(10);
        while !f() {
            assert!(Instant::now() < until, "waited 10 s for {what}");
            std::thread::yield_now();
        }
    }

    /// A helper that splits its own job again does not wait forever on the job
    /// that wakes a helper for it (which may sit in its own queue); the helpers
    /// take items beside the calling thread.
    #[test]
    fn a_helper_may_split_again_and_helpers_take_items_beside_the_caller() {
        let w = Workers::new(2).unwrap();
        let ran = AtomicUsize::new(0);
        let one = || {
            ran.fetch_add(1, Ordering::Relaxed);
        };
        w.both(one, || w.both(one, || w.each(0..3, |_, _| one())));
        assert_eq!(ran.load(Ordering::Relaxed), 5);
        for _ in 0..3 {
            // Each item waits for the other to start: only two threads at once get
            // past it.
            let started = AtomicUsize::new(0);
            let threads = std::sync::Mutex::new(vec![]);
            w.each(0..2, |_, _| {
                started.fetch_add(1, Ordering::Relaxed);
                threads.lock().unwrap().push(std::thread::current().id());
                wait_for("the other item", || started.load(Ordering::Relaxed) == 2);
            });
            let t = threads.into_inner().unwrap();
            assert_ne!(t[0], t[1], "both items ran on one thread");
        }
    }

    /// Every helper's job of a split ends by keeping it warm, but one run inside
    /// another share's wait (frames ahead: a helper that waits for the search
    /// while the search splits again) leaves that to the outer share.
    #[test]
    fn a_share_keeps_its_helper_warm_unless_it_ran_inside_another() {
        let w = Workers::new(2).unwrap();
        let warmed = || w.warmed.load(Ordering::Relaxed);
        // One job wakes a helper for `both`, and one per helper (here one) for
        // `each`; each counts once it has run, late or not.
        w.both(|| {}, || {});
        w.each(0..3, |_, _| {});
        wait_for("two warm-ups", || warmed() == 2);
        let (entered, inner, done) = (
            AtomicBool::new(false),
            AtomicBool::new(false),
            AtomicBool::new(false),
        );
        w.both(
            || {
                // The helper is inside `there`, so it runs the inner split's job
                // inside its wait (the caller waits in `here` till it has).
                wait_for("the helper", || entered.load(Ordering::Acquire));
                w.both(
                    || wait_for("the inner share", || inner.load(Ordering::Acquire)),
                    || inner.store(true, Ordering::Release),
                );
                done.store(true, Ordering::Release);
            },
            || {
                entered.store(true, Ordering::Release);
                work_until(&done, &Door::default(), || false);
            },
        );
        wait_for("the outer share's warm-up", || warmed() >= 3);
        std::thread::sleep(Duration::from_millis(50));
        assert_eq!(
            warmed(),
            3,
            "only the outer share keeps its helper warm, not the one inside its wait"
        );
    }

    /// A share a helper offers is taken by the calling thread (which rayon's jobs
    /// cannot reach), and the offer does not end while the share runs.
    #[test]
    fn a_door_lets_the_calling_thread_take_a_helpers_share_and_waits_for_it() {
        let w = Workers::new(2).unwrap();
        let door = Door::default();
        assert!(!door.enter(), "a closed door ran a share");
        let here = std::thread::current().id();
        let (entered, finished, by_caller) = (
            AtomicBool::new(false),
            AtomicBool::new(false),
            AtomicBool::new(false),
        );
        let offered_back = AtomicBool::new(false);
        let share = || {
            by_caller.store(std::thread::current().id() == here, Ordering::Relaxed);
            entered.store(true, Ordering::Release);
            std::thread::sleep(Duration::from_millis(30));
            finished.store(true, Ordering::Release);
        };
        w.both(
            || while !door.enter() {},
            || {
                door.offering(&share, || spin_until(&entered));
                // The share was still asleep when the body ended.
                offered_back.store(finished.load(Ordering::Acquire), Ordering::Relaxed);
            },
        );
        assert!(
            by_caller.load(Ordering::Relaxed),
            "the share ran on a helper"
        );
        assert!(
            offered_back.load(Ordering::Relaxed),
            "the offer ended while its share still ran"
        );
        assert!(!door.enter(), "the door stayed open after its offer");
    }

    /// Every item runs once with its index; with helpers, every thread takes
    /// part (each item waits, up to 10 s, till as many threads have taken one).
    #[test]
    fn every_item_runs_once_with_its_index_and_on_the_helpers() {
        for threads in [1, 2, 4] {
            let w = Workers::new(threads).unwrap();
            assert_eq!(w.threads(), threads);
            assert_eq!(w.is_parallel(), threads > 1);
            let seen: Vec<AtomicUsize> = (0..9).map(|_| AtomicUsize::new(0)).collect();
            let ids = std::sync::Mutex::new(std::collections::HashSet::new());
            w.each(10..19, |k, item| {
                assert_eq!(item, 10 + k);
                seen[k].fetch_add(1, Ordering::Relaxed);
                ids.lock().unwrap().insert(std::thread::current().id());
                if threads > 1 {
                    wait_for("every thread", || ids.lock().unwrap().len() == threads);
                }
            });
            assert!(seen.iter().all(|s| s.load(Ordering::Relaxed) == 1));
            assert_eq!(
                ids.into_inner().unwrap().len(),
                threads,
                "{threads} threads"
            );
            let (mut a, mut b) = (0, 0);
            w.both(|| a = 1, || b = 2);
            assert_eq!((a, b), (1, 2));
        }
    }

    /// A panic in a helper's share reaches the calling thread, after the split.
    #[test]
    fn a_helpers_panic_goes_on_in_the_calling_thread() {
        let w = Workers::new(2).unwrap();
        let here = std::thread::current().id();
        let started = AtomicUsize::new(0);
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            w.each(0..2, |_, _| {
                started.fetch_add(1, Ordering::Relaxed);
                wait_for("the other item", || started.load(Ordering::Relaxed) == 2);
                if std::thread::current().id() != here {
                    panic!("a helper's item");
                }
            })
        }));
        let p = r.expect_err("the helper's panic was lost");
        assert_eq!(p.downcast_ref::<&str>(), Some(&"a helper's item"));
        // The workers still work.
        let n = AtomicUsize::new(0);
        w.each(0..4, |_, _| {
            n.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(n.load(Ordering::Relaxed), 4);
    }
}
