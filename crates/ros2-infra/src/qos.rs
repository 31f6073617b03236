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

/// The QoS of a node's ordinary outputs, as parameters set it (`qos_reliability`,
/// `qos_durability`, `qos_depth`); the default is [`PUBLISHER`]. Who then matches (DDS rules,
/// [`compatible`]): a reliable writer serves reliable and best-effort readers, a best-effort
/// one only best-effort readers (not `ros2 topic echo`'s default, nor rclpy's); a
/// transient-local writer serves volatile and transient-local (late-joining, latched) readers,
/// a volatile one only volatile readers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OutputQos {
    pub reliable: bool,
    pub transient_local: bool,
    pub depth: usize,
}

impl Default for OutputQos {
    fn default() -> Self {
        OutputQos {
            reliable: true,
            transient_local: false,
            depth: DEFAULT_DEPTH,
        }
    }
}

/// Range of `qos_depth`.
pub const DEPTH_RANGE: (i64, i64) = (1, 10_000);

impl OutputQos {
    /// The publisher profile: as [`PUBLISHER`] (a full send window never blocks) with these
    /// three policies.
    pub fn profile(&self) -> QosProfile {
        QosProfile::publisher_default()
            .reliability(if self.reliable {
                Reliability::Reliable {
                    when_full: WhenFull::Fail,
                }
            } else {
                Reliability::BestEffort
            })
            .durability(if self.transient_local {
                Durability::TransientLocal
            } else {
                Durability::Volatile
            })
            .history(History::KeepLast { depth: self.depth })
    }

    pub fn reliability_str(&self) -> &'static str {
        if self.reliable {
            "reliable"
        } else {
            "best_effort"
        }
    }

    pub fn durability_str(&self) -> &'static str {
        if self.transient_local {
            "transient_local"
        } else {
            "volatile"
        }
    }

    /// `reliable` | `best_effort`.
    pub fn parse_reliability(s: &str) -> Result<bool, String> {
        match s {
            "reliable" => Ok(true),
            "best_effort" => Ok(false),
            _ => Err(format!("'{s}' is not reliable or best_effort")),
        }
    }

    /// `volatile` | `transient_local`.
    pub fn parse_durability(s: &str) -> Result<bool, String> {
        match s {
            "volatile" => Ok(false),
            "transient_local" => Ok(true),
            _ => Err(format!("'{s}' is not volatile or transient_local")),
        }
    }
}

/// Whether a writer with `offered` QoS and a reader with `requested` QoS match, by the DDS
/// "requested vs offered" rules for the two policies this package sets (DDS 1.4, 2.2.3):
/// reliability (a reliable writer serves any reader, a best-effort one only best-effort
/// readers) and durability (the writer must offer at least what the reader asks: volatile
/// below transient local).
pub fn compatible(offered: &QosProfile, requested: &QosProfile) -> bool {
    let reliable = |r: &Reliability| matches!(r, Reliability::Reliable { .. });
    let rank = |d: &Durability| match d {
        Durability::Volatile => 0,
        Durability::TransientLocal => 1,
    };
    (reliable(&offered.reliability) || !reliable(&requested.reliability))
        && rank(&offered.durability) >= rank(&requested.durability)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The profiles of rclcpp/rclpy that the tools of a ROS 2 graph use (`rclcpp::QoS`
    /// presets: the default, `SensorDataQoS`, `ClockQoS`, a latched `transient_local()`).
    fn rcl(reliable: bool, transient_local: bool) -> QosProfile {
        QosProfile::subscription_default()
            .reliability(if reliable {
                Reliability::Reliable {
                    when_full: WhenFull::DEFAULT,
                }
            } else {
                Reliability::BestEffort
            })
            .durability(if transient_local {
                Durability::TransientLocal
            } else {
                Durability::Volatile
            })
    }

    #[test]
    fn our_publishers_match_every_reader_a_ros_graph_uses() {
        // `ros2 topic echo` (default: reliable), rqt_plot and sensor-data subscribers (best
        // effort), ros2_control's command subscriptions (reliable).
        for reader in [rcl(true, false), rcl(false, false)] {
            assert!(compatible(&PUBLISHER, &reader));
            assert!(compatible(&CLOCK_PUBLISHER, &reader));
        }
        // A latched reader (robot_state_publisher's subscribers) gets nothing from a volatile
        // writer: only our latched publisher serves it.
        assert!(!compatible(&PUBLISHER, &rcl(true, true)));
        assert!(compatible(&LATCHED_PUBLISHER, &rcl(true, true)));
    }

    #[test]
    fn output_qos_by_parameter_matches_as_documented() {
        assert_eq!(OutputQos::default().profile(), PUBLISHER);
        let be = OutputQos {
            reliable: false,
            ..Default::default()
        };
        assert!(compatible(&be.profile(), &rcl(false, false)));
        assert!(
            !compatible(&be.profile(), &rcl(true, false)),
            "echo's default misses it"
        );
        let latched = OutputQos {
            transient_local: true,
            depth: 1,
            ..Default::default()
        };
        for reader in [rcl(true, false), rcl(false, false), rcl(true, true)] {
            assert!(compatible(&latched.profile(), &reader));
        }
        assert_eq!(OutputQos::parse_reliability("best_effort"), Ok(false));
        assert!(OutputQos::parse_durability("durable")
            .unwrap_err()
            .contains("'durable'"));
    }

    #[test]
    fn our_subscriptions_match_every_writer_a_ros_graph_uses() {
        // joint_state_broadcaster / rclpy publishers (reliable), sensor drivers (best effort),
        // /clock from Gazebo or rosbag2 (best effort or reliable).
        for writer in [rcl(true, false), rcl(false, false)] {
            assert!(compatible(&writer, &SUBSCRIPTION));
            assert!(compatible(&writer, &CLOCK_SUBSCRIPTION));
        }
        // /robot_description: robot_state_publisher's latched reliable writer serves us, a
        // volatile one could not.
        assert!(compatible(&rcl(true, true), &LATCHED_SUBSCRIPTION));
        assert!(!compatible(&rcl(true, false), &LATCHED_SUBSCRIPTION));
        // A best-effort writer never serves a reliable reader (the rule the profiles rely on).
        assert!(!compatible(&rcl(false, false), &rcl(true, false)));
        assert_eq!(
            reliable_waiting(5, Duration::from_millis(3)).history,
            History::KeepLast { depth: 5 }
        );
    }
}
