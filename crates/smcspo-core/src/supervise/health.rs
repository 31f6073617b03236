//! Health of the controller and of the simulator's loop, as the statuses of a diagnostics
//! report (what `diagnostic_msgs/DiagnosticArray` carries; the nodes publish it on
//! `/diagnostics` once a second). The accumulators take one call per cycle and allocate
//! nothing there; a report (allocating, once a second) closes a window and starts the next.
//!
//! Levels as `diagnostic_msgs/DiagnosticStatus`: OK, WARN, ERROR, STALE.

use super::{LoopStats, Supervisor};
use crate::control::{ControlOutput, Mode};
use crate::model::{self, ChainData, Model};
use crate::supervise::Histogram;

/// `diagnostic_msgs/DiagnosticStatus` levels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    Ok = 0,
    Warn = 1,
    Error = 2,
    Stale = 3,
}

/// One status of a report.
#[derive(Clone, Debug, PartialEq)]
pub struct Status {
    /// `<node>: <what>`, as the diagnostic aggregator groups them.
    pub name: String,
    pub level: Level,
    pub message: String,
    pub values: Vec<(String, String)>,
}

/// Above this condition number of an arm's Jacobian (its resolvable rows) the wrench estimate
/// is reported as unreliable: a small external torque error becomes a large force error near
/// a singularity, and `WrenchStamped` has no covariance to say so.
pub const JACOBIAN_CONDITION_WARN: f64 = 100.0;

/// The controller's health over a window.
pub struct ControllerHealth {
    node: String,
    model: Model,
    data: Vec<ChainData>,
    limits: Vec<f64>,
    /// Resolvable wrench components per arm (their count: the rank J has away from
    /// singularities).
    ranks: Vec<usize>,
    compute: Histogram,
    cycles: u64,
    saturated: u64,
    first_stamp: Option<f64>,
    last_stamp: f64,
    gaps: u64,
    nominal_dt: Option<f64>,
    window_start: Option<f64>,
}

fn kv(k: &str, v: impl ToString) -> (String, String) {
    (k.to_string(), v.to_string())
}

impl ControllerHealth {
    /// For node `node` (the status names' prefix) controlling `model`.
    pub fn new(node: &str, model: &Model) -> ControllerHealth {
        let mut ranks = Vec::new();
        let q0 = vec![0.0; model.nv()];
        let mut o = 0;
        for c in &model.chains {
            let a = &q0[o..o + c.nv()];
            let b: Vec<f64> = a.iter().map(|x| x + 0.3).collect();
            ranks.push(
                crate::control::wrench::observable_axes(c, &[a, &b])
                    .0
                    .iter()
                    .filter(|x| **x)
                    .count()
                    .min(c.nv()),
            );
            o += c.nv();
        }
        ControllerHealth {
            node: node.to_string(),
            data: model.chains.iter().map(ChainData::new).collect(),
            limits: model
                .chains
                .iter()
                .flat_map(|c| c.joints.iter().map(|j| j.limits.effort))
                .collect(),
            model: model.clone(),
            ranks,
            compute: Histogram::default(),
            cycles: 0,
            saturated: 0,
            first_stamp: None,
            last_stamp: 0.0,
            gaps: 0,
            nominal_dt: None,
            window_start: None,
        }
    }

    /// A control cycle that took `compute_s` of the node's clock, for a measurement at `stamp`.
    pub fn on_cycle(&mut self, stamp: f64, compute_s: f64, out: &ControlOutput) {
        self.compute.add(compute_s);
        self.cycles += 1;
        if out
            .effort
            .iter()
            .zip(&self.limits)
            .any(|(e, l)| e.abs() >= *l)
        {
            self.saturated += 1;
        }
        if let Some(first) = self.first_stamp {
            let dt = stamp - self.last_stamp;
            // The input's period: the smallest step seen (a gap is more than twice it).
            let nominal = self.nominal_dt.map_or(dt, |n: f64| n.min(dt));
            if dt > 0.0 {
                self.nominal_dt = Some(nominal.max(1e-6));
            }
            if self.nominal_dt.is_some_and(|n| dt > 2.0 * n) && stamp > first {
                self.gaps += 1;
            }
        } else {
            self.first_stamp = Some(stamp);
        }
        self.last_stamp = stamp;
    }

