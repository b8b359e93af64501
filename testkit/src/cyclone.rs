//! Eclipse Cyclone DDS from PyPI (`cyclonedds`, the DDS under ROS 2's default
//! rmw on Humble and Jazzy) as a peer no one here wrote: the Python that has
//! it (scripts/setup --test-peers makes `COBUILD_PYTHON`), and its discovery
//! pinned to loopback unicast, so multicast on the machine doesn't matter.

use std::process::{Command, Stdio};

/// The Python with `cyclonedds`; `None` (a failure in CI) without one.
pub fn python() -> Option<String> {
    let py = std::env::var("COBUILD_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok = Command::new(&py)
        .args(["-c", "import cyclonedds"])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if ok { Some(py) } else { crate::speech::missing("Python with cyclonedds (pip install cyclonedds==11.0.1)") }
}

/// `CYCLONEDDS_URI` for a peer: loopback, unicast discovery only.
pub const LOOPBACK_ONLY: &str = "<CycloneDDS><Domain><General><AllowMulticast>false</AllowMulticast></General>\
<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>\
<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>";
