//! Moving joints off every arm's path are locked, `<mimic>` joints follow their leader, frames
//! and point masses load, and every refusal of the loader names the file, the element and why.
//! Pinocchio's `buildReducedModel` is the independent reference for real robots
//! (tests/python/test_robot_models.py); here the merge is checked against a hand-built URDF in
//! which the locked branch is replaced by fixed joints at the same position.

mod common;

use common::dynamics;
use smcspo_core::model::{self, LockError, Model};

/// One revolute arm joint carrying a hand with two prismatic fingers (the second mimics the
/// first, mirrored) and, past the tip, a revolute "wrist camera" branch.
fn gripper_urdf(finger_type: &str, finger_origin: &str) -> String {
    format!(
        r#"<robot name="g">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="5" velocity="1"/></joint>
  <link name="l1"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.2 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="5" velocity="1"/></joint>
  <link name="l2"><inertial><origin xyz="0.1 0 0"/><mass value="0.5"/>
    <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial></link>
  <joint name="hand_joint" type="fixed"><parent link="l2"/><child link="hand"/><origin xyz="0.2 0 0"/></joint>
  <link name="hand"><inertial><mass value="0.3"/>
    <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0003"/></inertial></link>
  <joint name="tcp_joint" type="fixed"><parent link="hand"/><child link="tcp"/><origin xyz="0.05 0 0"/></joint>
  <link name="tcp"/>
  <joint name="finger_l" type="{finger_type}"><parent link="hand"/><child link="fl"/>
    <origin xyz="0.03 {finger_origin} 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/></joint>
  <link name="fl"><inertial><origin xyz="0.01 0 0"/><mass value="0.1"/>
    <inertia ixx="0.00002" ixy="0" ixz="0" iyy="0.00002" iyz="0" izz="0.00002"/></inertial></link>
  <joint name="finger_r" type="{finger_type}"><parent link="hand"/><child link="fr"/>
    <origin xyz="0.03 -{finger_origin} 0"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/>
    <mimic joint="finger_l" multiplier="1" offset="0"/></joint>
  <link name="fr"><inertial><origin xyz="0.01 0 0"/><mass value="0.1"/>
    <inertia ixx="0.00002" ixy="0" ixz="0" iyy="0.00002" iyz="0" izz="0.00002"/></inertial></link>
  <joint name="cam_joint" type="revolute"><parent link="tcp"/><child link="cam"/>
    <origin xyz="0 0 0.02"/><axis xyz="1 0 0"/><limit lower="0.5" upper="1" effort="1" velocity="1"/></joint>
  <link name="cam"><inertial><origin xyz="0 0.02 0"/><mass value="0.05"/>
    <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/></inertial></link>
  <joint name="frame_joint" type="fixed"><parent link="cam"/><child link="cam_optical"/><origin xyz="0 0 0.01"/></joint>
  <link name="cam_optical"/>
</robot>"#
    )
}

fn build(text: &str, arms: &[(&str, &str)]) -> Result<Model, model::ModelError> {
    model::build("test.urdf", text, arms, model::GRAVITY)
}

fn close(a: &[f64], b: &[f64]) -> bool {
    a.iter()
        .zip(b)
        .all(|(x, y)| (x - y).abs() <= 1e-12 * (1.0 + y.abs()))
}

