//! Whether the arm is at rest, for a tare: the drift of the measured positions over the last
//! `window_s`.
//!
//! A mean speed over a short window cannot tell a slow creep from encoder noise: the paper's
//! noise (±0.08°, held 0.1 s) moves the reading by up to 2.8 mrad at each new draw, and the
//! controller, chasing it, moves the arm itself by up to 12 mrad about its pose (joint 3 of the
//! paper's arm), which over 0.2 s reads as tens of mrad/s; while a frictional plant creeping at
//! 7 mrad/s has not stopped (a tare then drifts away at 0.15 N/s: docs/compensation.md). So
//! rest is judged on the least-squares slope of the positions over a longer window: a jitter
//! about a pose averages out of it, a creep does not.
//!
//! The positions are kept every `window_s / SLOTS` in a ring allocated once; nothing allocates
//! per cycle.

/// Samples per window: 64 gives 16 ms between samples at the default 1 s.
const SLOTS: usize = 64;

/// Stamps are compared with this slack (s), below a stamp's nanosecond.
const TOLERANCE_S: f64 = 1e-10;

/// θ̂ over the last window, decimated.
#[derive(Clone, Debug)]
pub struct RestWindow {
    window_s: f64,
    period_s: f64,
    n: usize,
    /// `SLOTS + 1` samples of `n` positions, a ring: so that once full the oldest is a whole
    /// window old.
    q: Vec<f64>,
    t: Vec<f64>,
    /// Index of the next write, and how many samples are held.
    head: usize,
    len: usize,
}

/// The joint that drifted fastest over the window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drift {
    /// Index in the positions given to [`RestWindow::push`].
    pub joint: usize,
    /// Its mean speed over the window (rad/s, or m/s).
    pub speed: f64,
}

impl RestWindow {
    /// A window of `window_s` (> 0) over `n` positions.
    pub fn new(n: usize, window_s: f64) -> RestWindow {
        RestWindow {
            window_s,
            period_s: window_s / SLOTS as f64,
            n,
            q: vec![0.0; (SLOTS + 1) * n],
            t: vec![f64::NEG_INFINITY; SLOTS + 1],
            head: 0,
            len: 0,
        }
    }

    pub fn window_s(&self) -> f64 {
        self.window_s
    }

    /// Forget everything (a restart of the observers, an invalid estimate).
    pub fn clear(&mut self) {
        self.len = 0;
    }

    fn newest(&self) -> Option<usize> {
        (self.len > 0).then(|| (self.head + SLOTS) % (SLOTS + 1))
    }

    fn oldest(&self) -> Option<usize> {
        (self.len > 0).then(|| (self.head + SLOTS + 1 - self.len) % (SLOTS + 1))
    }

    /// The positions at `t`; kept if a period has passed since the last kept sample. Stamps
    /// going back start the window over. `q` must hold the `n` positions.
    pub fn push(&mut self, t: f64, q: &[f64]) {
        if let Some(i) = self.newest() {
            let last = self.t[i];
            if t < last {
                self.clear();
            } else if t - last < self.period_s - TOLERANCE_S {
                return;
            }
        }
        let h = self.head;
        self.q[h * self.n..(h + 1) * self.n].copy_from_slice(&q[..self.n]);
        self.t[h] = t;
        self.head = (h + 1) % (SLOTS + 1);
        self.len = (self.len + 1).min(SLOTS + 1);
    }

    /// Whether the samples reach back a whole window from `t`.
    pub fn covers(&self, t: f64) -> bool {
        self.covers_for(t, self.window_s)
    }

    /// Whether the samples reach back `span_s` from `t`.
    pub fn covers_for(&self, t: f64, span_s: f64) -> bool {
        self.oldest()
            .is_some_and(|i| self.t[i] <= t - span_s + self.period_s + TOLERANCE_S)
    }

    /// Per joint, the mean speed over the last window before `t`: the least-squares slope of
    /// its samples (the minimum-variance estimate of a drift under white noise; a noise that
    /// only jitters about a pose averages out, a creep does not). The joint with the largest
    /// `|speed|`, or None if fewer than two samples are held.
    pub fn largest_speed(&self, t: f64) -> Option<Drift> {
        let held = (0..self.len)
            .map(|k| (self.head + SLOTS - k) % (SLOTS + 1))
            .take_while(|&i| self.t[i] >= t - self.window_s - TOLERANCE_S);
        let (mut count, mut t_mean) = (0usize, 0.0);
        for i in held.clone() {
            count += 1;
            t_mean += (self.t[i] - t_mean) / count as f64;
        }
        if count < 2 {
            return None;
        }
        let stt: f64 = held.clone().map(|i| (self.t[i] - t_mean).powi(2)).sum();
        if stt <= 0.0 {
            return None;
        }
        let mut best: Option<Drift> = None;
        for j in 0..self.n {
            let q_mean = held.clone().map(|i| self.q[i * self.n + j]).sum::<f64>() / count as f64;
            let stq: f64 = held
                .clone()
                .map(|i| (self.t[i] - t_mean) * (self.q[i * self.n + j] - q_mean))
                .sum();
            let speed = stq / stt;
            if best.is_none_or(|b| speed.abs() > b.speed.abs()) {
                best = Some(Drift { joint: j, speed });
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn covers_a_window_and_finds_the_joint_that_creeps() {
        let mut w = RestWindow::new(2, 1.0);
        // 1 kHz for 1.5 s: joint 0 still, joint 1 creeping at 7 mrad/s.
        for k in 0..=1500 {
            let t = k as f64 * 1e-3;
            w.push(t, &[0.3, 0.007 * t]);
            if k == 900 {
                assert!(!w.covers(t), "0.9 s held, the window is 1 s");
            }
        }
        assert!(w.covers(1.5));
        let d = w.largest_speed(1.5).unwrap();
        assert_eq!(d.joint, 1);
        assert!((d.speed - 0.007).abs() < 1e-12, "{d:?}");
    }

    #[test]
    fn a_jitter_about_a_pose_averages_out_and_older_motion_is_forgotten() {
        // Moved 0.5 rad until t = 1 s, then a ±10 mrad square wave of period 0.2 s.
        let q = |k: usize| {
            let t = k as f64 * 1e-3;
            if t < 1.0 {
                0.5 * t
            } else {
                0.5 + 0.01
                    * if (k / 100).is_multiple_of(2) {
                        1.0
                    } else {
                        -1.0
                    }
            }
        };
        let until = |end: usize| {
            let mut w = RestWindow::new(1, 2.0);
            for k in 0..=end {
                w.push(k as f64 * 1e-3, &[q(k)]);
            }
            w.largest_speed(end as f64 * 1e-3).unwrap()
        };
        let d = until(3000);
        assert!(d.speed.abs() < 0.003, "{d:?}");
        // A window that still reaches into the motion sees it.
        let d = until(2500);
        assert!(d.speed > 0.01, "{d:?}");
    }

    #[test]
    fn stamps_going_back_and_clear_start_over() {
        let mut w = RestWindow::new(1, 0.5);
        for k in 0..=600 {
            w.push(k as f64 * 1e-3, &[0.0]);
        }
        assert!(w.covers(0.6));
        w.push(0.1, &[0.0]);
        assert!(!w.covers(0.1) && !w.covers(0.5));
        assert!(w.covers(0.6), "a window from the sample at 0.1 s on");
        assert!(w.largest_speed(0.1).is_none(), "one sample");
        w.clear();
        assert!(w.largest_speed(0.6).is_none());
    }
}
