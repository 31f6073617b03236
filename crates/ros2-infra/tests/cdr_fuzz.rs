//! Bounded, deterministic property tests of CDR decoding of `JointState` and
//! `Float64MultiArray`: arbitrary bytes never panic; valid messages (NaN payloads, infinities,
//! empty arrays, long names) round-trip bit for bit; every truncation is a named error.
//!
//! Runs are reproducible: a fixed RNG seed (override with `PROPTEST_RNG_SEED=<u64>` to explore)
//! and no failure-persistence files; `FUZZ_SCALE=<k>` multiplies the case counts.

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config as ProptestConfig, RngAlgorithm, RngSeed};

use ros2_infra::msgs::{
    decode_float64_multi_array, decode_joint_state, encode_cdr, time_from_parts, time_to_parts,
    Float64MultiArray, Header, JointState, MultiArrayDimension, MultiArrayLayout,
};

const SEED: u64 = 0x5eed_2024_f022_1e55;

/// `cases` (times `FUZZ_SCALE`), from the fixed seed unless `PROPTEST_RNG_SEED` is set.
fn config(cases: u32) -> ProptestConfig {
    let scale: u32 = std::env::var("FUZZ_SCALE").map_or(1, |s| s.parse().unwrap_or(1));
    let explore = std::env::var_os("PROPTEST_RNG_SEED").is_some();
    let base = ProptestConfig::default();
    ProptestConfig {
        cases: cases * scale.max(1),
        failure_persistence: None,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: if explore {
            base.rng_seed
        } else {
            RngSeed::Fixed(SEED)
        },
        ..base
    }
}

// ---------------------------------------------------------------------------------------------
// 2. CDR decoding

fn f64_bits() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => any::<f64>(),
        2 => any::<u64>().prop_map(f64::from_bits),
        1 => prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -0.0, 0.0]),
    ]
}

fn ros_string() -> impl Strategy<Value = String> {
    // Any Unicode, NUL included (the CDR string carries its length, so it survives here even
    // though C clients would cut it), plus long names.
    prop_oneof![
        4 => "(?s).{0,24}",
        1 => "[a-z_0-9]{200,600}",
        1 => Just(String::new()),
    ]
}

fn joint_state() -> impl Strategy<Value = JointState> {
    let floats = |max| prop::collection::vec(f64_bits(), 0..max);
    (
        any::<i32>(),
        0u32..1_000_000_000,
        ros_string(),
        prop::collection::vec(ros_string(), 0..8),
        floats(10),
        floats(10),
        floats(10),
    )
        .prop_map(
            |(sec, nsec, frame_id, name, position, velocity, effort)| JointState {
                header: Header {
                    stamp: time_from_parts(sec, nsec),
                    frame_id,
                },
                name,
                position,
                velocity,
                effort,
            },
        )
}

fn multi_array() -> impl Strategy<Value = Float64MultiArray> {
    let dim = (ros_string(), any::<u32>(), any::<u32>()).prop_map(|(label, size, stride)| {
        MultiArrayDimension {
            label,
            size,
            stride,
        }
    });
    (
        prop::collection::vec(dim, 0..4),
        any::<u32>(),
        prop_oneof![
            4 => prop::collection::vec(f64_bits(), 0..16),
            1 => prop::collection::vec(f64_bits(), 100..400),
        ],
    )
        .prop_map(|(dim, data_offset, data)| Float64MultiArray {
            layout: MultiArrayLayout { dim, data_offset },
            data,
        })
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn same_joint_state(a: &JointState, b: &JointState) -> Result<(), TestCaseError> {
    prop_assert_eq!(time_to_parts(a.header.stamp), time_to_parts(b.header.stamp));
    prop_assert_eq!(&a.header.frame_id, &b.header.frame_id);
    prop_assert_eq!(&a.name, &b.name);
    prop_assert_eq!(bits(&a.position), bits(&b.position));
    prop_assert_eq!(bits(&a.velocity), bits(&b.velocity));
    prop_assert_eq!(bits(&a.effort), bits(&b.effort));
    Ok(())
}

/// Every strict prefix of a valid encoding is refused with an error naming `ty`. Long
/// encodings are checked at every prefix near the ends and on a stride in between.
fn truncations_fail<T: std::fmt::Debug, E: std::fmt::Display>(
    full: &[u8],
    ty: &str,
    decode: impl Fn(&[u8]) -> Result<T, E>,
) -> Result<(), TestCaseError> {
    let n = full.len();
    let cuts: Vec<usize> = if n <= 1024 {
        (0..n).collect()
    } else {
        (0..256)
            .chain((256..n - 256).step_by(37))
            .chain(n - 256..n)
            .collect()
    };
    for cut in cuts {
        match decode(&full[..cut]) {
            Ok(v) => prop_assert!(
                false,
                "{ty}: truncation to {cut} of {n} bytes decoded: {v:?}"
            ),
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(
                    msg.contains(ty),
                    "truncation to {cut}: error does not name {ty}: {msg}"
                );
            }
        }
    }
    Ok(())
}

