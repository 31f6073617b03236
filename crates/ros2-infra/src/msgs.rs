//! ROS 2 Jazzy message structs, serialized as CDR by `ros2-client` through serde.
//!
//! CDR has no field names or tags: the wire format is the fields in IDL order,
//! so every struct here lists its fields exactly in the order of the `.msg`
//! file it mirrors. `builtin_interfaces/Time` is reused from `ros2-client`
//! (its serde form is `{sec: i32, nanosec: u32}`), so stamps interoperate with
//! the rest of that crate (rosout, parameter events).

use std::fmt;

use ros2_client::dds::rustdds::{
    serialization::{deserialize_from_cdr_with_rep_id, to_writer_with_rep_id},
    RepresentationIdentifier,
};
use ros2_client::{Message, MessageTypeName, ServiceTypeName};
use serde::{de::DeserializeOwned, Deserialize, Serialize};

/// `builtin_interfaces/msg/Time`, reused from `ros2-client`.
pub use ros2_client::builtin_interfaces::Time;

/// A message type with its ROS 2 name (`package/msg/Type`).
pub trait RosMsg: Message + 'static {
    /// ROS package, e.g. `sensor_msgs`.
    const PACKAGE: &'static str;
    /// Type name inside the package, e.g. `JointState`.
    const NAME: &'static str;

    /// The name `ros2-client` needs to create a topic of this type.
    fn type_name() -> MessageTypeName {
        MessageTypeName::new(Self::PACKAGE, Self::NAME)
    }

    /// The ROS form `package/msg/Type`, as `ros2 topic list -t` prints it.
    fn ros_type() -> String {
        format!("{}/msg/{}", Self::PACKAGE, Self::NAME)
    }
}

/// A service type with its ROS 2 name (`package/srv/Type`).
pub trait RosSrv {
    const PACKAGE: &'static str;
    const NAME: &'static str;
    type Request: Message + Clone + 'static;
    type Response: Message + 'static;

    fn type_name() -> ServiceTypeName {
        ServiceTypeName::new(Self::PACKAGE, Self::NAME)
    }
}

macro_rules! ros_msg {
    ($ty:ty, $pkg:literal, $name:literal) => {
        impl Message for $ty {}
        impl RosMsg for $ty {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = $name;
        }
    };
}

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

impl Default for Header {
    fn default() -> Self {
        Header {
            stamp: Time::ZERO,
            frame_id: String::new(),
        }
    }
}
ros_msg!(Header, "std_msgs", "Header");

/// `sensor_msgs/msg/JointState`. Arrays may be empty (a field not provided).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}
ros_msg!(JointState, "sensor_msgs", "JointState");

impl JointState {
    /// A message with the given fields (an empty slice leaves a field empty, which the
    /// message's definition allows for velocity and effort).
    pub fn new(
        stamp: Time,
        names: &[String],
        position: &[f64],
        velocity: &[f64],
        effort: &[f64],
    ) -> JointState {
        JointState {
            header: Header {
                stamp,
                frame_id: String::new(),
            },
            name: names.to_vec(),
            position: position.to_vec(),
            velocity: velocity.to_vec(),
            effort: effort.to_vec(),
        }
    }
}

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}
ros_msg!(KeyValue, "diagnostic_msgs", "KeyValue");

/// `diagnostic_msgs/msg/DiagnosticStatus` (`level` is a `byte`: OK 0, WARN 1, ERROR 2, STALE 3).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}
ros_msg!(DiagnosticStatus, "diagnostic_msgs", "DiagnosticStatus");

/// `diagnostic_msgs/msg/DiagnosticArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    pub header: Header,
    pub status: Vec<DiagnosticStatus>,
}
ros_msg!(DiagnosticArray, "diagnostic_msgs", "DiagnosticArray");

/// `builtin_interfaces/msg/Duration`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DurationMsg {
    pub sec: i32,
    pub nanosec: u32,
}
ros_msg!(DurationMsg, "builtin_interfaces", "Duration");

impl DurationMsg {
    /// Seconds (a `nanosec` of 1e9 or more folds into seconds, as rclcpp reads it).
    pub fn as_secs_f64(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }

    /// Non-negative seconds, rounded to the nanosecond.
    pub fn from_secs_f64(s: f64) -> DurationMsg {
        let n = (s.max(0.0) * 1e9).round() as i64;
        DurationMsg {
            sec: (n / NANOS_PER_SEC).min(i32::MAX as i64) as i32,
            nanosec: (n % NANOS_PER_SEC) as u32,
        }
    }
}

