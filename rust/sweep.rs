//! Sweeps of limit cycles over (stroke amplitude α0, γ) in parallel with rayon: the
//! efficiency map of the paper's Fig. 4. Points are independent and each is computed by the
//! same code whatever the thread count, so results are bit-for-bit reproducible.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use rayon::prelude::*;

use crate::error::Error;
use crate::limit_cycle::{limit_cycle, CycleOptions, LimitCycle};
use crate::model::{Kinematics, Swimmer};
use crate::stroke::Stroke;

/// A family of strokes over one amplitude α0.
#[derive(Debug, Clone, PartialEq)]
pub enum StrokeFamily {
    /// The paper's α(t) = α0/2 · (1 + sin t).
    Sinusoid,
    /// α(t) = α0 · g(t) / max g for a Fourier shape g ≥ 0 (`StrokeFamily::fourier_shape`): the
    /// stroke's largest hinge angle is α0, as for the sinusoid.
    FourierShape { shape: Stroke },
}

impl StrokeFamily {
    /// The family of the Fourier shape g = c0 + Σ (a_k cos kt + b_k sin kt), a valid stroke
    /// with a positive largest angle (its extremes are found once, here).
    pub fn fourier_shape(c0: f64, a: Vec<f64>, b: Vec<f64>) -> Result<Self, Error> {
        let shape = Stroke::fourier(c0, a, b)?;
        let (_, hi) = shape.range();
        if !(hi > 0.0) {
            return Err(Error::invalid("stroke", "a shape with a positive largest angle", hi));
        }
        Ok(StrokeFamily::FourierShape { shape })
    }

    pub fn member(&self, alpha0: f64) -> Result<Stroke, Error> {
        match self {
            StrokeFamily::Sinusoid => Stroke::sinusoid(alpha0),
            StrokeFamily::FourierShape { shape } => {
                crate::stroke::check_alpha0(alpha0)?;
                shape.scaled(alpha0 / shape.range().1)
            }
        }
    }
}

/// Everything a sweep needs besides its points.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSettings {
    pub family: StrokeFamily,
    pub drag_ratio: f64,
    pub kinematics: Kinematics,
    pub cycle: CycleOptions,
}

/// One point's limit cycle, or why it could not be set up.
pub fn point(settings: &SweepSettings, alpha0: f64, gamma: f64) -> Result<LimitCycle, Error> {
    let swimmer = Swimmer::new(gamma, settings.drag_ratio)?.with_kinematics(settings.kinematics);
    let stroke = settings.family.member(alpha0)?;
    Ok(limit_cycle(&swimmer, &stroke, &settings.cycle))
}

/// Progress and cancellation shared between the workers and whoever watches them.
#[derive(Debug, Default)]
pub struct Progress {
    pub done: AtomicUsize,
    pub cancel: AtomicBool,
}

/// Cores this process has lent to other work for a while (`LentCores`): while n of its c cores
/// are lent, a sweep on k workers computes at most min(k, max(1, c − n)) chunks at once, and
/// the rest of its workers wait, so that work (e.g. a figure being prepared on the
/// interpreter's thread) has a core to itself; a sweep that leaves n cores free is not held
/// back. Which worker computes a point never changes the point's bits.
static LENT: AtomicU64 = AtomicU64::new(0);

/// (lending process, cores lent) packed in `LENT`'s 64 bits. A child forked while cores were
/// lent starts from none: its lenders did not survive the fork to give them back.
fn unpack(v: u64) -> (u32, usize) {
    ((v >> 32) as u32, (v & 0xffff_ffff) as usize)
}

/// Changes the cores this process has lent by `change(now)` (what another process lent counts
/// as none).
fn lend(change: impl Fn(usize) -> usize) {
    let me = std::process::id();
    let _ = LENT.fetch_update(Ordering::AcqRel, Ordering::Acquire, |v| {
        let (pid, n) = unpack(v);
        let n = change(if pid == me { n } else { 0 }).min(u32::MAX as usize);
        Some(((me as u64) << 32) | n as u64)
    });
}

/// `n` cores lent to other work of this process while the value lives (see `LENT`).
#[derive(Debug)]
pub struct LentCores {
    cores: usize,
    pid: u32,
}

impl LentCores {
    pub fn new(cores: usize) -> Self {
        lend(|n| n.saturating_add(cores));
        LentCores { cores, pid: std::process::id() }
    }
}

impl Drop for LentCores {
    fn drop(&mut self) {
        if self.pid == std::process::id() {
            lend(|n| n.saturating_sub(self.cores));
        }
    }
}

/// How many cores this process has lent now.
pub fn lent_cores() -> usize {
    let (pid, n) = unpack(LENT.load(Ordering::Acquire));
    if n > 0 && pid == std::process::id() {
        n
    } else {
        0
    }
}

/// The cores this process may run on (1 where that cannot be told).
fn available_cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// How often a worker held back by lent cores looks again (a chunk takes about 0.5 ms).
const LENT_POLL: std::time::Duration = std::time::Duration::from_millis(2);

