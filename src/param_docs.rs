//! The nodes' parameter tables as documentation: `docs/parameters.md` and
//! `params/ros_params.yaml` are generated from [`crate::controller_node::PARAMS`] and
//! [`crate::sim_node::PARAMS`] (tests keep the files equal to what is generated here, so that
//! neither can drift from the code). Regenerate them with
//! `SMCSPO_WRITE_DOCS=1 cargo test -p smcspo --lib param_docs`.

use crate::controller_node::{self, ControllerConfig};
use crate::sim_node::{self, SimConfig};
use ros2_client::ParameterValue;
use ros2_infra::params::{format_value, ParamDef, ParamType};
use smcspo_core::scenario;

/// The nodes' default configurations (the package's parameter files).
fn defaults() -> (ControllerConfig, SimConfig) {
    let ctl = ControllerConfig::defaults(scenario::default_control_params().display().to_string())
        .expect("the package's control.yaml");
    let sim = SimConfig::defaults(scenario::default_sim_params().display().to_string())
        .expect("the package's sim.yaml");
    (ctl, sim)
}

/// A default as a table cell: paths of the package's own files as the package-relative path.
fn cell(v: &ParameterValue, from_file: Option<&str>) -> String {
    let pkg = std::fs::canonicalize(smcspo_core::data::package_dir()).unwrap_or_default();
    let s = match v {
        ParameterValue::String(s) if s.is_empty() => "(empty)".to_string(),
        ParameterValue::String(s) => {
            let path = std::fs::canonicalize(s).unwrap_or_default();
            match path.strip_prefix(&pkg) {
                Ok(rel) if !s.is_empty() && path.is_file() => {
                    format!("`{}` of the package", rel.display())
                }
                _ => format!("`{s}`"),
            }
        }
        ParameterValue::StringArray(a) if a.is_empty() => "`[]`".to_string(),
        other => format!("`{}`", format_value(other)),
    };
    match from_file {
        Some(f) => format!("{s} ({f})"),
        None => s,
    }
}

struct Row {
    name: &'static str,
    nodes: &'static str,
    ty: String,
    default: String,
    live: bool,
    description: &'static str,
}

fn rows_of<C: 'static>(
    rows: impl Iterator<Item = &'static ParamDef<C>>,
    c: &C,
    nodes: &'static str,
    file: &'static str,
) -> Vec<Row> {
    rows.map(|r| {
        let v = (r.get)(c);
        Row {
            name: r.name,
            nodes,
            ty: ParamType::of(&v).map_or("?".into(), |t| t.to_string()),
            default: cell(&v, r.from_file.then_some(file)),
            live: r.live,
            description: r.description,
        }
    })
    .collect()
}

/// The parameter table of docs/parameters.md: both nodes, a parameter both have (same default, same meaning) once.
pub fn readme_table() -> String {
    let (ctl, sim) = defaults();
    let mut rows = rows_of(
        controller_node::PARAMS.rows(),
        &ctl,
        "controller",
        "control.yaml",
    );
    for r in rows_of(sim_node::PARAMS.rows(), &sim, "sim", "sim.yaml") {
        match rows.iter_mut().find(|x| {
            x.name == r.name && x.default == r.default && x.live == r.live && x.ty == r.ty
        }) {
            Some(x) => x.nodes = "both",
            None => rows.push(r),
        }
    }
    let mut out =
        String::from("| parameter | node | default | live | what |\n|---|---|---|---|---|\n");
    for r in rows {
        out.push_str(&format!(
            "| `{}` | {} | {} | {} | {} |\n",
            r.name,
            r.nodes,
            r.default,
            if r.live { "yes" } else { "no" },
            r.description.replace('|', "\\|"),
        ));
    }
    out
}

/// A value in a params file (YAML flow form).
fn yaml(v: &ParameterValue) -> String {
    match v {
        ParameterValue::String(s) => format!("\"{s}\""),
        ParameterValue::StringArray(a) => format!(
            "[{}]",
            a.iter()
                .map(|s| format!("\"{s}\""))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        ParameterValue::Double(x) => {
            let s = format!("{x:?}");
            if s.contains(['.', 'e']) {
                s
            } else {
                format!("{s}.0")
            }
        }
        other => format_value(other),
    }
}

/// Rows a params file cannot carry portably: paths (the `*_file` parameters: their defaults
/// are files of this machine's copy of the package), empty strings and arrays (rcl's parser
/// cannot read `[]`), and the rows whose default is the core's file (so that the ROS file and
/// the core's file cannot disagree).
fn portable(name: &str, v: &ParameterValue, from_file: bool) -> bool {
    !from_file
        && !name.ends_with("_file")
        && match v {
            ParameterValue::String(s) => !s.is_empty(),
            ParameterValue::StringArray(a) => !a.is_empty(),
            _ => true,
        }
}

fn section<C: 'static>(
    rows: impl Iterator<Item = &'static ParamDef<C>>,
    c: &C,
    skip: &[&str],
) -> String {
    let mut out = String::new();
    for r in rows {
        let v = (r.get)(c);
        if skip.contains(&r.name) || !portable(r.name, &v, r.from_file) {
            continue;
        }
        out.push_str(&format!(
            "    # {}\n    {}: {}\n",
            r.description,
            r.name,
            yaml(&v)
        ));
    }
    out
}

