//! Bounded, deterministic property tests ("fuzzing") of every input boundary:
//!
//! 1. URDF loading: arbitrary bytes / UTF-8 / XML-ish text, and mutations of the real
//!    `urdf/dual_arm.urdf` (span deletion and duplication, number replacement, joint type swaps,
//!    link renames, extra links hung off the chain): never a panic, every error names the file
//!    and the element, every accepted model has positive finite masses and finite, symmetric
//!    CRBA / finite ABA, also when the numbers are finite but absurd (offsets of 1e70 m, masses
//!    of 1e300 kg: refused by name, beyond `MAX_OFFSET_M`, `MAX_MASS_KG`, `MAX_INERTIA_KG_M2`).
//! 2. (CDR decoding: `crates/ros2-infra/tests/cdr_fuzz.rs`.)
//! 3. `JointInput::positions` and `command_to_model` against an independent oracle: whole
//!    acceptance with the right values, or refusal with the output untouched.
//! 4. `Controller::update` on wild measurement streams: never a panic, every output finite, the
//!    effort within the URDF limit, whether the call was accepted or refused.
//!
//! Runs are reproducible: a fixed RNG seed (override with `PROPTEST_RNG_SEED=<u64>` to explore)
//! and no failure-persistence files. Case counts are sized for well under a minute in release
//! (`cargo test --release --test fuzz_inputs`); `FUZZ_SCALE=<k>` multiplies them for longer runs.

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config as ProptestConfig, RngAlgorithm, RngSeed};
use std::f64::consts::FRAC_PI_2;
use std::sync::OnceLock;

use smcspo_core::control::estimator::EstimatorKind;
use smcspo_core::control::{Controller, Decoupling};
use smcspo_core::joints::{command_to_model, joint_order, JointInput, OwnedSample};
use smcspo_core::model::{self, ChainData, Model, ModelError};
use smcspo_core::params::Case;
use smcspo_core::scenario;

// ---------------------------------------------------------------------------------------------
// Configuration

const SEED: u64 = 0x5eed_2024_f022_1e55;

fn config(cases: u32) -> ProptestConfig {
    let base = ProptestConfig::default();
    let scale = std::env::var("FUZZ_SCALE")
        .ok()
        .and_then(|s| s.parse::<u32>().ok())
        .unwrap_or(1)
        .max(1);
    ProptestConfig {
        cases: cases * scale,
        failure_persistence: None,
        rng_algorithm: RngAlgorithm::ChaCha,
        // An explicit PROPTEST_RNG_SEED wins (to explore); otherwise the fixed seed.
        rng_seed: if std::env::var_os("PROPTEST_RNG_SEED").is_some() {
            base.rng_seed
        } else {
            RngSeed::Fixed(SEED)
        },
        max_shrink_time: 30_000,
        max_shrink_iters: 4096,
        ..base
    }
}

/// Doubles of every class: mostly ordinary, plus zeros, extremes, subnormals, infinities and
/// NaNs with arbitrary payloads.
fn wild_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => -10.0..10.0f64,
        1 => any::<f64>(),
        1 => any::<u64>().prop_map(f64::from_bits),
        1 => prop::sample::select(vec![
            0.0,
            -0.0,
            f64::NAN,
            -f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            5e-324,
            1e300,
            -1e300,
        ]),
    ]
}

// ---------------------------------------------------------------------------------------------
// 1. URDF loading

const URDF_FILE: &str = "fuzz/mutated_dual_arm.urdf";
const ARMS: [(&str, &str); 2] = [("left", "left_ee"), ("right", "right_ee")];

fn real_urdf() -> &'static str {
    static TEXT: OnceLock<String> = OnceLock::new();
    TEXT.get_or_init(|| {
        let t = std::fs::read_to_string(scenario::default_urdf()).expect("read urdf/dual_arm.urdf");
        assert!(
            t.is_ascii(),
            "the mutators index bytes: the URDF must stay ASCII"
        );
        t
    })
}

fn build(text: &str) -> Result<Model, ModelError> {
    model::build(URDF_FILE, text, &ARMS, model::GRAVITY)
}

/// The error names the file and one of the element kinds.
fn check_error(e: &ModelError) -> Result<(), TestCaseError> {
    let msg = e.to_string();
    prop_assert!(
        msg.contains(URDF_FILE),
        "error does not name the file: {msg}"
    );
    prop_assert!(
        ["link '", "joint '", "arm '", "not a valid URDF"]
            .iter()
            .any(|k| msg.contains(k)),
        "error names no element: {msg}"
    );
    Ok(())
}

