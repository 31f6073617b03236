//! A periodic tick with sub-millisecond precision for the real-time loop. tokio's timers work at
//! millisecond granularity (its wheel, and `epoll_wait`'s timeout), so a 1 kHz `interval`
//! fires with up to a period of jitter and sometimes twice in a row, which counts as missed
//! cycles. A plain thread sleeping to absolute deadlines (with the kernel's timer slack cut to
//! 1 µs on Linux) hands each tick to the async loop through a channel instead.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tokio::sync::mpsc;

/// The ticking thread; stops when dropped.
pub struct Ticker {
    rx: mpsc::Receiver<Instant>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Ticker {
    /// Ticks every `period` from now on. A tick the loop has not taken yet is not queued twice:
    /// a late loop skips ticks rather than running a burst of them.
    pub fn start(period: Duration) -> std::io::Result<Ticker> {
        let (tx, rx) = mpsc::channel(1);
        let stop = Arc::new(AtomicBool::new(false));
        let stop2 = stop.clone();
        let thread = std::thread::Builder::new()
            .name("rt-ticker".into())
            .spawn(move || {
                reduce_timer_slack();
                let mut next = Instant::now() + period;
                while !stop2.load(Ordering::Relaxed) {
                    let now = Instant::now();
                    if next > now {
                        std::thread::sleep(next - now);
                    }
                    if tx.try_send(next).is_err() && tx.is_closed() {
                        break;
                    }
                    next += period;
                    // Far behind (the machine stalled): start the schedule again from now.
                    let now = Instant::now();
                    if now > next + period {
                        next = now + period;
                    }
                }
            })?;
        Ok(Ticker {
            rx,
            stop,
            thread: Some(thread),
        })
    }

    /// The next tick (its scheduled time).
    pub async fn tick(&mut self) -> Instant {
        // The sender lives as long as the thread, which lives as long as `self`.
        self.rx.recv().await.unwrap_or_else(Instant::now)
    }
}

impl Drop for Ticker {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        self.rx.close();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(target_os = "linux")]
fn reduce_timer_slack() {
    // SAFETY: prctl(PR_SET_TIMERSLACK) takes an integer and changes only this thread's slack.
    unsafe {
        libc::prctl(libc::PR_SET_TIMERSLACK, 1000 as libc::c_ulong, 0, 0, 0);
    }
}

#[cfg(not(target_os = "linux"))]
fn reduce_timer_slack() {}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn ticks_keep_the_schedule() {
        let period = Duration::from_millis(2);
        let mut t = Ticker::start(period).unwrap();
        let mut prev = t.tick().await;
        for _ in 0..20 {
            let next = t.tick().await;
            // Scheduled times, not wake-up times: the next tick is one period after the last
            // (to rounding), or, after a stall of more than a period (a loaded machine), the
            // schedule starts again from then: never a burst of late ticks closer than a
            // period.
            let d = (next - prev).as_secs_f64() / period.as_secs_f64();
            assert!(d > 1.0 - 1e-6, "ticks {d} periods apart");
            assert!(
                d >= 2.0 - 1e-6 || (d - 1.0).abs() < 1e-6,
                "off the schedule: {d}"
            );
            prev = next;
        }
        drop(t); // joins the thread
    }
}
