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
    /// other without helpers. Returns when both are done. The calling thread spins
    /// rather than sleeps while it waits for `there` (see `spin_until`).
    pub fn both(&self, here: impl FnOnce() + Send, there: impl FnOnce() + Send) {
        match &self.pool {
            None => {
                here();
                there();
            }
            Some(pool) => {
                self.splits.fetch_add(1, Ordering::Relaxed);
                let left = AtomicBool::new(false);
                let left = &left;
                pool.in_place_scope(|s| {
                    s.spawn(move |_| {
                        // Set even when `there` panics, or the caller would spin on.
                        let _left = SetOnDrop(left);
                        let _share = Share::begin(self);
                        there();
                    });
                    here();
                    // A helper of this pool waits in rayon's way, running jobs, since
                    // `there` may be in its own queue.
                    if pool.current_thread_index().is_none() {
                        spin_until(left);
                    }
                })
            }
        }
    }

    /// `f(k, item)` for every item: the first on the calling thread, the others on
    /// the helpers; in order without helpers. Returns when all are done; the
    /// calling thread spins while it waits (see `spin_until`).
    pub fn each<T: Send>(&self, items: impl IntoIterator<Item = T>, f: impl Fn(usize, T) + Sync) {
        let mut items = items.into_iter().enumerate();
        match &self.pool {
            None => items.for_each(|(k, item)| f(k, item)),
            Some(pool) => {
                let Some((k0, first)) = items.next() else {
                    return;
                };
                self.splits.fetch_add(1, Ordering::Relaxed);
                let running = AtomicUsize::new(0);
                let running = &running;
                pool.in_place_scope(|s| {
                    let f = &f;
                    for (k, item) in items {
                        running.fetch_add(1, Ordering::Relaxed);
                        s.spawn(move |_| {
                            let _done = CountOnDrop(running);
                            let _share = Share::begin(self);
                            f(k, item)
                        });
                    }
                    f(k0, first);
                    let mut spins = 0u32;
                    while pool.current_thread_index().is_none()
                        && running.load(Ordering::Acquire) > 0
                    {
                        spin_once(&mut spins);
                    }
                })
            }
        }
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
/// inside another share's wait (a helper that makes the next frame's jets and
/// takes a share of this one's search) leaves it to the outer one, which has
/// work of its own to go back to.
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

/// Spins until `flag` is set, giving the core away now and then in case the
/// thread that sets it waits for one.
///
/// Waits in a frame are microseconds (a few points' searches, a level of the
/// jets), and waking from a sleep takes 10–20 µs in a virtual machine: sleeping
/// made a frame split over two threads slower than one thread.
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
}

/// The offered share, its lifetime erased: [`Door::offering`] does not return
/// before every thread that entered has left.
struct Offer(*const (dyn Fn() + Sync + 'static));

// SAFETY: the pointee is `Sync` and outlives every use (see `Door::offering`).
unsafe impl Send for Offer {}

impl Door {
    /// `body` here while `share` is on offer to others; returns once no other thread
    /// is inside `share` (even when `body` panics). `share` may run any number of
    /// times, on any thread, during `body`: it takes what is left of the work.
    pub(crate) fn offering<R>(&self, share: &(dyn Fn() + Sync), body: impl FnOnce() -> R) -> R {
        let share: *const (dyn Fn() + Sync + '_) = share;
        // SAFETY: only the lifetime changes; `Close` below keeps the pointer from
        // outliving this call.
        let share: *const (dyn Fn() + Sync + 'static) = unsafe { std::mem::transmute(share) };
        *self.offer.lock().unwrap_or_else(|p| p.into_inner()) = Some(Offer(share));
        self.open.store(true, Ordering::Release);
        let _close = Close(self);
        body()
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
        unsafe { (*share)() };
        true
    }
}

/// Closes a door when dropped: no new thread enters, and it waits for those inside.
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

    /// A helper that splits its own job again waits in rayon's way (its second
    /// half may be in its own queue), not spinning forever; a helper kept warm
    /// takes the next split.
    #[test]
    fn a_helper_may_split_again_and_warm_helpers_take_the_next_split() {
        let w = Workers::new(2).unwrap();
        let ran = AtomicUsize::new(0);
        let one = || {
            ran.fetch_add(1, Ordering::Relaxed);
        };
        w.both(one, || w.both(one, || w.each(0..3, |_, _| one())));
        assert_eq!(ran.load(Ordering::Relaxed), 5);
        let here = std::thread::current().id();
        for _ in 0..3 {
            let away = AtomicUsize::new(0);
            w.each(0..2, |k, _| {
                if k == 1 && std::thread::current().id() != here {
                    away.fetch_add(1, Ordering::Relaxed);
                }
            });
            assert_eq!(away.load(Ordering::Relaxed), 1);
        }
    }

    /// Every helper's share of a split ends by keeping it warm, but one run inside
    /// another share's wait (frames ahead: the helper's share of the search, taken
    /// while it makes the next frame's jets) leaves that to the outer share.
    #[test]
    fn a_share_keeps_its_helper_warm_unless_it_ran_inside_another() {
        let w = Workers::new(2).unwrap();
        let warmed = || w.warmed.load(Ordering::Relaxed);
        w.both(|| {}, || {});
        assert_eq!(warmed(), 1);
        // The caller's item and two helper shares.
        w.each(0..3, |_, _| {});
        assert_eq!(warmed(), 3);
        let done = AtomicBool::new(false);
        let inner = AtomicUsize::new(0);
        w.both(
            || {
                w.both(
                    || {},
                    || {
                        inner.fetch_add(1, Ordering::Relaxed);
                    },
                );
                done.store(true, Ordering::Release);
            },
            || work_until(&done, &Door::default(), || false),
        );
        assert_eq!(inner.load(Ordering::Relaxed), 1);
        assert_eq!(
            warmed(),
            4,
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
