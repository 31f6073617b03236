//! `smcspo identify`: excite the simulated plant of a preset (or read a recorded run), fit
//! friction and payloads ([`smcspo_core::identify`]) and write a `control:` YAML that the
//! controller node (`control_params_file`) and `smcspo scenario --params` accept.

use crate::report::csv::sanitize;
use smcspo_core::identify::{self, IdentifyOptions, Recording};
use smcspo_core::scenario::Setup;
use std::path::Path;

/// Read a recording from a run's CSV (`smcspo scenario`'s `run.csv`, or any CSV with a `t_s`
/// column and `<joint>_meas_rad`, `<joint>_effort_nm` per joint of the model, the effort being
/// the torque applied from that row's time to the next).
pub fn read_csv(path: &Path, joints: &[String]) -> Result<Recording, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| format!("{}: empty file", path.display()))?
        .split(',')
        .collect();
    let col = |name: &str| -> Result<usize, String> {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| format!("{}: no column '{name}'", path.display()))
    };
    let t_col = col("t_s")?;
    let q_cols = joints
        .iter()
        .map(|j| col(&format!("{}_meas_rad", sanitize(j))))
        .collect::<Result<Vec<_>, _>>()?;
    let e_cols = joints
        .iter()
        .map(|j| col(&format!("{}_effort_nm", sanitize(j))))
        .collect::<Result<Vec<_>, _>>()?;
    let mut rec = Recording::new(joints.len());
    let mut q = vec![0.0; joints.len()];
    let mut e = vec![0.0; joints.len()];
    for (i, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let num = |c: usize| -> Result<f64, String> {
            f.get(c)
                .and_then(|s| s.trim().parse::<f64>().ok())
                .ok_or_else(|| {
                    format!(
                        "{}: line {}: column '{}' is not a number",
                        path.display(),
                        i + 2,
                        header[c]
                    )
                })
        };
        let t = num(t_col)?;
        for j in 0..joints.len() {
            q[j] = num(q_cols[j])?;
            e[j] = num(e_cols[j])?;
        }
        rec.push(t, &q, &e);
    }
    Ok(rec)
}

/// Write a recording as the CSV [`read_csv`] reads: `t_s`, then `<joint>_meas_rad` and
/// `<joint>_effort_nm` per joint (the effort acting from that row's time to the next).
pub fn write_csv(path: &Path, rec: &Recording, joints: &[String]) -> Result<(), String> {
    use std::fmt::Write as _;
    let n = joints.len();
    let mut out = String::from("t_s");
    for suffix in ["meas_rad", "effort_nm"] {
        for j in joints {
            let _ = write!(out, ",{}_{suffix}", sanitize(j));
        }
    }
    out.push('\n');
    for k in 0..rec.len() {
        let _ = write!(out, "{}", rec.t[k]);
        for x in rec.q[k * n..(k + 1) * n]
            .iter()
            .chain(&rec.tau[k * n..(k + 1) * n])
        {
            let _ = write!(out, ",{x}");
        }
        out.push('\n');
    }
    std::fs::write(path, out).map_err(|e| format!("{}: {e}", path.display()))
}

/// The storage files of a rosbag2 bag directory, in recording order: its `metadata.yaml`'s
/// `relative_file_paths` (refused unless the storage is MCAP, uncompressed per file), or
/// without one its `.mcap` files by their split index (`name_2.mcap` before `name_10.mcap`).
fn bag_files(dir: &Path) -> Result<Vec<std::path::PathBuf>, String> {
    let meta = dir.join("metadata.yaml");
    if meta.is_file() {
        #[derive(serde::Deserialize)]
        struct Info {
            #[serde(default)]
            storage_identifier: String,
            #[serde(default)]
            compression_mode: String,
            relative_file_paths: Vec<String>,
        }
        #[derive(serde::Deserialize)]
        struct Meta {
            rosbag2_bagfile_information: Info,
        }
        let text =
            std::fs::read_to_string(&meta).map_err(|e| format!("{}: {e}", meta.display()))?;
        let info = serde_yaml_ng::from_str::<Meta>(&text)
            .map_err(|e| format!("{}: {e}", meta.display()))?
            .rosbag2_bagfile_information;
        if info.storage_identifier != "mcap" {
            return Err(format!(
                "{}: storage '{}': only MCAP bags are read (`ros2 bag convert` makes one)",
                meta.display(),
                info.storage_identifier
            ));
        }
        if !info.compression_mode.is_empty() && !info.compression_mode.eq_ignore_ascii_case("none")
        {
            return Err(format!(
                "{}: compression mode '{}': decompress the bag first (MCAP's own chunk compression is read)",
                meta.display(),
                info.compression_mode
            ));
        }
        return Ok(info
            .relative_file_paths
            .iter()
            .map(|f| dir.join(f))
            .collect());
    }
    let mut f: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    if f.is_empty() {
        return Err(format!(
            "{}: neither metadata.yaml nor .mcap files (only MCAP bags are read)",
            dir.display()
        ));
    }
    // rosbag2 names its splits `<name>_<index>.mcap`: by name, then by index as a number.
    f.sort_by_key(|p| {
        let stem = p
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("")
            .to_string();
        match stem
            .rsplit_once('_')
            .map(|(name, i)| (name, i.parse::<u64>()))
        {
            Some((name, Ok(i))) => (name.to_string(), Some(i), stem),
            _ => (stem.clone(), None, stem),
        }
    });
    Ok(f)
}