#[test]
fn off_path_joints_are_locked_and_merged_at_their_position() {
    let m = build(&gripper_urdf("prismatic", "0.01"), &[("arm", "tcp")]).unwrap();
    let mut names: Vec<&str> = m.locked.iter().map(|l| l.name.as_str()).collect();
    names.sort();
    assert_eq!(names, ["cam_joint", "finger_l", "finger_r"]);
    assert_eq!(m.chains[0].nv(), 2);
    // Defaults: 0 clamped into the limits; the camera's range is [0.5, 1].
    let pos = |m: &Model, n: &str| m.locked[m.locked_index(n).unwrap()].position;
    assert_eq!(
        [
            pos(&m, "finger_l"),
            pos(&m, "finger_r"),
            pos(&m, "cam_joint")
        ],
        [0.0, 0.0, 0.5]
    );
    // The same robot with the locked joints replaced by fixed joints at their positions:
    // fingers open by 0.03 (origin y 0.01 + 0.03), the camera at 0.5 rad about x.
    let mut locked = m.clone();
    assert_eq!(locked.set_locked("finger_l", 0.03), Ok(0.03));
    assert_eq!(
        pos(&locked, "finger_r"),
        0.03,
        "the mimic follows its leader"
    );
    assert_eq!(locked.set_locked("cam_joint", 0.7), Ok(0.7));
    let fixed = gripper_urdf("fixed", "0.04")
        .replace(
            r#"<joint name="cam_joint" type="revolute"><parent link="tcp"/><child link="cam"/>
    <origin xyz="0 0 0.02"/>"#,
            r#"<joint name="cam_joint" type="fixed"><parent link="tcp"/><child link="cam"/>
    <origin xyz="0 0 0.02" rpy="0.7 0 0"/>"#,
        )
        .replace(r#"<mimic joint="finger_l" multiplier="1" offset="0"/>"#, "");
    let reference = build(&fixed, &[("arm", "tcp")]).unwrap();
    assert!(reference.locked.is_empty());
    let (q, v) = ([0.4, -0.9], [0.7, -0.3]);
    let (a, b) = (dynamics(&locked, &q, &v), dynamics(&reference, &q, &v));
    assert!(close(&a, &b), "locked {a:?}\nfixed {b:?}");
    // The default positions give a different hand: the merge follows the position.
    assert!(!close(&dynamics(&m, &q, &v), &b));
    let total: f64 = locked.chains[0].bodies.iter().map(|b| b.mass).sum();
    assert!((total - 2.05).abs() < 1e-12, "{total}");
    // Out of range is clamped, and the position used is returned.
    assert_eq!(locked.set_locked("finger_l", 0.5), Ok(0.04));
}

#[test]
fn links_of_locked_branches_are_placed() {
    let mut m = build(&gripper_urdf("prismatic", "0.01"), &[("arm", "tcp")]).unwrap();
    let (attach, pose) = m.link_placement("fl").unwrap();
    assert_eq!(attach, model::Attach::Body { arm: 0, body: 1 });
    assert!((pose.trans - nalgebra::Vector3::new(0.23, 0.01, 0.0)).norm() < 1e-15);
    m.set_locked("finger_l", 0.02).unwrap();
    let (_, pose) = m.link_placement("fr").unwrap();
    assert!((pose.trans - nalgebra::Vector3::new(0.23, -0.03, 0.0)).norm() < 1e-15);
    let (attach, pose) = m.link_placement("base").unwrap();
    assert_eq!(attach, model::Attach::World);
    assert_eq!(pose.trans, nalgebra::Vector3::zeros());
    assert!(m.link_placement("nope").is_none());
}

#[test]
fn setting_a_locked_joint_is_checked() {
    let mut m = build(&gripper_urdf("prismatic", "0.01"), &[("arm", "tcp")]).unwrap();
    assert_eq!(
        m.set_locked("j1", 0.1),
        Err(LockError::Unknown("j1".into()))
    );
    let follower = m.set_locked("finger_r", 0.01).unwrap_err().to_string();
    assert!(
        follower.contains("'finger_r' follows 'finger_l'") && follower.contains("set 'finger_l'"),
        "{follower}"
    );
    let nan = m.set_locked("finger_l", f64::NAN).unwrap_err().to_string();
    assert!(
        nan.contains("finger_l") && nan.contains("not finite"),
        "{nan}"
    );
    let i = m.locked_index("finger_l").unwrap();
    assert_eq!(m.locked[i].position, 0.0, "a refused value changes nothing");
}

#[test]
fn frames_and_point_masses_load() {
    // A frame link (no mass, no inertia) on the path and a point mass at the tip.
    let text = gripper_urdf("prismatic", "0.01").replace(
        r#"<link name="tcp"/>"#,
        r#"<link name="tcp"><inertial><mass value="1e-9"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>"#,
    );
    let m = build(&text, &[("arm", "tcp")]).unwrap();
    assert_eq!(m.chains[0].nv(), 2);
}

fn refusal(text: &str, arms: &[(&str, &str)]) -> String {
    let e = build(text, arms).unwrap_err().to_string();
    assert!(e.starts_with("test.urdf: "), "{e}");
    e
}

#[test]
fn every_refusal_names_what_and_where() {
    let ok = gripper_urdf("prismatic", "0.01");
    // Not physical: a negative principal moment, and moments violating the triangle inequality.
    let neg = ok.replace(
        r#"<inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0003"/>"#,
        r#"<inertia ixx="0.0003" ixy="0.001" ixz="0" iyy="0.0003" iyz="0" izz="0.0003"/>"#,
    );
    let e = refusal(&neg, &[("arm", "tcp")]);
    assert!(
        e.contains("link 'hand' <inertial>") && e.contains("not positive semi-definite"),
        "{e}"
    );
    let tri = ok.replace(
        r#"<inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0003"/>"#,
        r#"<inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0003"/>"#,
    );
    let e = refusal(&tri, &[("arm", "tcp")]);
    assert!(
        e.contains("link 'hand' <inertial>") && e.contains("triangle inequality"),
        "{e}"
    );
    // Checked on locked branches too.
    let tri = ok.replace(
        r#"<mass value="0.05"/>
    <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>"#,
        r#"<mass value="0.05"/>
    <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00003"/>"#,
    );
    let e = refusal(&tri, &[("arm", "tcp")]);
    assert!(e.contains("link 'cam' <inertial>"), "{e}");
    // A mimic joint on the path, and a locked joint following an arm joint.
    let e = refusal(&ok, &[("arm", "fr")]);
    assert!(
        e.contains("joint 'finger_r' <mimic>") && e.contains("is on arm 'arm''s path"),
        "{e}"
    );
    let follows_arm = ok.replace(r#"<mimic joint="finger_l""#, r#"<mimic joint="j2""#);
    let e = refusal(&follows_arm, &[("arm", "tcp")]);
    assert!(
        e.contains("joint 'finger_r' <mimic>") && e.contains("follows 'j2', a joint of arm 'arm'"),
        "{e}"
    );
    let unknown = ok.replace(r#"<mimic joint="finger_l""#, r#"<mimic joint="nope""#);
    let e = refusal(&unknown, &[("arm", "tcp")]);
    assert!(
        e.contains("follows 'nope', which is not a moving joint"),
        "{e}"
    );
    let lp = ok.replace(
        r#"<limit lower="0" upper="0.04" effort="20" velocity="0.2"/></joint>
  <link name="fl">"#,
        r#"<limit lower="0" upper="0.04" effort="20" velocity="0.2"/>
    <mimic joint="finger_r"/></joint>
  <link name="fl">"#,
    );
    let e = refusal(&lp, &[("arm", "tcp")]);
    assert!(e.contains("<mimic>") && e.contains("form a loop"), "{e}");
    // A floating joint off the path cannot be locked.
    let floating = ok.replace(
        r#"<joint name="cam_joint" type="revolute">"#,
        r#"<joint name="cam_joint" type="floating">"#,
    );
    let e = refusal(&floating, &[("arm", "tcp")]);
    assert!(
        e.contains("joint 'cam_joint'") && e.contains("'floating' is not supported below a link"),
        "{e}"
    );
    // The same arm twice, and two arms sharing a moving joint.
    let e = refusal(&ok, &[("arm", "tcp"), ("arm", "l2")]);
    assert!(e.contains("arm 'arm'") && e.contains("given twice"), "{e}");
    let e = refusal(&ok, &[("a", "tcp"), ("b", "l2")]);
    assert!(
        e.contains("joint 'j2'") && e.contains("belongs to both arms 'a' and 'b'"),
        "{e}"
    );
    // A joint that moves nothing: the mass matrix is singular.
    let two = |l2: &str| {
        format!(
            r#"<robot name="t"><link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="5" velocity="1"/></joint>
  <link name="l1"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.2 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="5" velocity="1"/></joint>
  <link name="l2">{l2}</link></robot>"#
        )
    };
    let massless = two("");
    let e = refusal(&massless, &[("arm", "l2")]);
    assert!(
        e.contains("joint 'j2'") && e.contains("the mass matrix is singular"),
        "{e}"
    );
    // A point mass on the axis of the last joint: no inertia about it.
    let on_axis = two(
        r#"<inertial><mass value="0.5"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>"#,
    );
    let e = refusal(&on_axis, &[("arm", "l2")]);
    assert!(
        e.contains("joint 'j2'") && e.contains("no inertia about its axis"),
        "{e}"
    );
    // Non-finite limits.
    let inf = ok.replace(r#"lower="0.5" upper="1""#, r#"lower="0.5" upper="inf""#);
    let e = refusal(&inf, &[("arm", "tcp")]);
    assert!(
        e.contains("joint 'cam_joint'") && e.contains("<limit>"),
        "{e}"
    );
}

/// The controller follows locked joints that `joint_states` reports (its model's inertias
/// change), ignores followers and unknown names, and changes nothing for a repeated value.
#[test]
fn joint_states_move_the_controllers_locked_joints() {
    use smcspo_core::control::{ControlParams, Controller};
    use smcspo_core::joints::{LockedInput, OwnedSample};
    let m = build(&gripper_urdf("prismatic", "0.01"), &[("arm", "tcp")]).unwrap();
    let mut ctl = Controller::new(m.clone(), ControlParams::default()).unwrap();
    let mut input = LockedInput::new(&m);
    assert!(!input.is_empty());
    let names: Vec<String> = ["j1", "finger_r", "j2", "finger_l", "other_robot_joint"]
        .into_iter()
        .map(String::from)
        .collect();
    let sample = OwnedSample::new(&names, &[0.1, 0.035, 0.2, 0.02, 5.0]);
    let mut changed = 0;
    input.read(&sample.view(), |i, q| {
        changed += ctl.set_locked(i, q) as usize
    });
    assert_eq!(changed, 1, "finger_l only: finger_r follows it");
    let l = |c: &Controller, n: &str| c.model().locked[c.model().locked_index(n).unwrap()].position;
    assert_eq!(l(&ctl, "finger_l"), 0.02);
    assert_eq!(l(&ctl, "finger_r"), 0.02);
    let mut again = 0;
    input.read(&sample.view(), |i, q| {
        again += ctl.set_locked(i, q) as usize
    });
    assert_eq!(again, 0, "a repeated value changes nothing");
    let mut reference = m.clone();
    reference.set_locked("finger_l", 0.02).unwrap();
    assert_eq!(
        ctl.model().chains[0].bodies[1],
        reference.chains[0].bodies[1]
    );
}