/// How many chunks a sweep on `workers` computes at once while `lent` of this process's
/// `cores` are lent: min(workers, max(1, cores − lent)).
fn chunks_at_once(workers: usize, cores: usize, lent: usize) -> usize {
    workers.min(cores.saturating_sub(lent).max(1))
}

/// A place among a sweep's chunks computed at once, given back when dropped.
struct Admitted<'a>(&'a AtomicUsize);

impl Drop for Admitted<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::AcqRel);
    }
}

/// Waits until fewer than min(workers, max(1, cores − lent cores)) chunks are being computed,
/// then takes a place; None if the sweep is cancelled meanwhile. `cores` is looked up only
/// while cores are lent, once a sweep.
fn admitted<'a>(
    running: &'a AtomicUsize,
    workers: usize,
    cores: &std::sync::OnceLock<usize>,
    progress: &Progress,
) -> Option<Admitted<'a>> {
    loop {
        let cap = match lent_cores() {
            0 => workers,
            lent => chunks_at_once(workers, *cores.get_or_init(available_cores), lent),
        };
        let now = running.load(Ordering::Acquire);
        if now < cap && running.compare_exchange_weak(now, now + 1, Ordering::AcqRel, Ordering::Relaxed).is_ok() {
            return Some(Admitted(running));
        }
        if progress.cancel.load(Ordering::Relaxed) {
            return None;
        }
        if now >= cap {
            std::thread::sleep(LENT_POLL);
        }
    }
}

/// Computes the points (α0_i, γ_i) in chunks of `chunk` on the current rayon pool; calls
/// `on_chunk(start, results)` from the worker as each chunk finishes. Stops early (returning
/// `Error::Interrupted`) once `progress.cancel` is set; chunks handed out so far are kept.
pub fn sweep<F>(
    settings: &SweepSettings,
    points: &[(f64, f64)],
    chunk: usize,
    progress: &Progress,
    on_chunk: F,
) -> Result<Vec<LimitCycle>, Error>
where
    F: Fn(usize, &[LimitCycle]) + Sync,
{
    // Validate everything before any work starts: bad input raises, it is not a point status.
    for &(a0, g) in points {
        Swimmer::new(g, settings.drag_ratio)?;
        settings.family.member(a0)?;
    }
    let chunk = chunk.max(1);
    let (running, workers, cores) = (AtomicUsize::new(0), rayon::current_num_threads(), std::sync::OnceLock::new());
    let results: Vec<Option<Vec<LimitCycle>>> = points
        .par_chunks(chunk)
        .enumerate()
        .map(|(ci, pts)| {
            let _place = admitted(&running, workers, &cores, progress)?;
            let mut out = Vec::with_capacity(pts.len());
            for &(a0, g) in pts {
                if progress.cancel.load(Ordering::Relaxed) {
                    return None;
                }
                out.push(point(settings, a0, g).expect("validated above"));
            }
            progress.done.fetch_add(pts.len(), Ordering::Relaxed);
            on_chunk(ci * chunk, &out);
            Some(out)
        })
        .collect();
    if progress.cancel.load(Ordering::Relaxed) {
        return Err(Error::Interrupted);
    }
    Ok(results.into_iter().flatten().flatten().collect())
}

/// Runs `f` on a rayon pool of exactly `threads` threads (`None`: every core). Never rayon's
/// global pool: this process's pools are kept by thread count (`pool`), so that their threads,
/// and the solvers' buffers and FFT plans those threads keep, serve the next call too (a new
/// pool cost a one-point map 25-40 µs of its 100-170), and a process forked after a sweep (e.g. a
/// `ProcessPoolExecutor` worker) builds its own instead of using one whose threads it lacks.
pub fn with_threads<R: Send>(threads: Option<usize>, f: impl FnOnce() -> R + Send) -> Result<R, Error> {
    match threads.unwrap_or_else(available_cores) {
        0 => Err(Error::invalid("threads", "None or an integer >= 1", 0)),
        n => Ok(pool(n)?.install(f)),
    }
}

/// The pools kept: (process id, threads, pool), the most recently used last.
static POOLS: Mutex<Vec<(u32, usize, Arc<rayon::ThreadPool>)>> = Mutex::new(Vec::new());
/// How many thread counts keep a pool.
const POOLS_KEPT: usize = 4;

