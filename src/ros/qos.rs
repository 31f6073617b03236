//! QoS profiles chosen for interoperability with rclcpp/rclpy tools
//! (`ros2 topic echo`, rqt_plot, ros2_control, robot_state_publisher).
//!
//! DDS matches a writer and a reader when the writer offers at least what the
//! reader requests: a reliable writer serves both reliable and best-effort
//! readers, a best-effort reader accepts both kinds of writers. Hence:
//! publishers reliable, subscriptions best-effort (except where latching needs
//! transient-local reliable).

use std::time::Duration;

use ros2_client::qos::{Durability, History, QosProfile, Reliability, WhenFull};

/// Depth of keep-last queues for ordinary topics (rclcpp's default is 10).
pub const DEFAULT_DEPTH: usize = 10;

/// Ordinary publisher: reliable, volatile, keep-last 10.
///
/// A reliable `publish` does not wait when the send window is full
/// (`WhenFull::Fail` returns `WouldBlock` at once): a control loop must never
/// stall on a slow subscriber; callers count and rate-limit the drop.
pub const PUBLISHER: QosProfile = QosProfile::publisher_default()
    .reliability(Reliability::Reliable {
        when_full: WhenFull::Fail,
    })
    .durability(Durability::Volatile)
    .history(History::KeepLast {
        depth: DEFAULT_DEPTH,
    });

/// Ordinary subscription: best-effort, volatile, keep-last 10. Matches both
/// reliable (rclpy default) and best-effort (sensor data) publishers.
pub const SUBSCRIPTION: QosProfile = QosProfile::subscription_default()
    .reliability(Reliability::BestEffort)
    .durability(Durability::Volatile)
    .history(History::KeepLast {
        depth: DEFAULT_DEPTH,
    });

/// Subscription to a latched topic such as `/robot_description`
/// (robot_state_publisher publishes it reliable + transient-local, depth 1):
/// a late joiner then still gets the last sample.
pub const LATCHED_SUBSCRIPTION: QosProfile = QosProfile::subscription_default()
    .reliability(Reliability::Reliable {
        when_full: WhenFull::Fail,
    })
    .durability(Durability::TransientLocal)
    .history(History::KeepLast { depth: 1 });

/// Publisher of a latched topic (reliable, transient-local, depth 1).
pub const LATCHED_PUBLISHER: QosProfile = QosProfile::publisher_default()
    .reliability(Reliability::Reliable {
        when_full: WhenFull::Fail,
    })
    .durability(Durability::TransientLocal)
    .history(History::KeepLast { depth: 1 });

/// `/clock` publisher. rclcpp's time source subscribes best-effort depth 1
/// (`ClockQoS`); other tools subscribe reliable. A reliable depth-1 writer
/// serves both, and only the latest tick matters.
pub const CLOCK_PUBLISHER: QosProfile = QosProfile::publisher_default()
    .reliability(Reliability::Reliable {
        when_full: WhenFull::Fail,
    })
    .durability(Durability::Volatile)
    .history(History::KeepLast { depth: 1 });

/// `/clock` subscription, as rclcpp's `ClockQoS`: best-effort, depth 1.
pub const CLOCK_SUBSCRIPTION: QosProfile = QosProfile::subscription_default()
    .reliability(Reliability::BestEffort)
    .durability(Durability::Volatile)
    .history(History::KeepLast { depth: 1 });

/// Reliable publisher that waits up to `wait` for a full send window, for
/// low-rate messages that must not be dropped (e.g. final results).
pub const fn reliable_waiting(depth: usize, wait: Duration) -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::Wait(wait),
        })
        .history(History::KeepLast { depth })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_are_compatible_as_intended() {
        assert!(matches!(
            PUBLISHER.reliability,
            Reliability::Reliable { .. }
        ));
        assert_eq!(SUBSCRIPTION.reliability, Reliability::BestEffort);
        assert_eq!(LATCHED_SUBSCRIPTION.durability, Durability::TransientLocal);
        assert_eq!(CLOCK_SUBSCRIPTION.history, History::KeepLast { depth: 1 });
        assert_eq!(
            reliable_waiting(5, Duration::from_millis(3)).history,
            History::KeepLast { depth: 5 }
        );
    }
}
