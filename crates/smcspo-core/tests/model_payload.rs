//! Payloads merged into the carrying body equal the same mass written into the URDF as a fixed
//! link (an independent path through the loader), locked branches re-merge with them, and every
//! refusal names the entry and why.

mod common;

use common::dynamics;
use smcspo_core::model::{self, Model, Payload};

/// Two revolute joints about different axes, a hand fixed past the last, a tool frame on the
/// hand, and optionally a payload link fixed to the tool frame at `payload_origin`.
fn arm_urdf(payload: Option<(&str, &str)>) -> String {
    let payload = payload.map_or(String::new(), |(origin, inertial)| {
        format!(
            r#"<joint name="pl_joint" type="fixed"><parent link="tool"/><child link="pl"/>
    <origin {origin}/></joint>
  <link name="pl">{inertial}</link>"#
        )
    });
    format!(
        r#"<robot name="p">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="5" velocity="1"/></joint>
  <link name="l1"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.2 0 0" rpy="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="5" velocity="1"/></joint>
  <link name="l2"><inertial><origin xyz="0.1 0 0"/><mass value="0.5"/>
    <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial></link>
  <joint name="tool_joint" type="fixed"><parent link="l2"/><child link="tool"/>
    <origin xyz="0.2 0 0" rpy="0 0.5 0.2"/></joint>
  <link name="tool"/>
  {payload}
</robot>"#
    )
}

fn build(text: &str) -> Model {
    model::build("test.urdf", text, &[("arm", "tool")], model::GRAVITY).unwrap()
}

fn max_rel(a: &[f64], b: &[f64]) -> f64 {
    let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs() / scale))
}

#[test]
fn a_payload_equals_the_same_body_fixed_in_the_urdf() {
    let payload = Payload {
        link: "tool".into(),
        mass: 0.3,
        com: [0.02, -0.01, 0.03],
        inertia: [4e-4, 1e-5, -2e-5, 5e-4, 3e-5, 6e-4],
    };
    // The same body as a link: its inertial origin at the com, the tensor as given.
    let as_link = build(&arm_urdf(Some((
        r#"xyz="0 0 0""#,
        r#"<inertial><origin xyz="0.02 -0.01 0.03"/><mass value="0.3"/>
    <inertia ixx="4e-4" ixy="1e-5" ixz="-2e-5" iyy="5e-4" iyz="3e-5" izz="6e-4"/></inertial>"#,
    ))));
    let mut with_payload = build(&arm_urdf(None));
    let bare = dynamics(&with_payload, &[0.4, -0.7], &[1.1, -0.6]);
    with_payload
        .set_payloads(&[payload], "control.payload")
        .unwrap();
    for (q, v) in [([0.4, -0.7], [1.1, -0.6]), ([-1.2, 0.9], [0.0, 2.0])] {
        let a = dynamics(&as_link, &q, &v);
        let b = dynamics(&with_payload, &q, &v);
        assert!(max_rel(&a, &b) < 1e-12, "{a:?}\n{b:?}");
    }
    // The payload matters, and removing it gives the bare model back to the bit.
    let loaded = dynamics(&with_payload, &[0.4, -0.7], &[1.1, -0.6]);
    assert!(max_rel(&bare, &loaded) > 0.05);
    with_payload.set_payloads(&[], "control.payload").unwrap();
    assert_eq!(dynamics(&with_payload, &[0.4, -0.7], &[1.1, -0.6]), bare);
}

#[test]
fn payload_refusals_name_the_entry_and_leave_the_model_unchanged() {
    let mut m = build(&arm_urdf(None));
    let good = Payload {
        link: "tool".into(),
        mass: 0.1,
        com: [0.0; 3],
        inertia: [0.0; 6],
    };
    m.set_payloads(std::slice::from_ref(&good), "control.payload")
        .unwrap();
    let before = dynamics(&m, &[0.1, 0.2], &[0.3, 0.4]);
    let cases: Vec<(Payload, &str)> = vec![
        (
            Payload {
                mass: -0.1,
                ..good.clone()
            },
            "control.payload[1]: mass -0.1 must be positive",
        ),
        (
            Payload {
                mass: 0.0,
                ..good.clone()
            },
            "control.payload[1]: mass 0 must be positive",
        ),
        (
            Payload {
                link: "gripper".into(),
                ..good.clone()
            },
            "control.payload[1].link: no link 'gripper' in the model",
        ),
        (
            Payload {
                link: "base".into(),
                ..good.clone()
            },
            "control.payload[1].link: 'base' is fixed to the world: a payload there moves no joint",
        ),
        (
            Payload {
                inertia: [1e-3, 0.0, 0.0, 1e-3, 0.0, -1e-3],
                ..good.clone()
            },
            "control.payload[1]: inertia is not positive semi-definite",
        ),
        (
            Payload {
                inertia: [1e-4, 0.0, 0.0, 1e-4, 0.0, 1e-3],
                ..good.clone()
            },
            "control.payload[1]: inertia principal moments",
        ),
        (
            Payload {
                com: [f64::NAN, 0.0, 0.0],
                ..good.clone()
            },
            "control.payload[1].com: must be finite",
        ),
    ];
    for (bad, msg) in cases {
        let e = m
            .set_payloads(&[good.clone(), bad], "control.payload")
            .unwrap_err();
        let e = e.to_string();
        assert!(e.starts_with(msg), "{e}\n  expected: {msg}");
        assert_eq!(dynamics(&m, &[0.1, 0.2], &[0.3, 0.4]), before);
    }
}