/// Read a recording from a rosbag2 recording in MCAP (`ros2 bag record -s mcap`, `smcspo_monitor
/// --record`): a `.mcap` file, or a bag directory and its files in recording order
/// ([`bag_files`]). The
/// `sensor_msgs/msg/JointState` messages on `topic` give the positions and efforts of every
/// joint of the model, found by name in each message (in any order, other joints ignored);
/// their header stamps (the log times if no message is stamped) are resampled uniformly
/// ([`identify::recording_from_reports`]: the effort reported at a stamp is taken to have
/// acted up to it, as a drive's torque reading and our simulator's `joint_states` do).
/// Messages without every joint are skipped and counted in the notes.
pub fn read_bag(
    path: &Path,
    topic: &str,
    joints: &[String],
) -> Result<(Recording, Vec<String>), String> {
    use ros2_infra::msgs::{decode_cdr, JointState};
    use smcspo_mcap::mcap;
    let at = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let files = if path.is_dir() {
        bag_files(path)?
    } else {
        vec![path.to_path_buf()]
    };
    let n = joints.len();
    // (header stamp in ns, log time in ns, positions, efforts) per usable message.
    let mut reports: Vec<(i64, i64, Vec<f64>, Vec<f64>)> = Vec::new();
    let mut topics = std::collections::BTreeSet::new();
    let (mut partial, mut no_effort, mut seen) = (0usize, 0usize, 0usize);
    let mut missing: Option<String> = None;
    let mut index = vec![0usize; n];
    for file in &files {
        let bytes = std::fs::read(file).map_err(|e| format!("{}: {e}", file.display()))?;
        let stream =
            mcap::MessageStream::new(&bytes).map_err(|e| format!("{}: {e}", file.display()))?;
        for m in stream {
            let m = m.map_err(|e| format!("{}: {e}", file.display()))?;
            if m.channel.topic != topic {
                topics.insert(m.channel.topic.clone());
                continue;
            }
            let ty = m.channel.schema.as_ref().map_or("", |s| s.name.as_str());
            if ty != "sensor_msgs/msg/JointState" || m.channel.message_encoding != "cdr" {
                return Err(format!(
                    "{}: topic '{topic}' carries '{ty}' ({}), not sensor_msgs/msg/JointState in CDR",
                    file.display(),
                    m.channel.message_encoding
                ));
            }
            seen += 1;
            let js: JointState = decode_cdr(&m.data)
                .map_err(|e| format!("{}: message {seen} on '{topic}': {e}", file.display()))?;
            let mut complete = true;
            for (i, j) in joints.iter().enumerate() {
                match js.name.iter().position(|x| x == j) {
                    Some(k) if k < js.position.len() => index[i] = k,
                    _ => {
                        complete = false;
                        missing.get_or_insert_with(|| j.clone());
                    }
                }
            }
            if !complete {
                partial += 1;
                continue;
            }
            if index.iter().any(|&k| k >= js.effort.len()) {
                no_effort += 1;
                continue;
            }
            reports.push((
                js.header.stamp.to_nanos(),
                m.log_time as i64,
                index.iter().map(|&k| js.position[k]).collect(),
                index.iter().map(|&k| js.effort[k]).collect(),
            ));
        }
    }
    if seen == 0 {
        return Err(at(&format!(
            "no message on '{topic}' (topics: {})",
            topics.into_iter().collect::<Vec<_>>().join(", ")
        )));
    }
    if reports.is_empty() {
        return Err(at(&match (missing, no_effort) {
            (Some(j), _) if partial == seen => format!(
                "no message on '{topic}' has every joint of the model: '{j}' is missing"
            ),
            _ => format!(
                "no message on '{topic}' has efforts for every joint: identification needs the torque applied (joint_states effort)"
            ),
        }));
    }
    // The header stamps (simulated time may start at 0); the log times where no message is
    // stamped.
    let unstamped = reports.iter().all(|r| r.0 == 0);
    if unstamped {
        for r in &mut reports {
            r.0 = r.1;
        }
    }
    // In stamp order, a repeated stamp once; times from the first stamp (in integer ns first:
    // an epoch stamp in f64 seconds keeps only about 0.2 µs).
    reports.sort_by_key(|r| r.0);
    reports.dedup_by_key(|r| r.0);
    let ns0 = reports[0].0;
    let t0 = ns0 as f64 * 1e-9;
    let t: Vec<f64> = reports.iter().map(|r| (r.0 - ns0) as f64 * 1e-9).collect();
    let q: Vec<f64> = reports.iter().flat_map(|r| r.2.iter().copied()).collect();
    let e: Vec<f64> = reports.iter().flat_map(|r| r.3.iter().copied()).collect();
    // From the bag's first stamp, as a run's CSV from 0: `skip_s` means the same.
    let rec = identify::recording_from_reports(&t, &q, &e, n).map_err(|e| at(&e))?;
    let mut notes = vec![format!(
        "{} messages on '{topic}' from {} file(s), resampled to {} samples at {:.3} ms from the bag's first stamp ({t0:.3} s)",
        reports.len(),
        files.len(),
        rec.len(),
        1e3 * (rec.t.get(1).copied().unwrap_or(0.0) - rec.t[0])
    )];
    if unstamped {
        notes.push("no message has a header stamp: timed by the bag's log times".into());
    }
    if partial > 0 {
        notes.push(format!(
            "{partial} of {seen} messages skipped: not every joint of the model (e.g. '{}')",
            missing.unwrap_or_default()
        ));
    }
    if no_effort > 0 {
        notes.push(format!(
            "{no_effort} of {seen} messages skipped: no efforts"
        ));
    }
    Ok((rec, notes))
}

