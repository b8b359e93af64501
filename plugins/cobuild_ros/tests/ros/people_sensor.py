"""A site's people sensor as a ROS 2 node would be one, on Eclipse Cyclone DDS
(PyPI `cyclonedds`): it publishes `cobuild_msgs/People` on
`rt/cobuild/site/people` at `--rate` Hz, phase after phase, then falls silent
and exits. Each `--phase SECONDS:ID@X,Y,Z` is a person standing there (site
frame, "world"); `nan` in a position makes that phase's messages garbled.
It prints one JSON object a line: {"ready": true} once its writer is made,
{"phase": i, "first": t} as each phase starts and, last, {"last": t}, the
Unix time of its last good message.

Discovery is pinned to loopback unicast (no multicast) by the caller's
CYCLONEDDS_URI. (Kept beside cyclone_peer.py, whose ROS 2 types it takes; the
app's tests run it from here.)
"""

import argparse
import json
import math
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import sequence
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic

# ROS 2's types, as the task peer beside this file declares them.
from cyclone_peer import Header, Point, Time


@dataclass
class Person(IdlStruct, typename="cobuild_msgs::msg::dds_::Person_"):
    id: str
    head: Point
    hands: sequence[Point]
    # Zero: the header's (a sensor's own people are seen when it says).
    stamp: Time


@dataclass
class People(IdlStruct, typename="cobuild_msgs::msg::dds_::People_"):
    header: Header
    people: sequence[Person]


def phase(text):
    seconds, rest = text.split(":", 1)
    pid, at = rest.split("@", 1)
    x, y, z = (float(v) for v in at.split(","))
    return float(seconds), pid, Point(x=x, y=y, z=z)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--rate", type=float, default=20.0)
    ap.add_argument("--phase", type=phase, action="append", required=True)
    args = ap.parse_args()

    dp = DomainParticipant(args.domain)
    # As a sensor driver publishes: best effort, keep last 1, XCDR1 (ROS 2's).
    qos = Qos(
        Policy.Reliability.BestEffort,
        Policy.History.KeepLast(1),
        Policy.DataRepresentation(use_cdrv0_representation=True),
    )
    writer = DataWriter(dp, Topic(dp, "rt/cobuild/site/people", People), qos=qos)
    print(json.dumps({"ready": True}), flush=True)
    last = None
    for i, (seconds, pid, head) in enumerate(args.phase):
        good = all(math.isfinite(v) for v in (head.x, head.y, head.z))
        start = time.time()
        print(json.dumps({"phase": i, "first": start}), flush=True)
        while time.time() - start < seconds:
            now = time.time()
            stamp = Time(sec=int(now), nanosec=int((now % 1) * 1e9))
            writer.write(People(header=Header(stamp=stamp, frame_id="world"), people=[Person(id=pid, head=head, hands=[], stamp=Time(sec=0, nanosec=0))]))
            if good:
                last = now
            time.sleep(1.0 / args.rate)
    print(json.dumps({"last": last}), flush=True)


if __name__ == "__main__":
    main()
