//! One call from `--ros-args` to a running node: logging, context, node name
//! and namespace, validated parameters served over the standard services,
//! rosout, typed publishers/subscriptions on resolved names, and an orderly
//! shutdown.

use std::{
    thread::JoinHandle,
    time::{Duration, Instant},
};

use ros2_client::{
    qos::QosProfile, Context, Node, Publisher, Server, ServiceMapping, Subscription,
};
use serde::de::DeserializeOwned;

use super::{
    args::{ArgsError, NameResolver, RosArgs},
    context::{create_context, ContextError, DdsEnv},
    logging::{self, LogConfig},
    msgs::{RosMsg, RosSrv},
    params::{LiveHook, LiveParams, ParamDecls, ParamError, ParamTable, ParamValues},
    qos,
};

/// Anything that can go wrong while setting a node up; names what and where.
#[derive(Debug, thiserror::Error)]
pub enum RosError {
    #[error(transparent)]
    Args(#[from] ArgsError),
    #[error(transparent)]
    Param(#[from] ParamError),
    #[error(transparent)]
    Context(#[from] ContextError),
    #[error("node {node}: {what}: {reason}")]
    Create {
        node: String,
        what: String,
        reason: String,
    },
}

/// A node with its context, names, parameters and spinner thread.
pub struct RosNode {
    // Field order is drop order: node before context.
    node: Node,
    context: Context,
    names: NameResolver,
    params: ParamValues,
    live: LiveParams,
    spinner: Option<JoinHandle<()>>,
}

impl RosNode {
    /// Build a node from the command line and the ROS environment:
    /// installs the logger, resolves `__node`/`__ns`, validates parameter
    /// overrides against `decls` (errors name the parameter and the file),
    /// creates the DDS context per `ROS_DOMAIN_ID` / discovery range, and the
    /// node with rosout and parameter services. Call [`Self::start_spinner`]
    /// once endpoints are created.
    pub fn new(
        args: &RosArgs,
        default_name: &str,
        default_namespace: &str,
        decls: ParamDecls,
        live_hook: Option<Box<LiveHook>>,
    ) -> Result<RosNode, RosError> {
        let names = args.resolver(default_name, default_namespace)?;
        let fqn = names.fully_qualified_node_name();
        logging::init(LogConfig::from_args(args), &logging::logger_name(&fqn));
        let env = DdsEnv::from_env()?;
        Self::with_env(args, names, env, decls, live_hook)
    }

    /// A node whose parameters are the rows of `table`, bound to the configuration `C`: the
    /// defaults are `defaults`' values; the `--ros-args` values are applied to it, validated
    /// row by row and as a whole ([`ParamTable::configure`]); live changes through the services
    /// are checked the same way. Returns the node and the configuration it starts with.
    pub fn from_table<C: Clone + Send + 'static>(
        args: &RosArgs,
        default_name: &str,
        default_namespace: &str,
        table: &ParamTable<C>,
        defaults: C,
    ) -> Result<(RosNode, C), String> {
        let names = args
            .resolver(default_name, default_namespace)
            .map_err(|e| e.to_string())?;
        let fqn = names.fully_qualified_node_name();
        logging::init(LogConfig::from_args(args), &logging::logger_name(&fqn));
        let env = DdsEnv::from_env().map_err(|e| e.to_string())?;
        let overrides = args.parameter_overrides(&fqn).map_err(|e| e.to_string())?;
        let decls = table.decls(&defaults);
        let values = decls.resolve(&overrides).map_err(|e| e.to_string())?;
        let config = table.configure(defaults, &values, &overrides)?;
        let hook = table.live_hook(std::sync::Arc::new(std::sync::Mutex::new(config.clone())));
        let node = Self::with_values(names, env, decls, values, Some(hook), args.rosout_logs)
            .map_err(|e| e.to_string())?;
        Ok((node, config))
    }

    /// As [`Self::new`] with an explicit DDS environment (tests, tools).
    pub fn with_env(
        args: &RosArgs,
        names: NameResolver,
        env: DdsEnv,
        decls: ParamDecls,
        live_hook: Option<Box<LiveHook>>,
    ) -> Result<RosNode, RosError> {
        let fqn = names.fully_qualified_node_name();
        let params = decls.resolve(&args.parameter_overrides(&fqn)?)?;
        Self::with_values(names, env, decls, params, live_hook, args.rosout_logs)
    }

    /// The node, given its resolved startup parameter values.
    fn with_values(
        names: NameResolver,
        env: DdsEnv,
        decls: ParamDecls,
        params: ParamValues,
        live_hook: Option<Box<LiveHook>>,
        rosout: bool,
    ) -> Result<RosNode, RosError> {
        let fqn = names.fully_qualified_node_name();
        let (options, live) = decls.node_options(&params, live_hook);
        let options = options.enable_rosout(rosout);
        let context = create_context(&env)?;
        let node = context
            .new_node(names.ros_node_name()?, options)
            .map_err(|e| RosError::Create {
                node: fqn.clone(),
                what: "node".into(),
                reason: e.to_string(),
            })?;
        live.arm();
        logging::attach_rosout(node.logging_handle());
        log::debug!(
            "node {fqn} on domain {} ({})",
            env.domain_id,
            if env.localhost_only {
                "loopback only"
            } else {
                "all interfaces"
            }
        );
        Ok(RosNode {
            node,
            context,
            names,
            params,
            live,
            spinner: None,
        })
    }

    pub fn names(&self) -> &NameResolver {
        &self.names
    }
    /// Validated startup parameter values.
    pub fn params(&self) -> &ParamValues {
        &self.params
    }
    /// Values as changed live through the parameter services.
    pub fn live_params(&self) -> &LiveParams {
        &self.live
    }
    pub fn node(&self) -> &Node {
        &self.node
    }
    /// Escape hatch for what this layer does not wrap (actions, clients).
    pub fn node_mut(&mut self) -> &mut Node {
        &mut self.node
    }
    pub fn context(&self) -> &Context {
        &self.context
    }
    pub fn domain_id(&self) -> u16 {
        self.context.domain_id()
    }

    fn create_err(&self, what: String, e: impl std::fmt::Display) -> RosError {
        RosError::Create {
            node: self.names.fully_qualified_node_name(),
            what,
            reason: e.to_string(),
        }
    }

    /// Publisher of `M` on `topic` (relative, absolute or `~/`; remapped).
    pub fn create_publisher<M: RosMsg>(
        &mut self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<Publisher<M>, RosError> {
        let name = self.names.topic_name(topic)?;
        let what = format!("publisher {name} [{}]", M::ros_type());
        let t = self
            .node
            .create_topic(&name, M::type_name(), &qos)
            .map_err(|e| self.create_err(what.clone(), e))?;
        self.node
            .create_publisher(&t, Some(qos))
            .map_err(|e| self.create_err(what, e))
    }

    /// Subscription to `M` on `topic` (relative, absolute or `~/`; remapped).
    pub fn create_subscription<M: RosMsg + DeserializeOwned>(
        &mut self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<Subscription<M>, RosError> {
        let name = self.names.topic_name(topic)?;
        let what = format!("subscription {name} [{}]", M::ros_type());
        let t = self
            .node
            .create_topic(&name, M::type_name(), &qos)
            .map_err(|e| self.create_err(what.clone(), e))?;
        self.node
            .create_subscription(&t, Some(qos))
            .map_err(|e| self.create_err(what, e))
    }

    /// Service server for `S` on `service` (resolved like topics). Uses the
    /// "Enhanced" request/reply mapping of rmw_fastrtps, as ros2-client's own
    /// parameter services do (rmw_cyclonedds peers would need `Cyclone`).
    pub fn create_service<S: RosSrv>(
        &mut self,
        service: &str,
    ) -> Result<Server<S::Request, S::Response>, RosError> {
        let name = self.names.topic_name(service)?;
        let what = format!("service {name} [{}/srv/{}]", S::PACKAGE, S::NAME);
        // Services are reliable both ways, as rmw's services default.
        let q = qos::reliable_waiting(10, Duration::from_millis(100));
        self.node
            .create_server(
                ServiceMapping::Enhanced,
                &name,
                &S::type_name(),
                q.clone(),
                q,
            )
            .map_err(|e| self.create_err(what, e))
    }

    /// Run the ros2-client Spinner (discovery bookkeeping and the parameter
    /// services) on its own thread, independent of the caller's executor: a
    /// busy control loop cannot starve parameter requests.
    pub fn start_spinner(&mut self) -> Result<(), RosError> {
        if self.spinner.is_some() {
            return Ok(());
        }
        let spinner = self
            .node
            .spinner()
            .map_err(|e| self.create_err("spinner".into(), e))?;
        let handle = std::thread::Builder::new()
            .name("ros-spinner".into())
            .spawn(move || {
                if let Err(e) = futures::executor::block_on(spinner.spin()) {
                    log::error!("spinner failed: {e}");
                }
            })
            .map_err(|e| self.create_err("spinner thread".into(), e))?;
        self.spinner = Some(handle);
        Ok(())
    }

    /// Leave the ROS graph cleanly: stop and join the spinner, drop the node
    /// (ros2-client then publishes our `ros_discovery_info` without it), give
    /// the DDS thread a moment to send that, and drop the participant (which
    /// announces its disposal). Drop publishers and subscriptions first:
    /// they keep the participant alive.
    pub fn shutdown(mut self) {
        self.node.stop_spinner();
        if let Some(h) = self.spinner.take() {
            let deadline = Instant::now() + Duration::from_secs(2);
            while !h.is_finished() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(10));
            }
            if h.is_finished() {
                let _ = h.join();
            } else {
                log::warn!("spinner did not stop within 2 s; leaving it");
            }
        }
        let RosNode { node, context, .. } = self;
        drop(node);
        // The graph update is sent by the DDS event thread; let it go out.
        std::thread::sleep(Duration::from_millis(200));
        drop(context);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::JointState;
    use ros2_client::ParameterValue;

    /// A domain of our own (leased as the interop tests lease theirs), loopback only.
    fn test_env() -> (crate::context::DomainLease, DdsEnv) {
        let lease =
            crate::context::lease_domain(&crate::context::default_lock_dir(), 1..=100).unwrap();
        let env = DdsEnv {
            domain_id: lease.id(),
            localhost_only: true,
        };
        (lease, env)
    }

    #[test]
    fn node_with_params_and_endpoints() {
        let args = RosArgs::parse([
            "--ros-args",
            "-r",
            "__ns:=/unit",
            "-p",
            "gain:=2",
            "-r",
            "in:=renamed",
        ])
        .unwrap();
        let names = args.resolver("rosnode_test", "/").unwrap();
        let decls = ParamDecls::new()
            .double("gain", 1.0, "")
            .live()
            .range_f64(0.0, 5.0)
            .int("fixed", 1, "");
        let (_lease, env) = test_env();
        let mut n = RosNode::with_env(&args, names, env, decls, None).unwrap();
        assert_eq!(n.params().f64("gain").unwrap(), 2.0);
        assert_eq!(n.node().fully_qualified_name(), "/unit/rosnode_test");
        assert_eq!(
            n.node().get_parameter("gain"),
            Some(ParameterValue::Double(2.0))
        );

        // Live rules through ros2-client's store, as the services apply them.
        let node = n.node();
        assert!(node
            .set_parameter("gain", ParameterValue::Double(3.0))
            .is_ok());
        assert_eq!(
            n.live_params().get("gain"),
            Some(ParameterValue::Double(3.0))
        );
        assert_eq!(n.live_params().generation(), 1);
        let e = node
            .set_parameter("gain", ParameterValue::Double(9.0))
            .unwrap_err();
        assert!(e.contains("outside"), "{e}");
        let e = node
            .set_parameter("fixed", ParameterValue::Integer(2))
            .unwrap_err();
        assert!(e.contains("startup"), "{e}");
        let e = node
            .set_parameter("gain", ParameterValue::String("x".into()))
            .unwrap_err();
        assert!(e.contains("type"), "{e}");
        assert!(node.set_parameter("gain", ParameterValue::NotSet).is_err());
        assert!(node.has_parameter("gain"));

        let _p = n
            .create_publisher::<JointState>("out", qos::PUBLISHER)
            .unwrap();
        let _s = n
            .create_subscription::<JointState>("in", qos::SUBSCRIPTION)
            .unwrap();
        assert!(n
            .create_publisher::<JointState>("bad//x", qos::PUBLISHER)
            .is_err());
        n.start_spinner().unwrap();
        drop((_p, _s));
        n.shutdown();
    }

    #[test]
    fn unknown_param_is_an_error() {
        let args = RosArgs::parse(["--ros-args", "-p", "gian:=2.0"]).unwrap();
        let names = args.resolver("rosnode_test2", "/").unwrap();
        let decls = ParamDecls::new().double("gain", 1.0, "");
        let (_lease, env) = test_env();
        let e = RosNode::with_env(&args, names, env, decls, None)
            .err()
            .unwrap();
        assert!(e.to_string().contains("gian"), "{e}");
    }
}