/// `trajectory_msgs/msg/JointTrajectoryPoint`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectoryPoint {
    pub positions: Vec<f64>,
    pub velocities: Vec<f64>,
    pub accelerations: Vec<f64>,
    pub effort: Vec<f64>,
    pub time_from_start: DurationMsg,
}
ros_msg!(
    JointTrajectoryPoint,
    "trajectory_msgs",
    "JointTrajectoryPoint"
);

/// `trajectory_msgs/msg/JointTrajectory`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectory {
    pub header: Header,
    pub joint_names: Vec<String>,
    pub points: Vec<JointTrajectoryPoint>,
}
ros_msg!(JointTrajectory, "trajectory_msgs", "JointTrajectory");

/// `std_msgs/msg/MultiArrayDimension`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    pub label: String,
    pub size: u32,
    pub stride: u32,
}
ros_msg!(MultiArrayDimension, "std_msgs", "MultiArrayDimension");

/// `std_msgs/msg/MultiArrayLayout`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    pub dim: Vec<MultiArrayDimension>,
    pub data_offset: u32,
}
ros_msg!(MultiArrayLayout, "std_msgs", "MultiArrayLayout");

/// `std_msgs/msg/Float64MultiArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Float64MultiArray {
    pub layout: MultiArrayLayout,
    pub data: Vec<f64>,
}
ros_msg!(Float64MultiArray, "std_msgs", "Float64MultiArray");

impl Float64MultiArray {
    /// A 1-D array with an empty layout, which is what ros2_control's
    /// forward-command controllers publish and expect.
    pub fn from_vec(data: Vec<f64>) -> Self {
        Float64MultiArray {
            layout: MultiArrayLayout::default(),
            data,
        }
    }
}

/// `geometry_msgs/msg/Vector3`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}
ros_msg!(Vector3, "geometry_msgs", "Vector3");

impl Vector3 {
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Vector3 { x, y, z }
    }
}

/// `geometry_msgs/msg/Wrench`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    pub force: Vector3,
    pub torque: Vector3,
}
ros_msg!(Wrench, "geometry_msgs", "Wrench");

/// `geometry_msgs/msg/WrenchStamped`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WrenchStamped {
    pub header: Header,
    pub wrench: Wrench,
}
ros_msg!(WrenchStamped, "geometry_msgs", "WrenchStamped");

impl WrenchStamped {
    /// A wrench `[force; torque]` in frame `frame_id` at `stamp`.
    pub fn new(stamp: Time, frame_id: &str, force: [f64; 3], torque: [f64; 3]) -> WrenchStamped {
        WrenchStamped {
            header: Header {
                stamp,
                frame_id: frame_id.to_string(),
            },
            wrench: Wrench {
                force: Vector3::new(force[0], force[1], force[2]),
                torque: Vector3::new(torque[0], torque[1], torque[2]),
            },
        }
    }
}

/// `rosgraph_msgs/msg/Clock`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    pub clock: Time,
}
ros_msg!(Clock, "rosgraph_msgs", "Clock");

/// `std_msgs/msg/String`. A struct, not a bare `String`, so that it has a
/// [`RosMsg`] type name; the CDR bytes are the same.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct StringMsg {
    pub data: String,
}
ros_msg!(StringMsg, "std_msgs", "String");

/// `std_msgs/msg/Bool`: one byte, 0 or 1.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct BoolMsg {
    pub data: bool,
}
ros_msg!(BoolMsg, "std_msgs", "Bool");

/// `std_srvs/srv/Trigger` request. The IDL struct is empty; ROS 2 IDL
/// generators add this one-byte placeholder member, so it is on the wire.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriggerRequest {
    pub structure_needs_at_least_one_member: u8,
}
impl Message for TriggerRequest {}

/// `std_srvs/srv/Trigger` response.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriggerResponse {
    pub success: bool,
    pub message: String,
}
impl Message for TriggerResponse {}

/// `std_srvs/srv/Trigger`.
pub struct Trigger;
impl RosSrv for Trigger {
    const PACKAGE: &'static str = "std_srvs";
    const NAME: &'static str = "Trigger";
    type Request = TriggerRequest;
    type Response = TriggerResponse;
}

// ---------------------------------------------------------------------------
// Time helpers

/// Why a number of seconds cannot be a ROS time.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum TimeError {
    #[error("time {0} s is not finite")]
    NotFinite(f64),
    #[error("time {0} s is outside the builtin_interfaces/Time range (i32 seconds)")]
    OutOfRange(f64),
}

