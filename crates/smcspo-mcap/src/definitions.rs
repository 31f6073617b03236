//! The `.msg` definitions of the recorded types, and their full text as rosbag2 stores it in
//! an MCAP schema (encoding `ros2msg`).
//!
//! The files under `msg/` are ROS 2 Jazzy's own (common_interfaces, rcl_interfaces,
//! rosgraph_msgs; Apache-2.0), copied byte for byte from the installed packages' `share/`.
//! rosbag2 (`LocalMessageDefinitionSource`) writes the root type's file, then for every type it
//! depends on, depth first and each once, in sorted order of the names the fields give, a line
//! of 80 `=`, a line `MSG: pkg/Type` and that type's file.

use std::collections::BTreeSet;

/// `(pkg/Type, the .msg file)` of every type this crate can record.
const MSG_FILES: &[(&str, &str)] = &[
    (
        "builtin_interfaces/Time",
        include_str!("../msg/builtin_interfaces/Time.msg"),
    ),
    (
        "geometry_msgs/Vector3",
        include_str!("../msg/geometry_msgs/Vector3.msg"),
    ),
    (
        "geometry_msgs/Wrench",
        include_str!("../msg/geometry_msgs/Wrench.msg"),
    ),
    (
        "geometry_msgs/WrenchStamped",
        include_str!("../msg/geometry_msgs/WrenchStamped.msg"),
    ),
    (
        "rosgraph_msgs/Clock",
        include_str!("../msg/rosgraph_msgs/Clock.msg"),
    ),
    (
        "sensor_msgs/JointState",
        include_str!("../msg/sensor_msgs/JointState.msg"),
    ),
    (
        "std_msgs/Float64MultiArray",
        include_str!("../msg/std_msgs/Float64MultiArray.msg"),
    ),
    (
        "std_msgs/Header",
        include_str!("../msg/std_msgs/Header.msg"),
    ),
    (
        "std_msgs/MultiArrayDimension",
        include_str!("../msg/std_msgs/MultiArrayDimension.msg"),
    ),
    (
        "std_msgs/MultiArrayLayout",
        include_str!("../msg/std_msgs/MultiArrayLayout.msg"),
    ),
];

/// The separator rosbag2 writes before each nested type's definition.
pub const SEPARATOR: &str =
    "================================================================================";

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

/// The `.msg` file of `ty` (`pkg/Type` or `pkg/msg/Type`), if this crate has it.
pub fn msg_file(ty: &str) -> Option<&'static str> {
    let ty = short_name(ty);
    MSG_FILES.iter().find(|(n, _)| *n == ty).map(|(_, t)| *t)
}

/// `pkg/msg/Type` → `pkg/Type` (a name already short is returned as is).
pub fn short_name(ty: &str) -> String {
    match ty.split('/').collect::<Vec<_>>().as_slice() {
        [pkg, "msg", name] => format!("{pkg}/{name}"),
        _ => ty.to_string(),
    }
}

/// The types a definition's fields name (`pkg/Type`), in sorted order: each line's first
/// word, comments and constants' primitive types aside, arrays and bounds stripped, a bare
/// name taken in the definition's own package.
fn dependencies(text: &str, package: &str) -> BTreeSet<String> {
    text.lines()
        .filter_map(|line| {
            let line = line.split('#').next().unwrap_or("").trim();
            let word = line.split_whitespace().next()?;
            let ty = word.split(['[', '<']).next().unwrap_or(word);
            if ty.is_empty() || PRIMITIVES.contains(&ty) {
                return None;
            }
            Some(if ty.contains('/') {
                ty.to_string()
            } else {
                format!("{package}/{ty}")
            })
        })
        .collect()
}

/// The full definition of `ty` (`pkg/msg/Type` or `pkg/Type`) as rosbag2 writes it into the
/// schema's data; `None` if a type it needs is not among this crate's files.
pub fn full_text(ty: &str) -> Option<String> {
    fn append(ty: &str, seen: &mut BTreeSet<String>, out: &mut String) -> Option<()> {
        let text = msg_file(ty)?;
        out.push_str(text);
        let package = ty.split('/').next().unwrap_or("");
        for dep in dependencies(text, package) {
            if seen.insert(dep.clone()) {
                out.push('\n');
                out.push_str(SEPARATOR);
                out.push_str("\nMSG: ");
                out.push_str(&dep);
                out.push('\n');
                append(&dep, seen, out)?;
            }
        }
        Some(())
    }
    let mut out = String::new();
    append(&short_name(ty), &mut BTreeSet::new(), &mut out)?;
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nested_types_follow_the_root_once_each_in_rosbag2_order() {
        let t = full_text("geometry_msgs/msg/WrenchStamped").unwrap();
        let sections: Vec<&str> = t
            .split(&format!("\n{SEPARATOR}\n"))
            .map(|s| s.lines().next().unwrap_or(""))
            .collect();
        assert_eq!(
            sections,
            [
                "# A wrench with reference coordinate frame and timestamp",
                "MSG: geometry_msgs/Wrench",
                "MSG: geometry_msgs/Vector3",
                "MSG: std_msgs/Header",
                "MSG: builtin_interfaces/Time",
            ]
        );
        assert!(t.starts_with(msg_file("geometry_msgs/WrenchStamped").unwrap()));
        let js = full_text("sensor_msgs/msg/JointState").unwrap();
        assert_eq!(js.matches("MSG: ").count(), 2, "{js}");
        let fa = full_text("std_msgs/msg/Float64MultiArray").unwrap();
        assert!(fa.contains("MSG: std_msgs/MultiArrayLayout\n"));
        assert!(fa.contains("MSG: std_msgs/MultiArrayDimension\n"));
        assert_eq!(
            full_text("rosgraph_msgs/msg/Clock")
                .unwrap()
                .matches(SEPARATOR)
                .count(),
            1
        );
        // Vector3 has no nested types; an unknown type has no definition.
        assert!(!full_text("geometry_msgs/Vector3")
            .unwrap()
            .contains(SEPARATOR));
        assert!(full_text("sensor_msgs/msg/Imu").is_none());
    }

    #[test]
    fn dependencies_skip_comments_primitives_and_constants() {
        let d = dependencies(
            "# Header header\nuint8 A=1\nstring<=5 s\nFoo[] foo # Bar bar\nother/Baz[3] b\n",
            "pkg",
        );
        assert_eq!(d.into_iter().collect::<Vec<_>>(), ["other/Baz", "pkg/Foo"]);
    }
}
