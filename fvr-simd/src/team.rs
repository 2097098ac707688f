//! The worker team: the calling thread plus `threads - 1` scoped threads per parallel region.
//!
//! Each region (a prepare pass, or one whole view: its two phases are joined by a barrier
//! inside one region) spawns its helper threads with `std::thread::scope`, which lets them borrow
//! the spectrum, the blocks and the image safely. The calling thread always takes the first
//! share, so one thread means no spawn and no synchronisation at all. A view's slice columns
//! are cut into fixed blocks that the threads claim one at a time (`render`'s
//! `BLOCK_VECTORS`); everything else is shared out by index. No output element depends on
//! which thread computed it: results are bitwise independent of the schedule and of the thread
//! count.
//!
//! Why not a persistent pool: a rayon pool was measured first (`benches/fft_compare.rs`, group
//! `threads`: 7.6 µs per fork/join against 26.6 µs to spawn a scoped thread), but on this
//! 2-core machine shared with other sessions its parked worker, once woken, waited behind the
//! waking thread for about a millisecond and the two shares of a view ran one after the other
//! (`examples/teamtest.rs`; two-thread views took as long as one-thread views). A freshly
//! spawned thread is placed on the idler core at once; at one spawn per view (the barrier
//! replaces the second fork/join) its cost is ~2-3% of a 1 ms view.

/// A fixed team of threads.
pub struct Team {
    threads: usize,
}

impl Team {
    /// A team of `threads` (0: one per available core).
    pub fn new(threads: usize) -> Team {
        let threads = if threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            threads
        };
        Team { threads }
    }

    /// Threads in the team (shares of work per parallel region).
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Runs `f(i, item)` for every item (at most [`Team::threads`] of them), item 0 on the
    /// calling thread and the others on scoped threads, and returns when all are done.
    pub fn run<T: Send>(&self, items: impl IntoIterator<Item = T>, f: impl Fn(usize, T) + Sync) {
        let mut items = items.into_iter().enumerate();
        if self.threads == 1 {
            items.for_each(|(i, item)| f(i, item));
            return;
        }
        std::thread::scope(|s| {
            let f = &f;
            let first = items.next();
            for (i, item) in items {
                s.spawn(move || f(i, item));
            }
            if let Some((i, item)) = first {
                f(i, item);
            }
        });
    }
}

/// The half-open range of share `i` of `n` items split into `parts` nearly equal parts.
pub fn share(n: usize, parts: usize, i: usize) -> std::ops::Range<usize> {
    let parts = parts.max(1);
    (n * i / parts)..(n * (i + 1) / parts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn every_item_runs_once() {
        for threads in [1, 2, 3] {
            let team = Team::new(threads);
            let hits: Vec<AtomicUsize> = (0..threads).map(|_| AtomicUsize::new(0)).collect();
            team.run(0..threads, |i, item| {
                assert_eq!(i, item);
                hits[item].fetch_add(1, Ordering::Relaxed);
            });
            assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == 1));
        }
        let covered: usize = (0..3).map(|i| share(10, 3, i).len()).sum();
        assert_eq!(covered, 10);
    }
}
