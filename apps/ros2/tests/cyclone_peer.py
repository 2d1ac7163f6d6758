"""An independent ROS 2 peer for `synhand ros2`, on Cyclone DDS (its Python binding, from PyPI),
with ROS 2's type and topic names: it sends `std_msgs/msg/Float64MultiArray` inputs and records
the `sensor_msgs/msg/JointState` commands and the `std_msgs/msg/String` status it receives, and
publishes the hand's state as a ROS 2 driver would (`/joint_states`).

    python cyclone_peer.py HAND_ID INPUTS.csv OUT.json

INPUTS.csv: a header of the node's input names, then one input per row. Besides those rows it
sends three bad inputs (a NaN, a wrong length, foreign labels) and one malformed sample (other
fields under the input's type name), which the bridge must refuse.
"""

import csv
import json
import math
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int32, sequence, uint32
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
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str


@dataclass
class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    label: str
    size: uint32
    stride: uint32


@dataclass
class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    dim: sequence[MultiArrayDimension]
    data_offset: uint32


@dataclass
class Float64MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    layout: MultiArrayLayout
    data: sequence[float64]


@dataclass
class NotAnArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    """A malformed sample: the input's type name over other fields."""
    text: str


def main():
    hand, inputs_csv, out = sys.argv[1:4]
    with open(inputs_csv) as f:
        rows = list(csv.reader(f))
    names, rows = rows[0], [[float(x) for x in r] for r in rows[1:]]
    qos = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.History.KeepLast(1000),
              Policy.Durability.Volatile)
    dp = DomainParticipant(0)
    commands = DataReader(dp, Topic(dp, f"rt/{hand}/joint_commands", JointState), qos=qos)
    status = DataReader(dp, Topic(dp, f"rt/{hand}/status", String), qos=qos)
    writer = DataWriter(dp, Topic(dp, f"rt/{hand}/synergy_input", Float64MultiArray), qos=qos)
    states = DataWriter(dp, Topic(dp, "rt/joint_states", JointState), qos=qos)
    t0 = time.time()
    while not (writer.get_matched_subscriptions() and commands.get_matched_publications()):
        if time.time() - t0 > 30:
            sys.exit("the bridge was not discovered within 30 s")
        time.sleep(0.05)
    # the first command shows the bridge is carrying the node's commands
    received, actuators = [], None
    while not received and time.time() - t0 < 30:
        for s in commands.take(N=1000):
            received.append(list(s.position))
            actuators = list(s.name)
        time.sleep(0.02)
    if not received:
        sys.exit("no command reached the peer within 30 s")

    def send(labels, data):
        dims = [MultiArrayDimension(label=l, size=1, stride=1) for l in labels]
        writer.write(Float64MultiArray(layout=MultiArrayLayout(dim=dims, data_offset=0), data=data))

    # a second participant, whose writer puts bytes that are not a Float64MultiArray on the topic
    dp_bad = DomainParticipant(0)
    bad_writer = DataWriter(dp_bad, Topic(dp_bad, f"rt/{hand}/synergy_input", NotAnArray), qos=qos)
    while not bad_writer.get_matched_subscriptions() and time.time() - t0 < 30:
        time.sleep(0.05)
    for i, r in enumerate(rows):
        send(names, r)
        if i == len(rows) // 2:  # the bad ones, in the middle of the run
            send(names, [math.nan] + r[1:])
            send(names, r[:-1])
            send([n + "_other" for n in names], r)
            bad_writer.write(NotAnArray(text="not an array"))
        time.sleep(0.005)
        received += [list(s.position) for s in commands.take(N=1000)]
    # the hand's measured state, as a ROS 2 driver publishes it (names in reverse order)
    while not states.get_matched_subscriptions() and time.time() - t0 < 30:
        time.sleep(0.05)
    state = [0.01 * (i + 1) for i in range(len(actuators))]
    for _ in range(5):
        states.write(JointState(header=Header(stamp=Time(sec=0, nanosec=0), frame_id=hand),
                                name=actuators[::-1], position=state[::-1], velocity=[], effort=[]))
        time.sleep(0.02)
    deadline = time.time() + 3
    last_status = None
    while time.time() < deadline:
        received += [list(s.position) for s in commands.take(N=1000)]
        for s in status.take(N=1000):
            last_status = json.loads(s.data)
        time.sleep(0.02)
    with open(out, "w") as f:
        json.dump({"commands": received, "actuators": actuators, "state_sent": state,
                   "status": last_status}, f)


if __name__ == "__main__":
    main()
