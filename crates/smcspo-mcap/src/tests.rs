//! A recording written and read back with the mcap crate's reader.

use super::*;
use ros2_infra::msgs::{decode_cdr, time_from_parts, Header, Wrench};
use std::io::Cursor;

fn joint_state(i: u32) -> JointState {
    JointState::new(
        time_from_parts(1, i * 1_000_000),
        &["a".to_string(), "b".to_string()],
        &[0.5 * i as f64, -1.0],
        &[0.25, 0.125],
        &[],
    )
}

fn wrench(i: u32) -> WrenchStamped {
    WrenchStamped {
        header: Header {
            stamp: time_from_parts(1, i * 1_000_000),
            frame_id: "tool0".into(),
        },
        wrench: Wrench::default(),
    }
}

/// Three topics of two types and one without a header, written out of log-time order.
fn recording() -> Vec<u8> {
    let mut rec = Recorder::new(Cursor::new(Vec::new()), Path::new("<memory>")).unwrap();
    let mut js = rec
        .channel::<JointState>("/joint_states", &Offered::RELIABLE)
        .unwrap();
    let mut truth = rec
        .channel::<JointState>("/sim/true_joint_states", &Offered::RELIABLE)
        .unwrap();
    let mut w = rec
        .channel::<WrenchStamped>("/arm/reaction_wrench", &Offered::RELIABLE)
        .unwrap();
    let mut clock = rec.channel::<Clock>("/clock", &Offered::CLOCK).unwrap();
    for i in 0..5u32 {
        let recv = 10_000 + u64::from(i) * 7;
        rec.write(&mut js, &joint_state(i), recv).unwrap();
        rec.write(&mut w, &wrench(i), recv + 1).unwrap();
        rec.write(
            &mut clock,
            &Clock {
                clock: time_from_parts(1, i * 1_000_000),
            },
            recv + 2,
        )
        .unwrap();
    }
    rec.write(&mut truth, &joint_state(9), 5).unwrap();
    assert_eq!((js.count(), truth.count(), w.count()), (5, 1, 5));
    let (summary, cursor) = rec.finish_into().unwrap();
    assert_eq!(summary.stats.as_ref().unwrap().message_count, 16);
    cursor.into_inner()
}

#[test]
fn schemas_channels_counts_and_stamps_read_back() {
    let bytes = recording();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let stats = summary.stats.as_ref().unwrap();
    assert_eq!(stats.message_count, 16);
    assert_eq!(stats.schema_count, 3, "one schema per type");
    assert_eq!(stats.channel_count, 4);
    assert_eq!(
        (stats.message_start_time, stats.message_end_time),
        (5, 10_030)
    );
    let mut schemas: Vec<(String, String)> = summary
        .schemas
        .values()
        .map(|s| (s.name.clone(), s.encoding.clone()))
        .collect();
    schemas.sort();
    assert_eq!(
        schemas,
        [
            ("geometry_msgs/msg/WrenchStamped".into(), "ros2msg".into()),
            ("rosgraph_msgs/msg/Clock".into(), "ros2msg".into()),
            ("sensor_msgs/msg/JointState".into(), "ros2msg".into()),
        ]
    );
    for s in summary.schemas.values() {
        let text = std::str::from_utf8(&s.data).unwrap();
        assert_eq!(text, definitions::full_text(&s.name).unwrap());
    }
    let by_topic: BTreeMap<&str, &mcap::Channel> = summary
        .channels
        .values()
        .map(|c| (c.topic.as_str(), c.as_ref()))
        .collect();
    assert_eq!(
        by_topic.keys().copied().collect::<Vec<_>>(),
        [
            "/arm/reaction_wrench",
            "/clock",
            "/joint_states",
            "/sim/true_joint_states"
        ]
    );
    for c in by_topic.values() {
        assert_eq!(c.message_encoding, "cdr");
        assert!(c.metadata["offered_qos_profiles"].contains("reliability: reliable"));
    }
    assert!(by_topic["/clock"].metadata["offered_qos_profiles"].contains("depth: 1\n"));
    let counts: BTreeMap<u16, u64> = stats.channel_message_counts.clone();
    assert_eq!(counts[&by_topic["/joint_states"].id], 5);
    assert_eq!(counts[&by_topic["/sim/true_joint_states"].id], 1);

    let mut seen: BTreeMap<String, Vec<(u64, u64, u32)>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(&m.data[..4], &[0, 1, 0, 0], "CDR_LE encapsulation header");
        let topic = m.channel.topic.clone();
        let i = seen.get(&topic).map_or(0, Vec::len) as u32;
        match topic.as_str() {
            "/joint_states" => {
                assert_eq!(decode_cdr::<JointState>(&m.data).unwrap(), joint_state(i))
            }
            "/sim/true_joint_states" => {
                assert_eq!(decode_cdr::<JointState>(&m.data).unwrap(), joint_state(9))
            }
            "/arm/reaction_wrench" => {
                assert_eq!(decode_cdr::<WrenchStamped>(&m.data).unwrap(), wrench(i))
            }
            "/clock" => assert_eq!(
                decode_cdr::<Clock>(&m.data).unwrap().clock,
                time_from_parts(1, i * 1_000_000)
            ),
            other => panic!("unexpected topic {other}"),
        }
        seen.entry(topic)
            .or_default()
            .push((m.log_time, m.publish_time, m.sequence));
    }
    // Log time = when received; publish time = the header stamp, or the log time without one.
    let js = &seen["/joint_states"];
    assert_eq!(js.len(), 5);
    for (i, &(log, publish, seq)) in js.iter().enumerate() {
        assert_eq!(log, 10_000 + 7 * i as u64);
        assert_eq!(publish, 1_000_000_000 + 1_000_000 * i as u64);
        assert_eq!(seq, i as u32 + 1);
    }
    for (i, &(log, publish, _)) in seen["/clock"].iter().enumerate() {
        assert_eq!(
            (log, publish),
            (10_002 + 7 * i as u64, 10_002 + 7 * i as u64)
        );
    }
    assert_eq!(seen["/sim/true_joint_states"], [(5, 1_009_000_000, 1)]);
}

