//! The worker team: the calling thread plus a persistent rayon pool of `threads - 1` workers.
//!
//! A view takes about a millisecond, in two parallel phases. Spawning an OS thread per phase
//! costs tens of microseconds (measured in `benches/fft_compare.rs`, group `threads`); waking a
//! parked pool worker costs a few. The calling thread always takes the first share of the work,
//! so one thread means no pool and no synchronisation at all. Shares are fixed by index, never
//! stolen or rebalanced, so which thread computes an output element is a pure function of the
//! thread count (and no output element depends on it anyway: results are bitwise independent
//! of the schedule).

/// A fixed team of threads.
pub struct Team {
    threads: usize,
    pool: Option<rayon::ThreadPool>,
}

impl Team {
    /// A team of `threads` (0: one per available core). If the pool cannot be built the team
    /// runs everything on the calling thread.
    pub fn new(threads: usize) -> Team {
        let threads = if threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            threads
        };
        if threads == 1 {
            return Team {
                threads: 1,
                pool: None,
            };
        }
        match rayon::ThreadPoolBuilder::new()
            .num_threads(threads - 1)
            .thread_name(|i| format!("fvr-simd-{i}"))
            .build()
        {
            Ok(pool) => Team {
                threads,
                pool: Some(pool),
            },
            Err(_) => Team {
                threads: 1,
                pool: None,
            },
        }
    }

    /// Threads in the team (shares of work per parallel phase).
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Runs `f(i, item)` for every item (at most [`Team::threads`] of them), item 0 on the
    /// calling thread and the others on the pool, and returns when all are done.
    pub fn run<T: Send>(&self, items: impl IntoIterator<Item = T>, f: impl Fn(usize, T) + Sync) {
        match &self.pool {
            None => {
                for (i, item) in items.into_iter().enumerate() {
                    f(i, item);
                }
            }
            Some(pool) => pool.in_place_scope(|s| {
                let f = &f;
                let mut first = None;
                for (i, item) in items.into_iter().enumerate() {
                    if i == 0 {
                        first = Some(item);
                    } else {
                        s.spawn(move |_| f(i, item));
                    }
                }
                if let Some(item) = first {
                    f(0, item);
                }
            }),
        }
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
