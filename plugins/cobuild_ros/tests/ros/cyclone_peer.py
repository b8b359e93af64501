"""A DDS peer that no one here wrote: Eclipse Cyclone DDS (PyPI `cyclonedds`),
speaking ROS 2's type and topic names. It publishes `sensor_msgs/JointState` on
`rt/joint_states` and prints, one JSON object a line, every
`cobuild_msgs/InstallTask` and `SiteState` it receives, until it has seen
`--want` messages or `--seconds` pass.

Discovery is pinned to loopback unicast (no multicast) by the caller's
CYCLONEDDS_URI.
"""

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int32, int64, sequence, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header
    name: sequence[str]
    position: sequence[float64]
    velocity: sequence[float64]
    effort: sequence[float64]


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64
    y: float64
    z: float64
    w: float64


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point
    orientation: Quaternion


@dataclass
class InstallTask(IdlStruct, typename="cobuild_msgs::msg::dds_::InstallTask_"):
    header: Header
    site: str
    target_id: str
    destination_id: str
    target_pose: Pose
    destination_pose: Pose


@dataclass
class Installation(IdlStruct, typename="cobuild_msgs::msg::dds_::Installation_"):
    target_id: str
    destination_id: str


@dataclass
class SpaceBox(IdlStruct, typename="cobuild_msgs::msg::dds_::SpaceBox_"):
    min: Point
    max: Point


@dataclass
class TaskHold(IdlStruct, typename="cobuild_msgs::msg::dds_::TaskHold_"):
    target_id: str
    destination_id: str
    worker: str
    robot: str
    started: bool
    swept: sequence[SpaceBox]


@dataclass
class TaskEvent(IdlStruct, typename="cobuild_msgs::msg::dds_::TaskEvent_"):
    header: Header
    seq: int64
    kind: str
    target_id: str
    destination_id: str
    worker: str
    robot: str
    detail: str


@dataclass
class RobotSpace(IdlStruct, typename="cobuild_msgs::msg::dds_::RobotSpace_"):
    worker: str
    robot: str
    space: sequence[SpaceBox]


@dataclass
class SiteState(IdlStruct, typename="cobuild_msgs::msg::dds_::SiteState_"):
    header: Header
    site: str
    installed: sequence[Installation]
    executing: sequence[Installation]
    held: sequence[TaskHold]
    standing: sequence[RobotSpace]


def boxes(bs):
    """SpaceBoxes as [[min], [max]] lists."""
    return [[[b.min.x, b.min.y, b.min.z], [b.max.x, b.max.y, b.max.z]] for b in bs]


def pose(p):
    return {
        "position": [p.position.x, p.position.y, p.position.z],
        "orientation": [p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w],
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--joints", required=True, help="comma-separated joint names")
    ap.add_argument("--positions", required=True, help="comma-separated, one per joint")
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--want", type=int, default=2, help="task and site messages to wait for")
    ap.add_argument("--want-events", type=int, default=0, help="with --want 0: the task events to wait for")
    args = ap.parse_args()

    names = args.joints.split(",")
    dp = DomainParticipant(args.domain)
    # ROS 2 (rmw_cyclonedds_cpp) writes XCDR1; reliable, volatile, keep last 10.
    xcdr1 = Policy.DataRepresentation(use_cdrv0_representation=True)
    js_qos = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.History.KeepLast(10), xcdr1)

    def transient_local(depth):
        return Qos(
            Policy.Reliability.Reliable(duration(milliseconds=100)),
            Policy.Durability.TransientLocal,
            Policy.History.KeepLast(depth),
            xcdr1,
        )

    latched = transient_local(1)
    js_writer = DataWriter(dp, Topic(dp, "rt/joint_states", JointState), qos=js_qos)
    task_reader = DataReader(dp, Topic(dp, "rt/cobuild/task", InstallTask), qos=latched)
    site_reader = DataReader(dp, Topic(dp, "rt/cobuild/site_state", SiteState), qos=latched)
    # The site authority's task log: transient local, keep last 100.
    event_reader = DataReader(dp, Topic(dp, "rt/cobuild/site/events", TaskEvent), qos=transient_local(100))

    print(json.dumps({"ready": True}), flush=True)
    seen = 0
    end = time.time() + args.seconds
    k = 0
    events = 0

    def waiting():
        if args.want_events:
            return events < args.want_events
        return seen < args.want

    while time.time() < end and waiting():
        now = time.time()
        stamp = Time(sec=int(now), nanosec=int((now % 1) * 1e9))
        # A slow wave on the first joint, the rest where --positions says.
        pos = [float(p) for p in args.positions.split(",")]
        pos[0] += 0.1 * math.sin(k / 50.0)
        js_writer.write(
            JointState(
                header=Header(stamp=stamp, frame_id=""),
                name=names,
                position=pos,
                velocity=[0.0] * len(names),
                effort=[],
            )
        )
        k += 1
        for t in task_reader.take(N=10):
            if not isinstance(t, InstallTask):
                continue
            seen += 1
            print(
                json.dumps(
                    {
                        "task": {
                            "site": t.site,
                            "target_id": t.target_id,
                            "destination_id": t.destination_id,
                            "frame_id": t.header.frame_id,
                            "target_pose": pose(t.target_pose),
                            "destination_pose": pose(t.destination_pose),
                        }
                    }
                ),
                flush=True,
            )
        for e in event_reader.take(N=100):
            if not isinstance(e, TaskEvent):
                continue
            events += 1
            print(
                json.dumps(
                    {
                        "event": {
                            "seq": e.seq,
                            "kind": e.kind,
                            "task": [e.target_id, e.destination_id],
                            "worker": e.worker,
                            "robot": e.robot,
                            "detail": e.detail,
                            "stamp": e.header.stamp.sec + e.header.stamp.nanosec * 1e-9,
                        }
                    }
                ),
                flush=True,
            )
        for s in site_reader.take(N=10):
            if not isinstance(s, SiteState):
                continue
            seen += 1
            print(
                json.dumps(
                    {
                        "site": {
                            "site": s.site,
                            "installed": [[i.target_id, i.destination_id] for i in s.installed],
                            "executing": [[i.target_id, i.destination_id] for i in s.executing],
                            "held": [
                                [
                                    h.target_id,
                                    h.destination_id,
                                    h.worker,
                                    h.robot,
                                    h.started,
                                    boxes(h.swept),
                                ]
                                for h in s.held
                            ],
                            "standing": [
                                [r.worker, r.robot, boxes(r.space)]
                                for r in s.standing
                            ],
                        }
                    }
                ),
                flush=True,
            )
        time.sleep(0.01)
    print(json.dumps({"done": True, "seen": seen, "events": events}), flush=True)
    return 0 if not waiting() else 1


if __name__ == "__main__":
    sys.exit(main())
