//! Both nodes over loopback DDS on a private domain, case IV in lockstep: the metrics rebuilt
//! from the topics equal the offline run's (same code, same seed) over the samples that
//! arrived (at least 95 %). The processes are started
//! here and stopped by pid, whatever happens.

use ros2_infra::args::{NameResolver, RosArgs};
use ros2_infra::context::{default_lock_dir, lease_domain, DdsEnv};
use ros2_infra::node::RosNode;
use ros2_infra::params::ParamDecls;
use smcspo::monitor::{Monitor, Until};
use smcspo_core::closed_loop::{self, LoopOptions};
use smcspo_core::metrics::{compute_metrics, Metrics};
use smcspo_core::params::Case;
use smcspo_core::record::RunMeta;
use smcspo_core::scenario;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A child process stopped at drop: SIGINT, then SIGKILL after 5 s.
struct Proc(Child, &'static str);

impl Drop for Proc {
    fn drop(&mut self) {
        let pid = self.0.id().to_string();
        let _ = Command::new("kill").args(["-INT", &pid]).status();
        let deadline = Instant::now() + Duration::from_secs(5);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        eprintln!("{} did not stop on SIGINT: killing", self.1);
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn spawn(bin: &'static str, path: &str, domain: u16, args: &[&str]) -> Proc {
    let child = Command::new(path)
        .args(args)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {bin}: {e}"));
    Proc(child, bin)
}

fn close(name: &str, a: Option<f64>, b: Option<f64>) {
    match (a, b) {
        (Some(x), Some(y)) => assert!(
            (x - y).abs() <= 1e-9 * y.abs().max(1e-12),
            "{name}: DDS {x} vs offline {y}"
        ),
        (x, y) => assert_eq!(x, y, "{name}"),
    }
}

fn compare(dds: &Metrics, off: &Metrics) {
    close(
        "tracking_rms_rad",
        Some(dds.tracking_rms_rad),
        Some(off.tracking_rms_rad),
    );
    close(
        "tracking_max_rad",
        Some(dds.tracking_max_rad),
        Some(off.tracking_max_rad),
    );
    close(
        "torque_rmse_nm",
        Some(dds.torque_rmse_nm),
        Some(off.torque_rmse_nm),
    );
    close("torque_nrmse", dds.torque_nrmse, off.torque_nrmse);
    close("wrench_rmse_n", dds.wrench_rmse_n, off.wrench_rmse_n);
    close("wrench_nrmse", dds.wrench_nrmse, off.wrench_nrmse);
    close("lag_s", dds.lag_s, off.lag_s);
    close("free_peak_nm", dds.free_peak_nm, off.free_peak_nm);
}

#[test]
fn lockstep_over_dds_matches_the_offline_run() {
    // A domain of our own, leased as the Python tests lease theirs.
    let lease = lease_domain(&default_lock_dir(), 1..=100).unwrap();
    let domain = lease.id();
    let setup = scenario::setup(Case::IV.as_str(), None, None).unwrap();
    let mut offline_run = closed_loop::run(&setup, &LoopOptions::default()).unwrap();

    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let dds = rt.block_on(async {
        let args = RosArgs::parse(Vec::<String>::new()).unwrap();
        let names = NameResolver::new("dds_lockstep_test", "/").unwrap();
        let env = DdsEnv {
            domain_id: domain,
            localhost_only: true,
        };
        let mut node = RosNode::with_env(&args, names, env, ParamDecls::new(), None).unwrap();
        let arms = setup.model.chains.iter().map(|c| c.name.clone()).collect();
        let world = smcspo_core::sim::World::new(setup.model.clone(), setup.sim.clone()).unwrap();
        let axes = closed_loop::arm_axes(&world);
        let mon = Monitor::new(&mut node, setup.model.joint_names(), arms, axes).unwrap();
        node.start_spinner().unwrap();
        // Controller first, then the simulator: it waits for both of us before its first step.
        let _ctl = spawn(
            "smcspo_node",
            env!("CARGO_BIN_EXE_smcspo_node"),
            domain,
            &[],
        );
        std::thread::sleep(Duration::from_millis(500));
        let _sim = spawn(
            "dual_arm_sim",
            env!("CARGO_BIN_EXE_dual_arm_sim"),
            domain,
            &[
                "--ros-args",
                "-p",
                "mode:=lockstep",
                "-p",
                "lockstep_subscribers:=2",
            ],
        );
        let until = Until {
            sim_time_s: setup.scenario.duration_s,
            wall_timeout: Duration::from_secs(120),
            live_every: None,
        };
        let run = mon
            .collect(&until, RunMeta::new("IV", "spo", "model", true))
            .await;
        drop(mon);
        node.shutdown();
        run
    });
    assert!(
        dds.samples
            .last()
            .is_some_and(|s| s.t >= setup.scenario.duration_s),
        "the DDS run stopped at {:?} s with {} samples",
        dds.samples.last().map(|s| s.t),
        dds.samples.len()
    );
    // Best-effort readers may drop a sample on a loaded machine (a lockstep step waits for the
    // controller, not for us): compare over the samples that arrived, which must be nearly all.
    let key = |t: f64| (t * 1e6).round() as i64;
    let arrived: std::collections::HashSet<i64> = dds.samples.iter().map(|s| key(s.t)).collect();
    let all = offline_run.samples.len();
    offline_run.samples.retain(|s| arrived.contains(&key(s.t)));
    assert!(
        offline_run.samples.len() * 100 >= all * 95
            && offline_run.samples.len() == dds.samples.len(),
        "{} of {all} samples arrived over DDS, {} matched by stamp",
        dds.samples.len(),
        offline_run.samples.len()
    );
    if offline_run.samples.len() < all {
        eprintln!(
            "{} of {all} samples arrived over DDS",
            offline_run.samples.len()
        );
    }
    let offline = compute_metrics(&offline_run).unwrap();
    let m = compute_metrics(&dds).unwrap();
    eprintln!("DDS     {}", serde_json::to_string(&m).unwrap());
    eprintln!("offline {}", serde_json::to_string(&offline).unwrap());
    compare(&m, &offline);
}