fn cdr_noise() -> impl Strategy<Value = Vec<u8>> {
    let body = prop_oneof![
        3 => prop::collection::vec(any::<u8>(), 0..200),
        // small integers, so that lengths are often plausible
        1 => prop::collection::vec(prop_oneof![3 => 0u8..4, 1 => any::<u8>()], 0..200),
    ];
    (
        prop::sample::select(vec![[0u8, 1], [0, 0], [0, 2], [1, 0]]),
        any::<[u8; 2]>(),
        body,
        any::<bool>(),
    )
        .prop_map(|(id, opts, body, raw)| {
            if raw {
                body
            } else {
                let mut b = id.to_vec();
                b.extend(opts);
                b.extend(body);
                b
            }
        })
}

proptest! {
    #![proptest_config(config(8192))]

    #[test]
    fn cdr_arbitrary_bytes_never_panic(bytes in cdr_noise()) {
        if let Err(e) = decode_joint_state(&bytes) {
            prop_assert!(e.to_string().contains("JointState"), "{}", e);
        }
        if let Err(e) = decode_float64_multi_array(&bytes) {
            prop_assert!(e.to_string().contains("Float64MultiArray"), "{}", e);
        }
    }

    #[test]
    fn cdr_corrupted_encodings_never_panic(
        m in joint_state(),
        a in multi_array(),
        flips in prop::collection::vec((any::<Index>(), any::<u8>()), 1..6),
    ) {
        for mut bytes in [encode_cdr(&m), encode_cdr(&a)] {
            let n = bytes.len();
            for (at, x) in &flips {
                bytes[at.index(n)] = *x;
            }
            let _ = decode_joint_state(&bytes);
            let _ = decode_float64_multi_array(&bytes);
        }
    }
}

proptest! {
    #![proptest_config(config(2048))]

    #[test]
    fn cdr_joint_state_round_trips(m in joint_state()) {
        let bytes = encode_cdr(&m);
        prop_assert_eq!(&bytes[..2], &[0u8, 1][..]);
        prop_assert_eq!((bytes.len() - 4) % 4, 0);
        let back = decode_joint_state(&bytes)
            .map_err(|e| TestCaseError::fail(format!("{e} for {m:?}")))?;
        same_joint_state(&m, &back)?;
        truncations_fail(&bytes, "JointState", decode_joint_state)?;
    }

    #[test]
    fn cdr_multi_array_round_trips(a in multi_array()) {
        let bytes = encode_cdr(&a);
        prop_assert_eq!((bytes.len() - 4) % 4, 0);
        let back = decode_float64_multi_array(&bytes)
            .map_err(|e| TestCaseError::fail(format!("{e} for {a:?}")))?;
        prop_assert_eq!(&a.layout, &back.layout);
        prop_assert_eq!(bits(&a.data), bits(&back.data));
        truncations_fail(&bytes, "Float64MultiArray", decode_float64_multi_array)?;
    }
}