#[test]
fn payload_is_the_bytes_ros2_client_sends() {
    // ros2-infra's encode_cdr pads the body to 4 bytes as Fast DDS does; rustdds sends it
    // unpadded: the same body either way.
    let bytes = recording();
    let m = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .find(|m| m.channel.topic == "/joint_states")
        .unwrap();
    let padded = ros2_infra::msgs::encode_cdr(&joint_state(0));
    let pad = padded[3] as usize;
    assert_eq!(&m.data[4..], &padded[4..padded.len() - pad]);
}

#[test]
fn errors_name_the_file() {
    let e = FileRecorder::create(Path::new("/nonexistent-dir-smcspo/x.mcap"))
        .err()
        .unwrap();
    assert!(
        e.to_string().contains("/nonexistent-dir-smcspo/x.mcap"),
        "{e}"
    );
}

#[test]
fn a_file_recording_is_complete_after_finish() {
    let dir = std::env::temp_dir().join(format!("smcspo-mcap-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("t.mcap");
    let mut rec = FileRecorder::create(&path).unwrap();
    let mut c = rec
        .channel::<Float64MultiArray>("/joint_effort", &Offered::RELIABLE)
        .unwrap();
    for i in 0..1000 {
        rec.write(&mut c, &Float64MultiArray::from_vec(vec![i as f64; 7]), i)
            .unwrap();
    }
    let s = rec.finish().unwrap();
    assert_eq!(s.stats.unwrap().message_count, 1000);
    let bytes = std::fs::read(&path).unwrap();
    let back = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(back.stats.unwrap().message_count, 1000);
    let last = mcap::MessageStream::new(&bytes)
        .unwrap()
        .last()
        .unwrap()
        .unwrap();
    assert_eq!(
        decode_cdr::<Float64MultiArray>(&last.data).unwrap().data,
        vec![999.0; 7]
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The channels `PairChannels` creates, as (id, topic, schema name, depth offered), in order.
fn pair_channels(commands: bool) -> Vec<(u16, String, String, String)> {
    let mut rec = Recorder::new(Cursor::new(Vec::new()), Path::new("<memory>")).unwrap();
    let arms = ["left".to_string(), "right".to_string()];
    let ch = PairChannels::create(&mut rec, &arms, commands).unwrap();
    assert_eq!(ch.effort.is_some() && ch.desired.is_some(), commands);
    let counted: Vec<String> = ch.counts().into_iter().map(|(t, _)| t).collect();
    let (summary, _) = rec.finish_into().unwrap();
    let mut out: Vec<(u16, String, String, String)> = summary
        .channels
        .values()
        .map(|c| {
            let qos = &c.metadata["offered_qos_profiles"];
            let depth = qos.lines().find(|l| l.contains("depth")).unwrap().trim();
            let schema = c.schema.as_ref().unwrap();
            (
                c.id,
                c.topic.clone(),
                schema.name.clone(),
                depth.to_string(),
            )
        })
        .collect();
    out.sort();
    let mut listed: Vec<String> = out.iter().map(|c| c.1.clone()).collect();
    let mut counted_sorted = counted;
    listed.sort();
    counted_sorted.sort();
    assert_eq!(listed, counted_sorted, "counts() names every channel once");
    out
}

#[test]
fn the_pairs_channels_in_one_order_for_both_writers() {
    let w = "geometry_msgs/msg/WrenchStamped";
    let j = "sensor_msgs/msg/JointState";
    let row = |id: u16, topic: &str, schema: &str, depth: u32| {
        (
            id,
            topic.to_string(),
            schema.to_string(),
            format!("depth: {depth}"),
        )
    };
    let all = pair_channels(true);
    assert_eq!(
        all,
        [
            row(1, "/left_arm/reaction_wrench", w, 10),
            row(2, "/right_arm/reaction_wrench", w, 10),
            row(3, "/sim/left_arm/contact_wrench", w, 10),
            row(4, "/sim/right_arm/contact_wrench", w, 10),
            row(5, "/joint_states", j, 10),
            row(6, "/joint_effort", "std_msgs/msg/Float64MultiArray", 10),
            row(7, "/desired_joint_states", j, 10),
            row(8, "/smcspo_controller/estimated_joint_states", j, 10),
            row(9, "/external_torque", j, 10),
            row(10, "/clock", "rosgraph_msgs/msg/Clock", 1),
            row(11, "/sim/true_joint_states", j, 10),
            row(12, "/sim/external_torque", j, 10),
        ]
    );
    // Observe mode: the same without the command and the reference.
    let observe: Vec<String> = pair_channels(false).into_iter().map(|c| c.1).collect();
    let expected: Vec<String> = all
        .into_iter()
        .map(|c| c.1)
        .filter(|t| t != "/joint_effort" && t != "/desired_joint_states")
        .collect();
    assert_eq!(observe, expected);
}