    /// The report at `now` (the node's clock, s), closing the window.
    pub fn report(&mut self, now: f64, sup: &Supervisor) -> Vec<Status> {
        let window = now - self.window_start.unwrap_or(now);
        self.window_start = Some(now);
        let name = |what: &str| format!("{}: {what}", self.node);
        let counters = sup.counters();
        let ctl = sup.controller();
        let out = ctl.output();
        let observe = ctl.mode() == Mode::Observe;
        let rate = if window > 0.0 {
            self.cycles as f64 / window
        } else {
            0.0
        };
        let mut input = Status {
            name: name("input"),
            level: Level::Ok,
            message: format!("joint_states at {rate:.0} Hz"),
            values: vec![
                kv("rate_hz", format!("{rate:.1}")),
                kv("gaps", self.gaps),
                kv("accepted", counters.cycles),
                kv("refused", counters.refused),
                kv("repeated", counters.repeats),
                kv("stale_periods", counters.stale_periods),
                kv("source_restarts", counters.source_restarts),
            ],
        };
        if sup.last_stamp().is_none() {
            input.level = Level::Warn;
            input.message = "waiting for joint_states".into();
        } else if sup.is_stale() {
            input.level = Level::Error;
            input.message = format!(
                "no valid joint_states for over {:.0} ms: {}",
                sup.params().state_timeout_s * 1e3,
                if observe {
                    "estimate invalid"
                } else {
                    "holding the safe command, estimate invalid"
                }
            );
        } else if self.gaps > 0 {
            input.level = Level::Warn;
            input.message = format!("joint_states at {rate:.0} Hz, {} gaps", self.gaps);
        }
        let mut estimator = Status {
            name: name("estimator"),
            level: Level::Ok,
            message: "valid".into(),
            values: vec![
                kv("mode", ctl.mode().as_str()),
                kv("estimator", ctl.params().estimator.as_str()),
                kv("decoupling", ctl.params().decoupling.as_str()),
                kv("jump_rejection", ctl.params().jump_rejection.enabled),
                kv("valid", out.estimate_valid),
                kv("observer_restarts", ctl.faults()),
            ],
        };
        if sup.last_stamp().is_none() || sup.is_stale() {
            estimator.level = Level::Stale;
            estimator.message = "no input".into();
        } else if !out.estimate_valid {
            estimator.level = Level::Warn;
            estimator.message = "warming up after a (re)start".into();
        }
        let p = |q: f64| format!("{:.1}", self.compute.quantile(q));
        let timing = Status {
            name: name("cycle"),
            level: Level::Ok,
            message: if self.cycles == 0 {
                "no cycle in the last window".into()
            } else {
                format!("compute p50 {} µs, p99 {} µs", p(0.5), p(0.99))
            },
            values: vec![
                kv("cycles", self.cycles),
                kv("compute_p50_us", p(0.5)),
                kv("compute_p99_us", p(0.99)),
                kv("compute_max_us", format!("{:.1}", self.compute.max_us())),
            ],
        };
        let mut saturation = Status {
            name: name("command"),
            level: Level::Ok,
            message: if observe {
                "observe mode: nothing commanded".into()
            } else {
                "within the effort limits".into()
            },
            values: vec![kv("saturated_cycles", self.saturated)],
        };
        if self.saturated > 0 && !observe {
            saturation.level = Level::Warn;
            saturation.message = format!(
                "{} of {} cycles at an effort limit",
                self.saturated, self.cycles
            );
        }
        let mut statuses = vec![input, estimator, timing, saturation];
        // Conditioning of each arm's Jacobian at the estimate's configuration.
        let mut o = 0;
        for ((c, d), &rank) in self
            .model
            .chains
            .iter()
            .zip(&mut self.data)
            .zip(&self.ranks)
        {
            let k = c.nv();
            let q = &out.q_hat[o..o + k];
            o += k;
            let j = model::jacobian(c, d, q).clone();
            let sv = j.singular_values();
            let mut s: Vec<f64> = sv.iter().copied().collect();
            s.sort_by(|a, b| b.total_cmp(a));
            let r = rank.max(1).min(s.len());
            let cond = if s[r - 1] > 0.0 {
                s[0] / s[r - 1]
            } else {
                f64::INFINITY
            };
            let mut st = Status {
                name: name(&format!("{}_arm wrench", c.name)),
                level: Level::Ok,
                message: format!("Jacobian condition {cond:.1}"),
                values: vec![
                    kv("jacobian_condition", format!("{cond:.3}")),
                    kv("sigma_min", format!("{:.6}", s[r - 1])),
                    kv("resolved_components", rank),
                ],
            };
            if cond.is_nan() || cond > JACOBIAN_CONDITION_WARN {
                st.level = Level::Warn;
                st.message = format!(
                    "near a singularity (Jacobian condition {cond:.0}): the wrench estimate is unreliable"
                );
            }
            statuses.push(st);
        }
        self.compute.clear();
        self.cycles = 0;
        self.saturated = 0;
        self.gaps = 0;
        statuses
    }
}

/// The simulator's real-time health over a window.
#[derive(Default)]
pub struct SimHealth {
    last: Option<(f64, LoopStats)>,
}