/// An excitation as `trajectory_msgs/msg/JointTrajectory` in YAML, the form `ros2 topic pub`
/// takes: the header's zero stamp means "start on reception", and every point is `lead_s` later
/// than in `traj`, so that a trajectory controller first moves the arm from wherever it is to
/// the excitation's start (the first point, close to `q0`), as ros2_control's JTC and our
/// controller interpolate to a trajectory's first point over its `time_from_start`.
pub fn excitation_yaml(traj: &smcspo_core::reference::Trajectory, lead_s: f64) -> String {
    use std::fmt::Write as _;
    let list = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut out = format!(
        "# {} points, {:.2} s after a {lead_s} s move to the start (smcspo identify --write-excitation)\n\
         header: {{stamp: {{sec: 0, nanosec: 0}}, frame_id: ''}}\njoint_names: [{}]\npoints:\n",
        traj.points.len(),
        traj.points.last().map_or(0.0, |p| p.time_from_start),
        traj.joint_names.join(", ")
    );
    for p in &traj.points {
        let t = p.time_from_start + lead_s;
        let sec = t.floor();
        let nanosec = (((t - sec) * 1e9).round() as u64).min(999_999_999);
        let _ = writeln!(
            out,
            "  - {{positions: [{}], velocities: [{}], accelerations: [{}], effort: [], time_from_start: {{sec: {}, nanosec: {nanosec}}}}}",
            list(&p.positions),
            list(&p.velocities),
            list(&p.accelerations),
            sec as i64
        );
    }
    out
}

/// Fit and render: the YAML text (with the report as comments) and the report for stderr.
pub fn fit(
    setup: &Setup,
    rec: &Recording,
    opts: &IdentifyOptions,
    source: &str,
    notes: &[String],
) -> Result<String, String> {
    let mut model = setup.model.clone();
    // The model the controller has without any payload.
    model
        .set_payloads(&[], "control.payload")
        .map_err(|e| e.to_string())?;
    let mut fit = identify::identify(&model, rec, opts).map_err(|e| e.to_string())?;
    fit.notes.extend(notes.iter().cloned());
    Ok(fit.to_yaml(source))
}