const NANOS_PER_SEC: i64 = 1_000_000_000;

/// Seconds (may be negative) to a ROS time, rounded to the nearest nanosecond.
/// The wire form keeps `nanosec` in `[0, 1e9)` with `sec` floored, so -1.5 s
/// is `{sec: -2, nanosec: 500_000_000}` (as rclcpp does).
pub fn time_from_secs_f64(secs: f64) -> Result<Time, TimeError> {
    if !secs.is_finite() {
        return Err(TimeError::NotFinite(secs));
    }
    // Range of the wire form: sec in i32, plus nanosec < 1 s.
    if secs < i32::MIN as f64 || secs >= i32::MAX as f64 + 1.0 {
        return Err(TimeError::OutOfRange(secs));
    }
    Ok(Time::from_nanos((secs * 1e9).round() as i64))
}

/// [`time_from_secs_f64`], with a time it cannot represent (non-finite, beyond the i32
/// seconds of the wire form) as zero: for stamps computed from a clock that is known finite.
pub fn stamp_from_secs(secs: f64) -> Time {
    time_from_secs_f64(secs).unwrap_or(Time::ZERO)
}

/// The system (wall) clock as a ROS time, as a node without `use_sim_time` stamps: for
/// `/diagnostics`, which is about the process in real time.
pub fn wall_stamp() -> Time {
    let d = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    Time::from_nanos(i64::try_from(d.as_nanos()).unwrap_or(0))
}

/// A ROS time in seconds (f64 keeps ~0.1 µs resolution near 2^31 s).
pub fn time_to_secs_f64(t: Time) -> f64 {
    let n = t.to_nanos();
    // Split to keep precision: whole seconds and the (non-negative) remainder.
    let sec = n.div_euclid(NANOS_PER_SEC);
    let nsec = n.rem_euclid(NANOS_PER_SEC);
    sec as f64 + nsec as f64 * 1e-9
}

/// Build a time from wire fields, folding `nanosec >= 1e9` into seconds.
pub fn time_from_parts(sec: i32, nanosec: u32) -> Time {
    Time::from_nanos(sec as i64 * NANOS_PER_SEC + nanosec as i64)
}

/// The wire fields `(sec, nanosec)` of a time, `nanosec` in `[0, 1e9)`.
/// Seconds saturate at the i32 range, as the serializer does.
pub fn time_to_parts(t: Time) -> (i32, u32) {
    let n = t.to_nanos();
    let sec = n.div_euclid(NANOS_PER_SEC);
    let nsec = n.rem_euclid(NANOS_PER_SEC) as u32;
    let sec = sec.clamp(i32::MIN as i64, i32::MAX as i64) as i32;
    (sec, nsec)
}

// ---------------------------------------------------------------------------
// Bytes-level CDR helpers (fuzzing, golden tests, debugging)

