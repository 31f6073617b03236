//! Simulated time: the latest `/clock` value, for nodes with `use_sim_time`.
//!
//! Why not ros2-client's own sim time: its Spinner subscribes `/clock` with
//! type `builtin_interfaces/msg/Time`, while ROS publishes
//! `rosgraph_msgs/msg/Clock`. The bytes are the same, but DDS matches
//! endpoints by type name, so a Fast DDS `/clock` publisher never matches it
//! and `Node::time_now()` stays at zero. This subscribes with the right type.

use std::sync::{
    atomic::{AtomicBool, AtomicI64, Ordering},
    Arc,
};

use futures::StreamExt;
use ros2_client::Subscription;

use super::msgs::{Clock, Time};

/// Shared latest `/clock` value; cheap to clone and to read (two atomics).
#[derive(Debug, Clone, Default)]
pub struct SimClock {
    nanos: Arc<AtomicI64>,
    received: Arc<AtomicBool>,
}

impl SimClock {
    pub fn new() -> Self {
        Self::default()
    }

    /// Record a `/clock` value (latest wins, even if it goes back: a
    /// simulation reset is a legitimate jump).
    pub fn update(&self, t: Time) {
        self.nanos.store(t.to_nanos(), Ordering::Release);
        self.received.store(true, Ordering::Release);
    }

    /// Latest value, `None` before the first `/clock` message.
    pub fn now(&self) -> Option<Time> {
        self.received
            .load(Ordering::Acquire)
            .then(|| Time::from_nanos(self.nanos.load(Ordering::Acquire)))
    }
}

/// `/clock` subscription feeding a [`SimClock`].
pub struct ClockSubscription {
    sub: Subscription<Clock>,
    clock: SimClock,
}

impl ClockSubscription {
    /// Wrap a subscription made with `qos::CLOCK_SUBSCRIPTION` on `/clock`
    /// (see `RosNode::subscribe_clock`).
    pub fn new(sub: Subscription<Clock>) -> Self {
        ClockSubscription {
            sub,
            clock: SimClock::new(),
        }
    }

    pub fn clock(&self) -> SimClock {
        self.clock.clone()
    }

    /// Take every pending message without waiting; returns how many.
    /// For a polling loop; read errors are logged and skipped.
    pub fn poll(&self) -> usize {
        let mut n = 0;
        loop {
            match self.sub.take() {
                Ok(Some((msg, _))) => {
                    self.clock.update(msg.clock);
                    n += 1;
                }
                Ok(None) => return n,
                Err(e) => {
                    log::warn!("/clock read error: {e:?}");
                    return n;
                }
            }
        }
    }

    /// Keep the clock updated until the subscription ends (run as a task).
    pub async fn run(self) {
        let clock = self.clock.clone();
        let mut stream = std::pin::pin!(self.sub.async_stream());
        while let Some(r) = stream.next().await {
            match r {
                Ok((msg, _)) => clock.update(msg.clock),
                Err(e) => log::warn!("/clock read error: {e:?}"),
            }
        }
    }
}

/// Time for a node: the sim clock when `use_sim_time`, else the system clock.
#[derive(Debug, Clone)]
pub struct TimeSource {
    use_sim_time: bool,
    sim: SimClock,
}

impl TimeSource {
    pub fn new(use_sim_time: bool, sim: SimClock) -> Self {
        TimeSource { use_sim_time, sim }
    }

    pub fn uses_sim_time(&self) -> bool {
        self.use_sim_time
    }

    /// `None` only with sim time before the first `/clock`.
    pub fn now(&self) -> Option<Time> {
        if self.use_sim_time {
            self.sim.now()
        } else {
            Some(Time::now())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim_clock() {
        let c = SimClock::new();
        assert_eq!(c.now(), None);
        let ts = TimeSource::new(true, c.clone());
        assert_eq!(ts.now(), None);
        c.update(Time::from_nanos(5));
        assert_eq!(ts.now(), Some(Time::from_nanos(5)));
        c.update(Time::from_nanos(2));
        assert_eq!(c.now(), Some(Time::from_nanos(2)));
        assert!(TimeSource::new(false, c).now().unwrap().to_nanos() > 1_600_000_000_000_000_000);
    }
}