/// This process's pool of `n` threads, built on first use. Pools inherited through a fork
/// are leaked, never used nor dropped (their threads did not survive the fork, and the locks
/// they held may never be released). Where the list is locked (another thread is at it, or a
/// fork caught it locked, which would be forever) the call gets a pool of its own.
fn pool(n: usize) -> Result<Arc<rayon::ThreadPool>, Error> {
    let build = || {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map(Arc::new)
            .map_err(|e| Error::invalid("threads", "a number of threads the system can start", e))
    };
    let pid = std::process::id();
    let mut pools = match POOLS.try_lock() {
        Ok(p) => p,
        Err(std::sync::TryLockError::Poisoned(e)) => e.into_inner(),
        Err(std::sync::TryLockError::WouldBlock) => return build(),
    };
    if pools.iter().any(|p| p.0 != pid) {
        for inherited in pools.drain(..) {
            std::mem::forget(inherited);
        }
    }
    if let Some(i) = pools.iter().position(|p| p.1 == n) {
        let kept = pools.remove(i);
        let pool = kept.2.clone();
        pools.push(kept);
        return Ok(pool);
    }
    let pool = build()?;
    if pools.len() == POOLS_KEPT {
        pools.remove(0);
    }
    pools.push((pid, n, pool.clone()));
    Ok(pool)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's sinusoids and swimmer, the default options.
    fn paper_sinusoids() -> SweepSettings {
        SweepSettings {
            family: StrokeFamily::Sinusoid,
            drag_ratio: 0.5,
            kinematics: Kinematics::ClosedForm,
            cycle: CycleOptions::default(),
        }
    }

    #[test]
    fn thread_count_does_not_change_results() {
        let s = paper_sinusoids();
        let pts: Vec<(f64, f64)> = (0..24).map(|i| (0.3 + 0.24 * i as f64, 0.1 * 1.2f64.powi(i))).collect();
        let p = Progress::default();
        let one = with_threads(Some(1), || sweep(&s, &pts, 5, &p, |_, _| {})).unwrap().unwrap();
        let two = with_threads(Some(2), || sweep(&s, &pts, 3, &Progress::default(), |_, _| {})).unwrap().unwrap();
        assert_eq!(p.done.load(Ordering::Relaxed), 24);
        assert_eq!(one, two);
        for (c, &(a0, g)) in one.iter().zip(&pts) {
            assert_eq!(*c, point(&s, a0, g).unwrap());
        }
    }

    #[test]
    fn lent_cores_hold_workers_back_and_change_nothing() {
        use std::sync::atomic::Ordering::SeqCst;
        let s = paper_sinusoids();
        let pts: Vec<(f64, f64)> = (0..12).map(|i| (0.3 + 0.4 * i as f64, 0.2 * 1.3f64.powi(i))).collect();
        // The most chunks at once on 3 workers, each held 2 ms after it is computed, or (`meet`)
        // until a second one is held too (5 s at most: a busy machine may start it late).
        let at_once = |pts: &[(f64, f64)], meet: bool| {
            let (now, most) = (AtomicUsize::new(0), AtomicUsize::new(0));
            let out = with_threads(Some(3), || {
                sweep(&s, pts, 1, &Progress::default(), |_, _| {
                    most.fetch_max(now.fetch_add(1, SeqCst) + 1, SeqCst);
                    let began = std::time::Instant::now();
                    std::thread::sleep(std::time::Duration::from_millis(2));
                    while meet && most.load(SeqCst) < 2 && began.elapsed().as_secs() < 5 {
                        std::thread::sleep(std::time::Duration::from_micros(100));
                    }
                    now.fetch_sub(1, SeqCst);
                })
            });
            (out.unwrap().unwrap(), most.load(SeqCst))
        };
        let (free, most_free) = at_once(&pts, true);
        assert!(most_free >= 2, "{most_free}");
        let cores = available_cores();
        for lend in [cores - 1, cores + 4] {
            let lent = LentCores::new(lend); // at most one core left to the sweep: one chunk at a time
            let (held, most) = at_once(&pts, false);
            drop(lent);
            assert_eq!(most, 1);
            assert_eq!(held, free);
        }
        assert_eq!(lent_cores(), 0);
    }

    #[test]
    fn a_sweep_gives_up_only_the_cores_it_would_take() {
        assert_eq!(chunks_at_once(3, 2, 1), 1);
        assert_eq!(chunks_at_once(8, 8, 1), 7);
        assert_eq!(chunks_at_once(2, 8, 1), 2); // 6 cores free already: not held back
        assert_eq!(chunks_at_once(4, 8, 5), 3);
        assert_eq!(chunks_at_once(3, 2, 7), 1); // never none
    }

    #[test]
    fn pools_are_kept_by_thread_count() {
        // A call that finds the list locked (another test at it) gets a pool of its own, so
        // the kept one is asked for until two calls in a row find it.
        let kept = (0..1000).any(|_| {
            let (a, b) = (pool(3).unwrap(), pool(3).unwrap());
            assert_eq!(a.current_num_threads(), 3);
            Arc::ptr_eq(&a, &b) || {
                std::thread::sleep(std::time::Duration::from_millis(1));
                false
            }
        });
        assert!(kept);
        for n in 1..=POOLS_KEPT + 2 {
            assert_eq!(with_threads(Some(n), rayon::current_num_threads).unwrap(), n);
        }
        assert!(POOLS.lock().unwrap().len() <= POOLS_KEPT);
        assert!(with_threads(Some(0), || ()).is_err());
    }

    #[test]
    fn cancel_stops_the_sweep() {
        let s = paper_sinusoids();
        let pts = vec![(2.0, 1.0); 50];
        let p = Progress::default();
        p.cancel.store(true, Ordering::Relaxed);
        assert_eq!(sweep(&s, &pts, 4, &p, |_, _| {}), Err(Error::Interrupted));
    }
}