/// An accepted model is physically sane and its dynamics are finite at `q`, `v`, `tau`.
fn check_model(m: &Model, q: &[f64], v: &[f64], tau: &[f64]) -> Result<(), TestCaseError> {
    prop_assert_eq!(m.chains.len(), 2);
    for chain in &m.chains {
        let n = chain.nv();
        prop_assert!(
            n >= 1 && n <= q.len(),
            "chain {} has {n} joints",
            chain.name
        );
        for (j, b) in chain.joints.iter().zip(&chain.bodies) {
            prop_assert!(
                // A massless body between two joints is valid; the loader checks that the mass
                // matrix is positive-definite instead.
                b.mass.is_finite() && b.mass >= 0.0,
                "joint {}: body mass {}",
                j.name,
                b.mass
            );
            prop_assert!(
                b.com
                    .iter()
                    .chain(b.inertia_com.iter())
                    .all(|x| x.is_finite()),
                "joint {}: body com {} / inertia {} not finite",
                j.name,
                sci(b.com.as_slice()),
                sci(b.inertia_com.as_slice())
            );
        }
        let mut data = ChainData::new(chain);
        let mass = model::crba(chain, &mut data, &q[..n]).clone();
        prop_assert!(
            mass.iter().all(|x| x.is_finite()),
            "chain {}: crba not finite at q = {:?}: {}",
            chain.name,
            &q[..n],
            sci(mass.as_slice())
        );
        for r in 0..n {
            for c in 0..n {
                prop_assert!(
                    mass[(r, c)].to_bits() == mass[(c, r)].to_bits(),
                    "chain {}: crba not symmetric: {}",
                    chain.name,
                    sci(mass.as_slice())
                );
            }
        }
        let ddq = model::aba(chain, &mut data, &q[..n], &v[..n], &tau[..n], None);
        prop_assert!(
            ddq.iter().all(|x| x.is_finite()),
            "chain {}: aba not finite at q = {:?}, v = {:?}, tau = {:?}: {:?}",
            chain.name,
            &q[..n],
            &v[..n],
            &tau[..n],
            sci(ddq.as_slice())
        );
    }
    Ok(())
}

/// Numbers in scientific notation (a 1e300 printed in full is 300 digits).
fn sci(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.3e}")).collect();
    format!("[{}]", parts.join(", "))
}