/// `params/ros_params.yaml`: every portable default of both nodes in the params-file layout
/// that `--ros-args --params-file` and launch files take; what both nodes share in `/**`.
pub fn ros_params_yaml() -> String {
    let (ctl, sim) = defaults();
    let shared: Vec<&str> = controller_node::PARAMS
        .rows()
        .filter(|r| {
            sim_node::PARAMS
                .row(r.name)
                .is_some_and(|s| (s.get)(&sim) == (r.get)(&ctl))
        })
        .map(|r| r.name)
        .collect();
    let shared_section = section(
        controller_node::PARAMS.rows(),
        &ctl,
        &controller_node::PARAMS
            .rows()
            .map(|r| r.name)
            .filter(|n| !shared.contains(n))
            .collect::<Vec<_>>(),
    );
    format!(
        "# ROS 2 parameters of the two nodes of package smcspo, in the params-file layout that\n\
         # `--ros-args --params-file FILE` and launch files (`<param from=\"FILE\"/>`) take.\n\
         # Generated from the nodes' parameter tables (src/param_docs.rs; a test keeps it so):\n\
         # the values are the nodes' defaults. Left out: file paths (their defaults are the\n\
         # package's own files), empty strings and lists (rcl cannot read `[]`), and the\n\
         # parameters whose defaults are the core's files (control.yaml: decoupling, estimator,\n\
         # lambda_d, eps0, eps; sim.yaml: noise), so that this file and those cannot disagree:\n\
         # set them here, or with -p, to override the core file.\n\
         \n\
         # Shared by every node started with this file.\n\
         /**:\n  ros__parameters:\n{shared_section}\n\
         {}:\n  ros__parameters:\n{}\n\
         {}:\n  ros__parameters:\n{}",
        controller_node::NODE_NAME,
        section(controller_node::PARAMS.rows(), &ctl, &shared),
        sim_node::NODE_NAME,
        section(sim_node::PARAMS.rows(), &sim, &shared),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    const BEGIN: &str = "<!-- parameters: generated by src/param_docs.rs -->\n";
    const END: &str = "<!-- end of parameters -->";

    fn write_docs() -> bool {
        std::env::var_os("SMCSPO_WRITE_DOCS").is_some()
    }

    #[test]
    fn parameters_md_is_the_tables() {
        let path = smcspo_core::data::source_dir().join("docs/parameters.md");
        let readme = std::fs::read_to_string(&path).unwrap();
        let want = readme_table();
        let (Some(a), Some(b)) = (readme.find(BEGIN), readme.find(END)) else {
            panic!("docs/parameters.md has no {BEGIN:?} ... {END:?} section");
        };
        let got = &readme[a + BEGIN.len()..b];
        if got != want {
            if write_docs() {
                let new = format!("{}{BEGIN}{want}{}", &readme[..a], &readme[b..]);
                std::fs::write(&path, new).unwrap();
            } else {
                panic!("docs/parameters.md's table is not the nodes' tables; regenerate with SMCSPO_WRITE_DOCS=1:\n{want}");
            }
        }
    }

    #[test]
    fn ros_params_yaml_is_the_tables() {
        let path = smcspo_core::data::source_dir().join("params/ros_params.yaml");
        let want = ros_params_yaml();
        let got = std::fs::read_to_string(&path).unwrap_or_default();
        if got != want {
            if write_docs() {
                std::fs::write(&path, &want).unwrap();
            } else {
                panic!(
                    "{} is not the nodes' tables; regenerate with SMCSPO_WRITE_DOCS=1:\n{want}",
                    path.display()
                );
            }
        }
        assert!(Path::new(&path).exists());
    }

    /// The generated file is one the nodes take: read back as their own params file, it
    /// configures them to their defaults.
    #[test]
    fn ros_params_yaml_configures_the_nodes_to_their_defaults() {
        let path = std::env::temp_dir().join(format!("ros_params_{}.yaml", std::process::id()));
        std::fs::write(&path, ros_params_yaml()).unwrap();
        let p = path.display().to_string();
        let args =
            ros2_infra::args::RosArgs::parse(["--ros-args", "--params-file", p.as_str()]).unwrap();
        let (ctl, sim) = defaults();
        for (fqn, table_get) in [
            ("/smcspo_controller", "controller"),
            ("/dual_arm_sim", "sim"),
        ] {
            let ov = args.parameter_overrides(fqn).unwrap();
            assert!(!ov.is_empty(), "{fqn}: nothing in the file");
            for o in &ov {
                let default = if table_get == "controller" {
                    controller_node::PARAMS.row(&o.name).map(|r| (r.get)(&ctl))
                } else {
                    sim_node::PARAMS.row(&o.name).map(|r| (r.get)(&sim))
                };
                assert_eq!(default.as_ref(), Some(&o.value), "{fqn}: {}", o.name);
            }
        }
        let _ = std::fs::remove_file(&path);
    }
}