impl SimHealth {
    /// The report at `now` (the node's clock) from the loop's statistics since start.
    pub fn report(
        &mut self,
        node: &str,
        now: f64,
        stats: &LoopStats,
        frozen: bool,
        holding_zero: bool,
    ) -> Vec<Status> {
        let (dt, cycles, missed, sim_dt) = match &self.last {
            Some((t, s)) => (
                now - t,
                stats.cycles - s.cycles,
                stats.missed_cycles - s.missed_cycles,
                stats.sim_time_s - s.sim_time_s,
            ),
            None => (
                stats.wall_s,
                stats.cycles,
                stats.missed_cycles,
                stats.sim_time_s,
            ),
        };
        self.last = Some((now, stats.clone()));
        let rtf = if dt > 0.0 { sim_dt / dt } else { 0.0 };
        let share = if cycles > 0 {
            missed as f64 / cycles as f64
        } else {
            0.0
        };
        let mut st = Status {
            name: format!("{node}: loop"),
            level: Level::Ok,
            message: format!(
                "{} at {:.0} Hz, real-time factor {rtf:.3}, {missed} missed",
                stats.mode,
                if dt > 0.0 { cycles as f64 / dt } else { 0.0 }
            ),
            values: vec![
                kv("mode", &stats.mode),
                kv("real_time_factor", format!("{rtf:.4}")),
                kv("cycles", cycles),
                kv("missed_cycles", missed),
                kv(
                    "round_trip_p50_us",
                    format!("{:.1}", stats.round_trip_p50_us),
                ),
                kv(
                    "round_trip_p99_us",
                    format!("{:.1}", stats.round_trip_p99_us),
                ),
                kv("sim_time_s", format!("{:.3}", stats.sim_time_s)),
            ],
        };
        if frozen {
            st.level = Level::Error;
            st.message = "the state stopped being finite: frozen until ~/reset".into();
        } else if holding_zero {
            st.level = Level::Warn;
            st.message = "no effort command: applying zero".into();
        } else if share > 0.01 {
            st.level = Level::Warn;
            st.message = format!("{missed} of {cycles} cycles missed their command");
        }
        vec![st]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Controller;
    use crate::supervise::SupervisorParams;

    fn sup() -> Supervisor {
        let s = crate::scenario::setup("IV", None, None).unwrap();
        Supervisor::new(
            Controller::new(s.model, s.control).unwrap(),
            SupervisorParams::default(),
        )
    }

    #[test]
    fn levels_follow_the_input_and_the_estimate() {
        let mut s = sup();
        let mut h = ControllerHealth::new("ctl", &s.controller().model().clone());
        let r = h.report(0.0, &s);
        assert_eq!(r[0].level, Level::Warn, "{r:?}");
        assert_eq!(r[1].level, Level::Stale);
        use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
        let q = [
            -FRAC_PI_2, FRAC_PI_2, -FRAC_PI_4, -FRAC_PI_2, FRAC_PI_2, -FRAC_PI_4,
        ];
        for k in 0..200 {
            let t = k as f64 * 1e-3;
            let out = s.on_measurement(t, t, &q, None).unwrap();
            let crate::supervise::Answer::Cycle(o) = out.answer else {
                panic!()
            };
            let o = o.clone();
            h.on_cycle(t, 2e-6, &o);
        }
        let r = h.report(1.0, &s);
        assert_eq!(r[0].level, Level::Ok, "{r:?}");
        assert!(r[0].message.contains("200 Hz"), "{}", r[0].message);
        assert_eq!(r[1].level, Level::Ok, "{r:?}");
        assert_eq!(r[2].values[0], ("cycles".into(), "200".into()));
        // The paper's arm at home is far from a singularity; stretched out it is singular.
        assert_eq!(r[4].level, Level::Ok, "{r:?}");
        // Silence: the input goes stale, the levels say so.
        s.on_tick(1.5);
        let r = h.report(2.0, &s);
        assert_eq!(r[0].level, Level::Error, "{r:?}");
        assert!(r[0].message.contains("no valid joint_states"));
        assert_eq!(r[1].level, Level::Stale);
    }

    #[test]
    fn a_singular_arm_is_reported() {
        let mut s = sup();
        let mut h = ControllerHealth::new("ctl", &s.controller().model().clone());
        let q = [0.0; 6]; // every link along one line: singular
        for k in 0..3 {
            let t = k as f64 * 1e-3;
            s.on_measurement(t, t, &q, None).unwrap();
        }
        let r = h.report(1.0, &s);
        let arm = r.iter().find(|x| x.name == "ctl: left_arm wrench").unwrap();
        assert_eq!(arm.level, Level::Warn, "{arm:?}");
        assert!(
            arm.message.contains("near a singularity"),
            "{}",
            arm.message
        );
    }

    #[test]
    fn the_simulators_loop_levels() {
        let mut h = SimHealth::default();
        let mut st = LoopStats {
            mode: "realtime".into(),
            cycles: 1000,
            wall_s: 1.0,
            sim_time_s: 1.0,
            ..Default::default()
        };
        let r = h.report("sim", 1.0, &st, false, false);
        assert_eq!(r[0].level, Level::Ok, "{r:?}");
        st.cycles = 2000;
        st.missed_cycles = 50;
        st.sim_time_s = 2.0;
        let r = h.report("sim", 2.0, &st, false, false);
        assert_eq!(r[0].level, Level::Warn, "{r:?}");
        assert!(r[0].message.contains("50 of 1000"), "{}", r[0].message);
        assert_eq!(h.report("sim", 3.0, &st, false, true)[0].level, Level::Warn);
        assert_eq!(
            h.report("sim", 4.0, &st, true, false)[0].level,
            Level::Error
        );
    }
}