#[derive(Clone, Debug)]
enum Mutation {
    /// Delete `len` bytes at `at`.
    Delete { at: Index, len: usize },
    /// Copy `len` bytes from `from` and insert them at `to`.
    Duplicate { from: Index, len: usize, to: Index },
    /// Replace the `which`-th numeric token by `with`.
    Number { which: Index, with: String },
    /// Set the `which`-th joint's type.
    JointType { which: Index, to: &'static str },
    /// Add a link with inertia, attached to an existing link.
    AddBranch(Branch),
    /// Rename the `which`-th link: everywhere, or only the `occurrence`-th mention.
    RenameLink {
        which: Index,
        to: NewName,
        everywhere: bool,
        occurrence: Index,
    },
}

/// A link hung off an existing link by its own joint (a sensor, a bracket, a second branch).
#[derive(Clone, Debug)]
struct Branch {
    parent: Index,
    joint_type: &'static str,
    xyz: [String; 3],
    rpy: [String; 3],
    mass: String,
    com_x: String,
}

#[derive(Clone, Debug)]
enum NewName {
    Fresh(String),
    /// The name of another link (a collision).
    Existing(Index),
}

/// Replacements for a number that a loader must either refuse or turn into a sane model:
/// non-finite, negative, zero, tiny, moderately large, malformed text.
fn number_text() -> BoxedStrategy<String> {
    prop_oneof![
        prop::sample::select(vec![
            "NaN",
            "nan",
            "-nan",
            "inf",
            "-inf",
            "Infinity",
            "+inf",
            "1e309",
            "1e400",
            "-1e400",
            "1e-320",
            "5e-324",
            "0",
            "-0",
            "0.0",
            "-1",
            "-0.343085",
            "1e-12",
            "1e6",
            "-1e6",
            "",
            " ",
            "abc",
            "0x10",
            "1,5",
            "1 2",
            "1 2 3 4",
            "--1",
            "1e",
            ".",
            "-",
        ])
        .prop_map(str::to_string),
        (-1e6..1e6f64).prop_map(|x| format!("{x}")),
        (-1.0..1.0f64).prop_map(|x| format!("{x:e}")),
        (-1e6..0.0f64).prop_map(|x| format!("{x}")),
        "[ -!#-;=?-~]{0,12}",
    ]
    .boxed()
}

/// Finite numbers far beyond any robot (|x| from 1e6 to 1e308).
fn huge_number_text() -> BoxedStrategy<String> {
    prop_oneof![
        prop::sample::select(vec![
            "1e308",
            "-1e308",
            "1.7976931348623157e308",
            "1e155",
            "1e100"
        ])
        .prop_map(str::to_string),
        (6.0..308.0f64).prop_map(|e| format!("{:e}", 10f64.powf(e))),
        (6.0..308.0f64).prop_map(|e| format!("{:e}", -(10f64.powf(e)))),
    ]
    .boxed()
}

fn mutation(numbers: BoxedStrategy<String>) -> impl Strategy<Value = Mutation> {
    let span = prop_oneof![3 => 1usize..16, 2 => 16usize..200, 1 => 200usize..2000];
    // Mostly plausible numbers, so that one wild value is not hidden behind a parse error.
    let n = || {
        prop_oneof![
            6 => (-1.0..1.0f64).prop_map(|x| format!("{x}")),
            1 => numbers.clone(),
        ]
    };
    let branch = (
        any::<Index>(),
        prop::sample::select(vec![
            "fixed",
            "fixed",
            "fixed",
            "revolute",
            "prismatic",
            "floating",
        ]),
        [n(), n(), n()],
        [n(), n(), n()],
        prop_oneof![
            Just("0.1".to_string()),
            Just("0".to_string()),
            numbers.clone()
        ],
        n(),
    )
        .prop_map(|(parent, joint_type, xyz, rpy, mass, com_x)| {
            Mutation::AddBranch(Branch {
                parent,
                joint_type,
                xyz,
                rpy,
                mass,
                com_x,
            })
        });
    prop_oneof![
        2 => branch,
        2 => (any::<Index>(), span.clone()).prop_map(|(at, len)| Mutation::Delete { at, len }),
        2 => (any::<Index>(), span, any::<Index>())
            .prop_map(|(from, len, to)| Mutation::Duplicate { from, len, to }),
        4 => (any::<Index>(), numbers).prop_map(|(which, with)| Mutation::Number { which, with }),
        2 => (
            any::<Index>(),
            prop::sample::select(vec![
                "revolute", "continuous", "prismatic", "fixed", "floating", "planar", "spherical",
                "", "Revolute",
            ])
        )
            .prop_map(|(which, to)| Mutation::JointType { which, to }),
        2 => (
            any::<Index>(),
            prop_oneof![
                "[a-z_]{0,10}".prop_map(NewName::Fresh),
                Just(NewName::Fresh("world".into())),
                Just(NewName::Fresh("left_ee".into())),
                any::<Index>().prop_map(NewName::Existing),
            ],
            any::<bool>(),
            any::<Index>()
        )
            .prop_map(|(which, to, everywhere, occurrence)| Mutation::RenameLink {
                which,
                to,
                everywhere,
                occurrence
            }),
    ]
}

/// Byte ranges of the numeric tokens (between quotes, spaces or tag punctuation).
fn number_tokens(text: &str) -> Vec<(usize, usize)> {
    let is_delim =
        |b: u8| b == b'"' || b == b'\'' || b.is_ascii_whitespace() || b"<>=/".contains(&b);
    let bytes = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if is_delim(bytes[i]) {
            i += 1;
            continue;
        }
        let start = i;
        while i < bytes.len() && !is_delim(bytes[i]) {
            i += 1;
        }
        if text[start..i].parse::<f64>().is_ok() {
            out.push((start, i));
        }
    }
    out
}

/// Byte ranges of the values of `type="…"` of the joints.
fn joint_type_values(text: &str) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(k) = text[from..].find("<joint") {
        let tag = from + k;
        let end = text[tag..].find('>').map_or(text.len(), |e| tag + e);
        if let Some(t) = text[tag..end].find("type=\"") {
            let s = tag + t + 6;
            if let Some(e) = text[s..end].find('"') {
                out.push((s, s + e));
            }
        }
        from = tag + 6;
    }
    out
}

fn link_names(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(k) = text[from..].find("<link name=\"") {
        let s = from + k + 12;
        if let Some(e) = text[s..].find('"') {
            out.push(text[s..s + e].to_string());
        }
        from = s;
    }
    out
}

