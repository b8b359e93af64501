//! A ROS 2 node on a domain, names under a namespace, and the QoS profiles
//! ROS 2 uses by default (so `ros2 topic echo` and MoveIt see what we publish).

use ros2_client::ros2::{QosPolicies, QosPolicyBuilder, policy};
use ros2_client::{Context, ContextOptions, Name, Node, NodeName, NodeOptions};

use crate::RosError;

/// Makes a node named `name` under `namespace` on DDS domain `domain`.
pub fn make_node(domain: u16, namespace: &str, name: &str) -> Result<Node, RosError> {
    let context = Context::with_options(ContextOptions::new().domain_id(domain))
        .map_err(|e| RosError::Dds(format!("cannot join DDS domain {domain}: {e:?}")))?;
    let ns = if namespace.trim_matches('/').is_empty() {
        "/".to_string()
    } else {
        format!("/{}", namespace.trim_matches('/'))
    };
    let node_name =
        NodeName::new(&ns, name).map_err(|e| RosError::Name(format!("node {ns}/{name}: {e:?}")))?;
    let node = context
        .new_node(node_name, NodeOptions::new().enable_rosout(false))
        .map_err(|e| RosError::Dds(format!("cannot make node {ns}/{name}: {e:?}")))?;
    pace();
    Ok(node)
}

/// A node's own thread, `name`: `make` runs on it first (the node, its
/// endpoints), and its error comes back from here; then `run` has what it
/// made until it returns. The bridge, the authority client and the people
/// listener each run on one.
pub fn spawn_thread<T: 'static>(
    name: &str,
    make: impl FnOnce() -> Result<T, RosError> + Send + 'static,
    run: impl FnOnce(T) + Send + 'static,
) -> Result<std::thread::JoinHandle<()>, RosError> {
    let (ready_tx, ready_rx) = std::sync::mpsc::sync_channel(1);
    let thread = std::thread::Builder::new()
        .name(name.into())
        .spawn(move || match make() {
            Ok(made) => {
                let _ = ready_tx.send(Ok(()));
                run(made);
            }
            Err(e) => {
                let _ = ready_tx.send(Err(e));
            }
        })
        .map_err(|e| RosError::Dds(format!("cannot start the {name} thread: {e}")))?;
    match ready_rx.recv() {
        Ok(Ok(())) => Ok(thread),
        Ok(Err(e)) => Err(e),
        Err(_) => Err(RosError::Dds(format!("the {name} thread ended at start"))),
    }
}

/// Lets RustDDS's discovery thread take in the endpoints just made. Its
/// command queue holds 64 entries and is not waited on: a burst of new
/// readers and writers on a busy machine overflows it, and an endpoint
/// dropped there is never announced (its peers never match it). Called
/// between groups of endpoints; costs a few hundred milliseconds at start.
pub fn pace() {
    std::thread::sleep(std::time::Duration::from_millis(40));
}

/// An endpoint just made (or why not, as a [`RosError`]), then [`pace`]: every
/// topic, reader, writer, service and action is made through this.
pub fn created<T>(r: Result<T, ros2_client::ros2::CreateError>) -> Result<T, RosError> {
    let made = r.map_err(|e| RosError::Dds(format!("{e:?}")))?;
    pace();
    Ok(made)
}

/// `name` ("/joint_states", "arm_controller/follow_joint_trajectory") under
/// `namespace` ("" or "robot1"), as an absolute ROS name.
pub fn ros_name(namespace: &str, name: &str) -> Result<Name, RosError> {
    let full = join(namespace, name);
    let (ns, base) = match full.rfind('/') {
        Some(0) => ("/", &full[1..]),
        Some(i) => (&full[..i], &full[i + 1..]),
        None => ("/", full.as_str()),
    };
    Name::new(ns, base).map_err(|e| RosError::Name(format!("{full:?}: {e:?}")))
}

/// `namespace` and `name` joined as an absolute name, for messages.
pub fn join(namespace: &str, name: &str) -> String {
    let ns = namespace.trim_matches('/');
    let n = name.trim_start_matches('/');
    if ns.is_empty() {
        format!("/{n}")
    } else {
        format!("/{ns}/{n}")
    }
}

/// ROS 2's default for topics and services: reliable, volatile, keep last 10.
pub fn default_qos() -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(policy::Reliability::Reliable {
            max_blocking_time: ros2_client::ros2::Duration::from_millis(100),
        })
        .durability(policy::Durability::Volatile)
        .history(policy::History::KeepLast { depth: 10 })
        .build()
}

/// ROS 2's sensor-data profile: best effort, keep last 5. A best-effort
/// reader matches reliable and best-effort writers alike.
pub fn sensor_qos() -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(policy::Reliability::BestEffort)
        .durability(policy::Durability::Volatile)
        .history(policy::History::KeepLast { depth: 5 })
        .build()
}

/// Latched state: reliable, transient local, keep last 1 (a late joiner gets
/// the latest sample), as for `/robot_description`.
pub fn latched_qos() -> QosPolicies {
    transient_local_qos(1)
}

/// Reliable, transient local, keep last `depth`: a late joiner gets the
/// last `depth` samples.
pub fn transient_local_qos(depth: usize) -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(policy::Reliability::Reliable {
            max_blocking_time: ros2_client::ros2::Duration::from_millis(100),
        })
        .durability(policy::Durability::TransientLocal)
        .history(policy::History::KeepLast { depth: depth as i32 })
        .build()
}

/// Action status: transient local (ROS 2's `rcl_action` default).
pub fn status_qos() -> QosPolicies {
    latched_qos()
}

/// Warns about dropped messages (`what`: "a JointState") at most once a
/// second per reason, with how many more came since.
pub struct DropLog {
    what: &'static str,
    last: Vec<(String, std::time::Instant, u64)>,
}

impl DropLog {
    pub fn new(what: &'static str) -> Self {
        DropLog { what, last: Vec::new() }
    }

    /// One message from `source` dropped for `reason`.
    pub fn note(&mut self, source: &str, reason: &str) {
        let now = std::time::Instant::now();
        let what = self.what;
        match self.last.iter_mut().find(|(r, ..)| r == reason) {
            Some((_, at, n)) if now.duration_since(*at) < std::time::Duration::from_secs(1) => *n += 1,
            Some((_, at, n)) => {
                tracing::warn!("ros: dropped {what} on {source}: {reason} ({} more since)", *n);
                *at = now;
                *n = 0;
            }
            None => {
                tracing::warn!("ros: dropped {what} on {source}: {reason}");
                self.last.push((reason.to_string(), now, 0));
            }
        }
    }
}