/// A CDR payload that could not be decoded; names the message type.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    #[error("{ty}: payload of {len} bytes is shorter than the 4-byte encapsulation header")]
    TooShort { ty: &'static str, len: usize },
    #[error("{ty}: unsupported encapsulation {id:02x?} (only CDR_LE / CDR_BE)")]
    Encapsulation { ty: &'static str, id: [u8; 2] },
    #[error("{ty}: malformed CDR: {reason}")]
    Malformed { ty: &'static str, reason: String },
}

/// Decode a serialized payload as it travels in DDS and as rclpy's
/// `serialize_message` returns it: a 4-byte encapsulation header (CDR_LE or
/// CDR_BE) followed by the CDR body. Never panics; trailing padding is allowed.
pub fn decode_cdr<T: RosMsg + DeserializeOwned>(bytes: &[u8]) -> Result<T, DecodeError> {
    decode_cdr_named(bytes, T::NAME)
}

/// [`decode_cdr`] for any serde type, naming it `ty` in errors.
pub fn decode_cdr_named<T: DeserializeOwned>(
    bytes: &[u8],
    ty: &'static str,
) -> Result<T, DecodeError> {
    if bytes.len() < 4 {
        return Err(DecodeError::TooShort {
            ty,
            len: bytes.len(),
        });
    }
    let id = [bytes[0], bytes[1]];
    let rep = match id {
        [0x00, 0x01] => RepresentationIdentifier::CDR_LE,
        [0x00, 0x00] => RepresentationIdentifier::CDR_BE,
        _ => return Err(DecodeError::Encapsulation { ty, id }),
    };
    // Alignment in CDR counts from the end of the encapsulation header.
    deserialize_from_cdr_with_rep_id::<T>(&bytes[4..], rep)
        .map(|(msg, _used)| msg)
        .map_err(|e| DecodeError::Malformed {
            ty,
            reason: e.to_string(),
        })
}

/// Encode as a little-endian CDR payload with its encapsulation header, the
/// inverse of [`decode_cdr`]. Body is padded to a multiple of 4 as DDS does.
pub fn encode_cdr<T: Serialize>(msg: &T) -> Vec<u8> {
    let mut out = vec![0x00, 0x01, 0x00, 0x00];
    // Serializing plain structs into a Vec cannot fail (no I/O, no maps).
    if let Err(e) = to_writer_with_rep_id(&mut out, msg, RepresentationIdentifier::CDR_LE) {
        log::error!("CDR encoding failed: {e}");
    }
    let pad = (4 - (out.len() - 4) % 4) % 4;
    out.extend(std::iter::repeat_n(0u8, pad));
    out[3] = pad as u8; // options: padding count, as Fast DDS writes it
    out
}

/// Decode a `sensor_msgs/msg/JointState` payload.
pub fn decode_joint_state(bytes: &[u8]) -> Result<JointState, DecodeError> {
    decode_cdr(bytes)
}

/// Decode a `std_msgs/msg/Float64MultiArray` payload.
pub fn decode_float64_multi_array(bytes: &[u8]) -> Result<Float64MultiArray, DecodeError> {
    decode_cdr(bytes)
}

impl fmt::Display for Vector3 {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({}, {}, {})", self.x, self.y, self.z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn js() -> JointState {
        JointState {
            header: Header {
                stamp: time_from_parts(12, 345),
                frame_id: "base".into(),
            },
            name: vec!["j1".into(), "j2".into()],
            position: vec![0.5, -1.0],
            velocity: vec![],
            effort: vec![1.25, 2.5],
        }
    }

    #[test]
    fn type_names() {
        assert_eq!(JointState::ros_type(), "sensor_msgs/msg/JointState");
        assert_eq!(
            JointState::type_name().dds_msg_type(),
            "sensor_msgs::msg::dds_::JointState_"
        );
        assert_eq!(StringMsg::ros_type(), "std_msgs/msg/String");
        assert_eq!(Clock::ros_type(), "rosgraph_msgs/msg/Clock");
        assert_eq!(WrenchStamped::ros_type(), "geometry_msgs/msg/WrenchStamped");
        assert_eq!(Trigger::type_name().type_name(), "Trigger");
    }

    #[test]
    fn joint_state_golden_bytes() {
        // Hand-laid CDR_LE, field by field in IDL order.
        let mut b = vec![0, 1, 0, 0];
        b.extend(12i32.to_le_bytes()); // stamp.sec
        b.extend(345u32.to_le_bytes()); // stamp.nanosec
        b.extend(5u32.to_le_bytes()); // frame_id len incl. NUL
        b.extend(b"base\0");
        b.extend([0, 0, 0]); // align to 4
        b.extend(2u32.to_le_bytes()); // name.len
        b.extend(3u32.to_le_bytes());
        b.extend(b"j1\0\0"); // "j1" NUL + pad
        b.extend(3u32.to_le_bytes());
        b.extend(b"j2\0\0");
        b.extend(2u32.to_le_bytes()); // position.len
        b.extend([0, 0, 0, 0]); // align 8 for f64 (offsets count from the body)
        b.extend(0.5f64.to_le_bytes());
        b.extend((-1.0f64).to_le_bytes());
        b.extend(0u32.to_le_bytes()); // velocity empty
        b.extend(2u32.to_le_bytes()); // effort
        b.extend(1.25f64.to_le_bytes());
        b.extend(2.5f64.to_le_bytes());
        assert_eq!(decode_joint_state(&b).unwrap(), js());
        assert_eq!(encode_cdr(&js()), b);
    }

    #[test]
    fn roundtrips() {
        let w = WrenchStamped {
            header: Header {
                stamp: time_from_parts(-3, 5),
                frame_id: "tool0".into(),
            },
            wrench: Wrench {
                force: Vector3::new(1.0, 2.0, 3.0),
                torque: Vector3::new(-4.0, 5.0, -6.0),
            },
        };
        assert_eq!(decode_cdr::<WrenchStamped>(&encode_cdr(&w)).unwrap(), w);
        let a = Float64MultiArray {
            layout: MultiArrayLayout {
                dim: vec![MultiArrayDimension {
                    label: "joints".into(),
                    size: 3,
                    stride: 3,
                }],
                data_offset: 0,
            },
            data: vec![1.0, 2.0, 3.0],
        };
        assert_eq!(decode_float64_multi_array(&encode_cdr(&a)).unwrap(), a);
        let c = Clock {
            clock: time_from_parts(7, 8),
        };
        assert_eq!(decode_cdr::<Clock>(&encode_cdr(&c)).unwrap(), c);
        let s = StringMsg { data: "hi".into() };
        assert_eq!(decode_cdr::<StringMsg>(&encode_cdr(&s)).unwrap(), s);
        // Bool: the encapsulation header (3 bytes of padding), then one byte.
        assert_eq!(
            encode_cdr(&BoolMsg { data: true }),
            vec![0, 1, 0, 3, 1, 0, 0, 0]
        );
        for b in [false, true] {
            let m = BoolMsg { data: b };
            assert_eq!(decode_cdr::<BoolMsg>(&encode_cdr(&m)).unwrap(), m);
        }
        assert_eq!(BoolMsg::ros_type(), "std_msgs/msg/Bool");
        // Trigger request is one byte on the wire (plus padding).
        assert_eq!(
            encode_cdr(&TriggerRequest::default()),
            vec![0, 1, 0, 3, 0, 0, 0, 0]
        );
    }

    #[test]
    fn big_endian_is_accepted() {
        let mut b = vec![0, 0, 0, 0];
        b.extend(0u32.to_be_bytes()); // dim empty
        b.extend(0u32.to_be_bytes()); // data_offset
        b.extend(1u32.to_be_bytes()); // data.len
        b.extend([0, 0, 0, 0]); // align 8
        b.extend(4.0f64.to_be_bytes());
        assert_eq!(decode_float64_multi_array(&b).unwrap().data, vec![4.0]);
    }

    #[test]
    fn bad_input_is_a_named_error_not_a_panic() {
        assert!(matches!(
            decode_joint_state(&[0, 1]),
            Err(DecodeError::TooShort {
                ty: "JointState",
                ..
            })
        ));
        assert!(matches!(
            decode_joint_state(&[0, 7, 0, 0, 1, 2, 3, 4]),
            Err(DecodeError::Encapsulation { .. })
        ));
        // Sequence claims 2^32-1 elements: must fail, not allocate or panic.
        let mut b = vec![0, 1, 0, 0];
        b.extend(0u32.to_le_bytes());
        b.extend(0u32.to_le_bytes());
        b.extend(u32::MAX.to_le_bytes());
        let e = decode_float64_multi_array(&b).unwrap_err();
        assert!(e.to_string().contains("Float64MultiArray"), "{e}");
        // Every truncation of a valid message fails cleanly.
        let full = encode_cdr(&js());
        for n in 0..full.len() {
            assert!(decode_joint_state(&full[..n]).is_err(), "truncated at {n}");
        }
        // Invalid UTF-8 in a string.
        let mut b = vec![0, 1, 0, 0];
        b.extend(0i32.to_le_bytes());
        b.extend(0u32.to_le_bytes());
        b.extend(3u32.to_le_bytes());
        b.extend([0xff, 0xfe, 0]);
        assert!(decode_joint_state(&b).is_err());
    }

    #[test]
    fn time_conversions() {
        let t = time_from_secs_f64(-1.5).unwrap();
        assert_eq!(time_to_parts(t), (-2, 500_000_000));
        assert_eq!(time_to_secs_f64(t), -1.5);
        let t = time_from_secs_f64(1.000_000_001).unwrap();
        assert_eq!(time_to_parts(t), (1, 1));
        assert_eq!(
            time_to_parts(time_from_parts(1, 1_500_000_000)),
            (2, 500_000_000)
        );
        assert_eq!(time_to_secs_f64(time_from_parts(3, 250_000_000)), 3.25);
        assert!(matches!(
            time_from_secs_f64(f64::NAN),
            Err(TimeError::NotFinite(_))
        ));
        assert!(matches!(
            time_from_secs_f64(3e9),
            Err(TimeError::OutOfRange(_))
        ));
        assert!(time_from_secs_f64(-2147483648.0).is_ok());
        // -1 ns is {-1 s, 999_999_999 ns}.
        assert_eq!(time_to_parts(Time::from_nanos(-1)), (-1, 999_999_999));
    }
}