fn apply(text: &mut String, m: &Mutation) {
    let len = text.len();
    match m {
        Mutation::Delete { at, len: n } => {
            if len == 0 {
                return;
            }
            let a = at.index(len);
            let b = (a + n).min(len);
            text.replace_range(a..b, "");
        }
        Mutation::Duplicate { from, len: n, to } => {
            if len == 0 {
                return;
            }
            let a = from.index(len);
            let b = (a + n).min(len);
            let piece = text[a..b].to_string();
            let t = to.index(len + 1);
            text.insert_str(t, &piece);
        }
        Mutation::Number { which, with } => {
            let toks = number_tokens(text);
            if toks.is_empty() {
                return;
            }
            let (a, b) = toks[which.index(toks.len())];
            text.replace_range(a..b, with);
        }
        Mutation::JointType { which, to } => {
            let vals = joint_type_values(text);
            if vals.is_empty() {
                return;
            }
            let (a, b) = vals[which.index(vals.len())];
            text.replace_range(a..b, to);
        }
        Mutation::AddBranch(b) => {
            let names = link_names(text);
            let Some(end) = text.rfind("</robot>") else {
                return;
            };
            if names.is_empty() {
                return;
            }
            let parent = &names[b.parent.index(names.len())];
            let k = text.matches("<link name=\"fz_branch_").count();
            let (m, c) = (&b.mass, &b.com_x);
            let [x, y, z] = &b.xyz;
            let [r, p, w] = &b.rpy;
            let piece = format!(
                "<link name=\"fz_branch_{k}\"><inertial><origin xyz=\"{c} 0 0\"/><mass value=\"{m}\"/>\
                 <inertia ixx=\"1e-4\" ixy=\"0\" ixz=\"0\" iyy=\"1e-4\" iyz=\"0\" izz=\"1e-4\"/></inertial></link>\n\
                 <joint name=\"fz_branch_joint_{k}\" type=\"{t}\"><parent link=\"{parent}\"/>\
                 <child link=\"fz_branch_{k}\"/><origin xyz=\"{x} {y} {z}\" rpy=\"{r} {p} {w}\"/>\
                 <axis xyz=\"0 0 1\"/></joint>\n",
                t = b.joint_type
            );
            text.insert_str(end, &piece);
        }
        Mutation::RenameLink {
            which,
            to,
            everywhere,
            occurrence,
        } => {
            let names = link_names(text);
            if names.is_empty() {
                return;
            }
            let old = &names[which.index(names.len())];
            let new = match to {
                NewName::Fresh(s) => s.clone(),
                NewName::Existing(i) => names[i.index(names.len())].clone(),
            };
            let (old_q, new_q) = (format!("\"{old}\""), format!("\"{new}\""));
            if *everywhere {
                *text = text.replace(&old_q, &new_q);
            } else {
                let hits: Vec<usize> = text.match_indices(&old_q).map(|(i, _)| i).collect();
                if !hits.is_empty() {
                    let at = hits[occurrence.index(hits.len())];
                    text.replace_range(at..at + old_q.len(), &new_q);
                }
            }
        }
    }
    debug_assert!(text.is_ascii());
}

/// A small XML grammar that reaches past the XML parser into the model builder.
fn xmlish() -> impl Strategy<Value = String> {
    let name = prop::sample::select(vec!["a", "b", "c", "left_ee", "right_ee", "world", ""]);
    let num = prop_oneof![
        Just("1".to_string()),
        Just("0".to_string()),
        Just("-1".to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        (-2.0..2.0f64).prop_map(|x| format!("{x}")),
    ];
    let link = (
        name.clone(),
        proptest::option::of((num.clone(), num.clone(), num.clone())),
    )
        .prop_map(|(n, inertial)| match inertial {
            None => format!("<link name=\"{n}\"/>"),
            Some((m, i, x)) => format!(
                "<link name=\"{n}\"><inertial><origin xyz=\"{x} 0 0\"/><mass value=\"{m}\"/>\
                 <inertia ixx=\"{i}\" ixy=\"0\" ixz=\"0\" iyy=\"{i}\" iyz=\"0\" izz=\"{i}\"/>\
                 </inertial></link>"
            ),
        });
    let jtype = prop::sample::select(vec![
        "revolute",
        "continuous",
        "prismatic",
        "fixed",
        "floating",
        "planar",
    ]);
    let joint = (
        name.clone(),
        jtype,
        name.clone(),
        name,
        num.clone(),
        num.clone(),
        num,
    )
        .prop_map(|(n, t, p, c, ax, lo, hi)| {
            format!(
                "<joint name=\"j{n}{p}{c}\" type=\"{t}\"><parent link=\"{p}\"/><child link=\"{c}\"/>\
                 <axis xyz=\"0 {ax} 1\"/><limit lower=\"{lo}\" upper=\"{hi}\" effort=\"1\" velocity=\"1\"/></joint>"
            )
        });
    (
        prop::collection::vec(link, 0..6),
        prop::collection::vec(joint, 0..6),
    )
        .prop_map(|(links, joints)| {
            format!(
                "<?xml version=\"1.0\"?><robot name=\"r\">{}{}</robot>",
                links.concat(),
                joints.concat()
            )
        })
}

fn joint_samples() -> impl Strategy<Value = (Vec<f64>, Vec<f64>, Vec<f64>)> {
    let v = || prop::collection::vec(-10.0..10.0f64, 16);
    (v(), v(), v())
}

proptest! {
    #![proptest_config(config(8192))]

    #[test]
    fn urdf_arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        let text = String::from_utf8_lossy(&bytes);
        if let Err(e) = build(&text) {
            check_error(&e)?;
        }
    }

    #[test]
    fn urdf_arbitrary_utf8_never_panics(text in any::<String>()) {
        if let Err(e) = build(&text) {
            check_error(&e)?;
        }
    }

    #[test]
    fn urdf_xmlish_never_panics((text, (q, v, tau)) in (xmlish(), joint_samples())) {
        match build(&text) {
            Err(e) => check_error(&e)?,
            Ok(m) => check_model(&m, &q, &v, &tau)?,
        }
    }
}