#[cfg(test)]
mod tests {
    use super::*;
    use smcspo_core::reference::{Trajectory, TrajectoryPoint};

    #[test]
    fn a_bags_files_in_recording_order_and_other_storage_refused() {
        let dir = std::env::temp_dir().join(format!("smcspo-bag-files-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        for f in ["r_10.mcap", "r_2.mcap", "r_1.mcap", "notes.txt"] {
            std::fs::write(dir.join(f), b"").unwrap();
        }
        let names = |v: Vec<std::path::PathBuf>| -> Vec<String> {
            v.iter()
                .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
                .collect()
        };
        // Without metadata.yaml: by split index as a number.
        assert_eq!(
            names(bag_files(&dir).unwrap()),
            ["r_1.mcap", "r_2.mcap", "r_10.mcap"]
        );
        // With it: its list, as it orders them.
        let meta = |storage: &str, mode: &str| {
            format!(
                "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: {storage}\n  compression_mode: '{mode}'\n  relative_file_paths:\n  - r_2.mcap\n  - r_10.mcap\n"
            )
        };
        std::fs::write(dir.join("metadata.yaml"), meta("mcap", "")).unwrap();
        assert_eq!(names(bag_files(&dir).unwrap()), ["r_2.mcap", "r_10.mcap"]);
        std::fs::write(dir.join("metadata.yaml"), meta("sqlite3", "")).unwrap();
        let e = bag_files(&dir).unwrap_err();
        assert!(e.contains("storage 'sqlite3': only MCAP bags"), "{e}");
        std::fs::write(dir.join("metadata.yaml"), meta("mcap", "FILE")).unwrap();
        let e = bag_files(&dir).unwrap_err();
        assert!(e.contains("compression mode 'FILE'"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
        let empty = std::env::temp_dir().join(format!("smcspo-bag-empty-{}", std::process::id()));
        std::fs::create_dir_all(&empty).unwrap();
        assert!(bag_files(&empty)
            .unwrap_err()
            .contains("neither metadata.yaml nor .mcap"));
        std::fs::remove_dir_all(&empty).unwrap();
    }

    #[test]
    fn the_excitation_yaml_is_a_joint_trajectory_shifted_by_the_lead() {
        let traj = Trajectory {
            start: None,
            joint_names: vec!["a".into(), "b".into()],
            points: vec![
                TrajectoryPoint {
                    time_from_start: 0.02,
                    positions: vec![0.1, -0.2],
                    velocities: vec![1.0, 0.0],
                    accelerations: vec![0.5, -0.5],
                },
                TrajectoryPoint {
                    time_from_start: 1.5,
                    positions: vec![0.3, 1e-17],
                    velocities: vec![-0.0, 2.0],
                    accelerations: vec![0.0, 0.0],
                },
            ],
        };
        let text = excitation_yaml(&traj, 2.0);
        // Read back as the fields of trajectory_msgs/msg/JointTrajectory.
        #[derive(serde::Deserialize)]
        struct Time {
            sec: i64,
            nanosec: u64,
        }
        #[derive(serde::Deserialize)]
        struct Point {
            positions: Vec<f64>,
            velocities: Vec<f64>,
            accelerations: Vec<f64>,
            effort: Vec<f64>,
            time_from_start: Time,
        }
        #[derive(serde::Deserialize)]
        struct Header {
            stamp: Time,
        }
        #[derive(serde::Deserialize)]
        struct Msg {
            header: Header,
            joint_names: Vec<String>,
            points: Vec<Point>,
        }
        let m: Msg = serde_yaml_ng::from_str(&text).unwrap();
        assert_eq!((m.header.stamp.sec, m.header.stamp.nanosec), (0, 0));
        assert_eq!(m.joint_names, ["a", "b"]);
        let t: Vec<(i64, u64)> = m
            .points
            .iter()
            .map(|p| (p.time_from_start.sec, p.time_from_start.nanosec))
            .collect();
        assert_eq!(t, [(2, 20_000_000), (3, 500_000_000)]);
        for (p, q) in m.points.iter().zip(&traj.points) {
            assert_eq!(p.positions, q.positions, "to the bit");
            assert_eq!(p.velocities, q.velocities);
            assert_eq!(p.accelerations, q.accelerations);
            assert!(p.effort.is_empty());
        }
    }
}