fn mutated(muts: &[Mutation]) -> String {
    let mut text = real_urdf().to_string();
    for m in muts {
        apply(&mut text, m);
    }
    text
}

fn any_number_text() -> BoxedStrategy<String> {
    prop_oneof![3 => number_text(), 1 => huge_number_text()].boxed()
}

proptest! {
    #![proptest_config(config(4096))]

    /// Any mutation, huge numbers included: no panic, and a refusal names file and element.
    #[test]
    fn urdf_mutations_never_panic_and_errors_are_named(
        muts in prop::collection::vec(mutation(any_number_text()), 1..5),
    ) {
        if let Err(e) = build(&mutated(&muts)) {
            check_error(&e)?;
        }
    }

    /// Mutations whose numbers are invalid or physically plausible: an accepted model is sane.
    #[test]
    fn urdf_mutations_accepted_models_are_sane(
        muts in prop::collection::vec(mutation(number_text()), 1..5),
        (q, v, tau) in joint_samples(),
    ) {
        match build(&mutated(&muts)) {
            Err(e) => check_error(&e)?,
            Ok(m) => check_model(&m, &q, &v, &tau)?,
        }
    }
}

proptest! {
    #![proptest_config(config(1024))]

    /// Finite but absurd magnitudes: refused by name, or a model whose dynamics stay finite.
    #[test]
    fn urdf_huge_numbers_accepted_models_are_sane(
        muts in prop::collection::vec(mutation(huge_number_text()), 1..3),
        (q, v, tau) in joint_samples(),
    ) {
        match build(&mutated(&muts)) {
            Err(e) => check_error(&e)?,
            Ok(m) => check_model(&m, &q, &v, &tau)?,
        }
    }
}

/// The minimal inputs the mutation properties found, kept as plain regression tests.
/// A non-finite `<inertial><origin>` (xyz or rpy) is accepted (at 511e603), giving a NaN centre of
/// mass and NaN dynamics: `link_inertia` checks mass and tensor but not the origin.
#[test]
fn urdf_non_finite_inertial_origin_is_refused() {
    let inert = "<origin xyz=\"0.1 0 0\" rpy=\"0 0 0\"/>\n      <mass";
    assert!(real_urdf().contains(inert));
    for v in ["nan", "inf", "-inf"] {
        for bad in [
            format!("<origin xyz=\"{v} 0 0\" rpy=\"0 0 0\"/>\n      <mass"),
            format!("<origin xyz=\"0.1 0 0\" rpy=\"0 {v} 0\"/>\n      <mass"),
        ] {
            let text = real_urdf().replacen(inert, &bad, 1);
            match build(&text) {
                Ok(m) => panic!(
                    "accepted {bad:?}: body com {:?}",
                    m.chains[0].bodies[0].com.as_slice()
                ),
                Err(e) => {
                    let msg = e.to_string();
                    assert!(
                        msg.contains(URDF_FILE) && msg.contains("link 'left_link_1'"),
                        "{msg}"
                    );
                }
            }
        }
    }
}

/// A fixed link hung off the chain with a non-finite `<origin>` is merged into the moving body
/// with a NaN inertia (at 511e603): `merge_fixed_branches` does not check the origin.
#[test]
fn urdf_non_finite_branch_origin_is_refused() {
    let end = real_urdf().rfind("</robot>").unwrap();
    for origin in [
        "xyz=\"nan 0 0\" rpy=\"0 0 0\"",
        "xyz=\"0 0 0\" rpy=\"0 inf 0\"",
    ] {
        let mut text = real_urdf().to_string();
        text.insert_str(
            end,
            &format!(
                "<link name=\"sensor\"><inertial><mass value=\"0.1\"/><inertia ixx=\"1e-4\" ixy=\"0\" \
                 ixz=\"0\" iyy=\"1e-4\" iyz=\"0\" izz=\"1e-4\"/></inertial></link>\
                 <joint name=\"sensor_joint\" type=\"fixed\"><parent link=\"left_link_2\"/>\
                 <child link=\"sensor\"/><origin {origin}/></joint>"
            ),
        );
        match build(&text) {
            Ok(m) => panic!(
                "accepted a branch at <origin {origin}>: left_joint_2 body com {:?}",
                m.chains[0].bodies[1].com.as_slice()
            ),
            Err(e) => {
                let msg = e.to_string();
                assert!(
                    msg.contains(URDF_FILE) && msg.contains("joint 'sensor_joint'"),
                    "{msg}"
                );
            }
        }
    }
}

/// Finite but absurd placements (they overflowed the dynamics before the loader had bounds):
/// refused, naming the file and the element.
#[test]
fn urdf_far_placements_are_refused() {
    let cases = [
        // zero-mass tip link merged 1e155 m away: 0 * inf in Inertia::add -> NaN inertia
        (
            "<child link=\"left_ee\"/>\n    <origin xyz=\"0.2 0 0\"",
            "<child link=\"left_ee\"/>\n    <origin xyz=\"1e155 0 0\"",
        ),
        // a joint 1e70 m from its parent: ABA overflows (CRBA from 1e155)
        (
            "<child link=\"left_link_2\"/>\n    <origin xyz=\"0.2 0 0\"",
            "<child link=\"left_link_2\"/>\n    <origin xyz=\"1e70 0 0\"",
        ),
        // a centre of mass 1e155 m away
        (
            "<origin xyz=\"0.1 0 0\" rpy=\"0 0 0\"/>\n      <mass",
            "<origin xyz=\"1e155 0 0\" rpy=\"0 0 0\"/>\n      <mass",
        ),
    ];
    let q = [0.3; 16];
    let z = [0.0; 16];
    for (from, to) in cases {
        assert!(real_urdf().contains(from));
        match build(&real_urdf().replacen(from, to, 1)) {
            Ok(m) => panic!("{to}: accepted ({:?})", check_model(&m, &q, &z, &z)),
            Err(e) => {
                let msg = e.to_string();
                assert!(
                    msg.contains(URDF_FILE) && msg.contains("is beyond"),
                    "{to}: {msg}"
                );
            }
        }
    }
}

#[test]
fn urdf_unmutated_is_accepted() {
    let m = build(real_urdf()).expect("the real URDF builds");
    assert_eq!(m.nv(), 6);
    // the mutators find what they are meant to mutate
    assert!(number_tokens(real_urdf()).len() > 50);
    assert_eq!(joint_type_values(real_urdf()).len(), 10);
    assert_eq!(link_names(real_urdf()).len(), 11);
}

// ---------------------------------------------------------------------------------------------
// 3. Validation of joint_states and effort commands

const MODEL_JOINTS: [&str; 6] = [
    "left_joint_1",
    "left_joint_2",
    "left_joint_3",
    "right_joint_1",
    "right_joint_2",
    "right_joint_3",
];

fn model_joints() -> Vec<String> {
    MODEL_JOINTS.iter().map(|s| s.to_string()).collect()
}

fn joint_name() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => prop::sample::select(MODEL_JOINTS.to_vec()).prop_map(str::to_string),
        1 => prop::sample::select(vec![
            "left_joint_4", "right_joint_0", "gripper", "", "left_joint_1 ", "LEFT_JOINT_1",
            "関節", "left_joint_1\0",
        ])
        .prop_map(str::to_string),
        1 => "[a-z_0-9]{0,300}",
    ]
}

/// A layout: sometimes a shuffled superset of the model's joints (the usual case), sometimes
/// arbitrary names (subsets, duplicates, foreign names).
fn layout() -> impl Strategy<Value = Vec<String>> {
    prop_oneof![
        2 => (Just(model_joints()), prop::collection::vec(joint_name(), 0..3))
            .prop_map(|(mut v, extra)| {
                v.extend(extra);
                v
            })
            .prop_shuffle(),
        1 => prop::collection::vec(joint_name(), 0..10),
    ]
}

/// Length of an array for `n` names: usually `n`, sometimes empty or off.
fn array_len(optional: bool) -> impl Strategy<Value = Option<usize>> {
    prop_oneof![
        8 => Just(None), // n
        if optional { 3 } else { 1 } => Just(Some(0)),
        1 => (0usize..12).prop_map(Some),
    ]
}

#[derive(Clone, Debug)]
struct MsgSpec {
    layout: Index,
    lens: [Option<usize>; 3],
    values: Vec<f64>,
}

fn msg_spec() -> impl Strategy<Value = MsgSpec> {
    let value = prop_oneof![
        12 => -10.0..10.0f64,
        1 => wild_f64(),
    ];
    (
        any::<Index>(),
        (array_len(false), array_len(true), array_len(true)),
        prop::collection::vec(value, 36),
    )
        .prop_map(|(layout, (p, v, e), values)| MsgSpec {
            layout,
            lens: [p, v, e],
            values,
        })
}

/// A joint sample as a message carries it.
type JointState = OwnedSample;

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn make_msg(layouts: &[Vec<String>], s: &MsgSpec) -> JointState {
    let name = layouts[s.layout.index(layouts.len())].clone();
    let n = name.len();
    let mut vals = s.values.iter().copied().cycle();
    let mut arr = |len: Option<usize>| -> Vec<f64> {
        (0..len.unwrap_or(n))
            .map(|_| vals.next().unwrap())
            .collect()
    };
    JointState {
        position: arr(s.lens[0]),
        velocity: arr(s.lens[1]),
        effort: arr(s.lens[2]),
        names: name,
    }
}

/// What `positions` must do, worked out independently: `Some(out)` to accept.
fn oracle(model: &[String], m: &JointState) -> Option<Vec<f64>> {
    let n = m.names.len();
    if n == 0 || m.position.len() != n {
        return None;
    }
    if [&m.velocity, &m.effort]
        .iter()
        .any(|v| !v.is_empty() && v.len() != n)
    {
        return None;
    }
    for (i, a) in m.names.iter().enumerate() {
        if m.names[i + 1..].contains(a) {
            return None;
        }
    }
    let mut out = Vec::new();
    for want in model {
        let i = m.names.iter().position(|x| x == want)?;
        let fin = |v: &Vec<f64>| v.get(i).is_none_or(|x| x.is_finite());
        if !m.position[i].is_finite() || !fin(&m.velocity) || !fin(&m.effort) {
            return None;
        }
        out.push(m.position[i]);
    }
    Some(out)
}

proptest! {
    #![proptest_config(config(4096))]

    #[test]
    fn joint_states_are_taken_whole_or_refused_whole(
        layouts in prop::collection::vec(layout(), 1..4),
        specs in prop::collection::vec(msg_spec(), 1..12),
    ) {
        let model = model_joints();
        let mut input = JointInput::new(model.clone());
        let mut out = [1001.0, 1002.0, 1003.0, 1004.0, 1005.0, 1006.0];
        for (step, s) in specs.iter().enumerate() {
            let msg = make_msg(&layouts, s);
            let before = out;
            let got = input.positions(&msg.view(), &mut out);
            let want = oracle(&model, &msg);
            match (&got, &want) {
                (Ok(()), Some(w)) => {
                    prop_assert!(out.iter().all(|x| x.is_finite()), "step {step}: {out:?}");
                    prop_assert_eq!(bits(&out), bits(w), "step {}: {:?}", step, msg);
                }
                (Err(e), None) => {
                    prop_assert_eq!(
                        bits(&out),
                        bits(&before),
                        "step {}: refused ({}) but the output changed from {:?} to {:?}; message {:?}",
                        step, e, before, out, msg
                    );
                }
                (Ok(()), None) => prop_assert!(false, "step {step}: accepted a bad message {msg:?}"),
                (Err(e), Some(_)) => prop_assert!(false, "step {step}: refused ({e}) a good message {msg:?}"),
            }
        }
    }

    #[test]
    fn joint_order_accepts_exactly_the_permutations(
        joints in prop_oneof![
            Just(model_joints()).prop_shuffle(),
            prop::collection::vec(joint_name(), 0..9),
        ],
    ) {
        let model = model_joints();
        let got = joint_order(&joints, &model);
        let mut sorted = joints.clone();
        sorted.sort();
        let mut msorted = model.clone();
        msorted.sort();
        let is_perm = sorted == msorted;
        prop_assert_eq!(got.is_ok(), is_perm, "{:?} -> {:?}", joints, got);
        if let Ok(order) = got {
            for (j, &k) in joints.iter().zip(&order) {
                prop_assert_eq!(j, &model[k]);
            }
        }
    }

    #[test]
    fn commands_are_taken_whole_or_refused_whole(
        joints in Just(model_joints()).prop_shuffle(),
        data in prop_oneof![
            4 => prop::collection::vec(-10.0..10.0f64, 6),
            2 => prop::collection::vec(prop_oneof![8 => -10.0..10.0f64, 1 => wild_f64()], 6),
            1 => prop::collection::vec(wild_f64(), 0..10),
        ],
    ) {
        let model = model_joints();
        let order = joint_order(&joints, &model).unwrap();
        let mut out = [1001.0, 1002.0, 1003.0, 1004.0, 1005.0, 1006.0];
        let before = out;
        let ok = data.len() == 6 && data.iter().all(|x| x.is_finite());
        match command_to_model(&data, &order, &model, &mut out) {
            Ok(()) => {
                prop_assert!(ok, "accepted {:?}", data);
                prop_assert!(out.iter().all(|x| x.is_finite()));
                for (i, &k) in order.iter().enumerate() {
                    prop_assert_eq!(out[k].to_bits(), data[i].to_bits());
                }
            }
            Err(e) => {
                prop_assert!(!ok, "refused ({}) {:?}", e, data);
                prop_assert_eq!(bits(&out), bits(&before));
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 4. The controller on wild measurement streams

fn setup() -> &'static scenario::Setup {
    static SETUP: OnceLock<scenario::Setup> = OnceLock::new();
    SETUP.get_or_init(|| scenario::setup(Case::IV.as_str(), None, None).expect("case IV setup"))
}

const HOME: [f64; 6] = [-FRAC_PI_2, FRAC_PI_2, 0.0, -FRAC_PI_2, FRAC_PI_2, 0.0];
const EFFORT_LIMIT: f64 = 10.0;

#[derive(Clone, Debug)]
enum Stamp {
    /// Previous stamp plus this step.
    Step(f64),
    /// This absolute value.
    At(f64),
}

#[derive(Clone, Debug)]
enum Op {
    Update { stamp: Stamp, dq: Vec<f64> },
    Reset,
    RestartObservers,
    SafeEffort(bool),
}

fn stamp() -> impl Strategy<Value = Stamp> {
    prop_oneof![
        12 => Just(Stamp::Step(0.001)),
        4 => (1e-6..0.05f64).prop_map(Stamp::Step),
        2 => Just(Stamp::Step(0.0)),
        2 => (-10.0..0.0f64).prop_map(Stamp::Step),
        2 => prop_oneof![0.05..10.0f64, 10.0..1e9f64, Just(1e300)].prop_map(Stamp::Step),
        1 => wild_f64().prop_map(Stamp::At),
    ]
}

/// Offsets from the home posture (so that most streams look like an arm moving a little).
fn offsets() -> impl Strategy<Value = Vec<f64>> {
    let element = prop_oneof![
        24 => -0.01..0.01f64,
        4 => -4.0..4.0f64,
        1 => -1e6..1e6f64,
        1 => wild_f64(),
    ];
    prop_oneof![
        30 => prop::collection::vec(element, 6),
        1 => prop::collection::vec(-0.01..0.01f64, 0..9),
    ]
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        40 => (stamp(), offsets()).prop_map(|(stamp, dq)| Op::Update { stamp, dq }),
        1 => Just(Op::Reset),
        1 => Just(Op::RestartObservers),
        1 => any::<bool>().prop_map(Op::SafeEffort),
    ]
}

fn check_outputs(c: &Controller, what: &str) -> Result<(), TestCaseError> {
    let o = c.output();
    // The desired state is finite for any time a ROS stamp can carry (|t| < 2^31 s on the
    // reference clock). Beyond ~1.7e154 s the exponential reference gives 0 * inf = NaN.
    if c.reference_time(o.t).abs() < 2f64.powi(31) {
        prop_assert!(
            o.q_des.iter().chain(&o.qd_des).all(|x| x.is_finite()),
            "{what}: desired state not finite at t = {}: {:?} {:?}",
            o.t,
            o.q_des,
            o.qd_des
        );
    }
    for (field, v) in [
        ("effort", &o.effort),
        ("tau_ext", &o.tau_ext),
        ("q_hat", &o.q_hat),
        ("qd_hat", &o.qd_hat),
        ("psi_hat", &o.psi_hat),
    ] {
        prop_assert_eq!(v.len(), 6, "{}: {}", what, field);
        prop_assert!(
            v.iter().all(|x| x.is_finite()),
            "{what}: {field} not finite: {v:?}"
        );
    }
    prop_assert!(
        o.effort.iter().all(|x| x.abs() <= EFFORT_LIMIT),
        "{what}: effort beyond the limit: {:?}",
        o.effort
    );
    for (i, w) in o.wrench.iter().enumerate() {
        prop_assert!(w.is_finite(), "{what}: wrench of arm {i} not finite: {w:?}");
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(1536))]

    #[test]
    fn controller_survives_wild_measurements(
        estimator in prop::sample::select(vec![EstimatorKind::Spo, EstimatorKind::Momentum]),
        decoupling in prop::sample::select(vec![Decoupling::Model, Decoupling::Paper]),
        t0 in prop_oneof![Just(0.0), -1e6..1e6f64],
        ops in prop::collection::vec(op(), 1..150),
    ) {
        let s = setup().clone();
        let mut control = s.control;
        control.estimator = estimator;
        control.decoupling = decoupling;
        let mut c = Controller::new(s.model, control).expect("controller");
        let mut t = t0;
        for (step, op) in ops.iter().enumerate() {
            match op {
                Op::Update { stamp, dq } => {
                    t = match stamp {
                        Stamp::Step(dt) => t + dt,
                        Stamp::At(x) => *x,
                    };
                    let q: Vec<f64> = if dq.len() == 6 {
                        HOME.iter().zip(dq).map(|(h, d)| h + d).collect()
                    } else {
                        dq.clone()
                    };
                    let r = c.update(t, &q).map(|_| ()).map_err(|e| e.to_string());
                    check_outputs(&c, &format!("step {step}: update({t}, {q:?}) -> {r:?}"))?;
                    // a refused stamp must not poison the next one
                    if !t.is_finite() {
                        t = t0;
                    }
                }
                Op::Reset => {
                    c.reset();
                    check_outputs(&c, &format!("step {step}: reset"))?;
                }
                Op::RestartObservers => {
                    c.restart_observers();
                    check_outputs(&c, &format!("step {step}: restart_observers"))?;
                }
                Op::SafeEffort(g) => {
                    let e = c.safe_effort(*g).to_vec();
                    prop_assert!(
                        e.iter().all(|x| x.is_finite() && x.abs() <= EFFORT_LIMIT),
                        "step {step}: safe_effort({g}) = {e:?}"
                    );
                    check_outputs(&c, &format!("step {step}: safe_effort"))?;
                }
            }
        }
    }
}
