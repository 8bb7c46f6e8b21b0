"""An independent ROS 2 peer on DDS, sharing no code with cabwipe: Eclipse Cyclone DDS's Python
binding (PyPI: cyclonedds), writing and reading ROS 2 topics by their DDS names (rt/joint_states,
type sensor_msgs::msg::dds_::JointState_, XCDR1 as rmw_cyclonedds_cpp writes it), the types
declared here from the .msg definitions of ros2/common_interfaces.

usage:
  ros2_peer.py arm DOMAIN CONTROLLER_JOINTS_JSON Q0_JSON SECONDS OUT.json [--wrong-type] [--drop JOINT] [--no-controller]
      plays a ros2_control arm to cabwipe's bridge: /joint_states at 200 Hz (every joint by name,
      sorted, as UR's driver lists them), the forward velocity controller's commands taken in
      CONTROLLER_JOINTS order and integrated; logs every command. Q0_JSON maps joint -> angle.
      --wrong-type subscribes the command topic as std_msgs/Float32MultiArray; --drop leaves a
      joint out of /joint_states; --no-controller subscribes nothing.
  ros2_peer.py client DOMAIN CONTROLLER_JOINTS_JSON SECONDS OUT.json JOINT VELOCITY
      drives an arm (cabwipe's emulator): reads /joint_states, sends one command of the wrong
      size, then VELOCITY on JOINT (others 0) for 1 s at 50 Hz, then zero; logs the joints.
  ros2_peer.py wrench DOMAIN TOPIC FRAME SECONDS OUT.json
      a force_torque_sensor_broadcaster: WrenchStamped in FRAME at 200 Hz, force (0, 0, -10) N.
  ros2_peer.py echo DOMAIN TOPIC SECONDS OUT.json
      reads a topic's JointState or WrenchStamped (by the topic's name) and logs them.
Prints "ready" once its entities exist."""
import json
import signal
import sys
import time
from dataclasses import dataclass

from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float32, float64, int32, sequence, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic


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
class Float32MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float32MultiArray_"):
    layout: MultiArrayLayout
    data: sequence[float32]


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Wrench(IdlStruct, typename="geometry_msgs::msg::dds_::Wrench_"):
    force: Vector3
    torque: Vector3


@dataclass
class WrenchStamped(IdlStruct, typename="geometry_msgs::msg::dds_::WrenchStamped_"):
    header: Header
    wrench: Wrench


# rclcpp's default profile (reliable, volatile, keep last 10), in ROS 2's data representation.
QOS = Qos(Policy.Reliability.Reliable(0), Policy.Durability.Volatile, Policy.History.KeepLast(10),
          Policy.DataRepresentation(use_cdrv0_representation=True))
STOP = {"now": False}
signal.signal(signal.SIGTERM, lambda *_: STOP.update(now=True))


def samples(reader, ty):
    """What a reader took, without the writers' dispose and unregister notices (InvalidSample)."""
    return [m for m in reader.take(N=100) if isinstance(m, ty)]


def endpoint(dp, kind, topic, ty):
    t = Topic(dp, "rt/" + topic.lstrip("/"), ty, qos=QOS)
    return kind(dp, t, qos=QOS)


def command(values):
    return Float64MultiArray(MultiArrayLayout([], 0), [float(v) for v in values])


def arm(domain, joints, q0, seconds, out, flags):
    dp = DomainParticipant(domain)
    drop = flags[flags.index("--drop") + 1] if "--drop" in flags else None
    names = sorted(n for n in q0 if n != drop)
    q = dict(q0)
    held = [0.0] * len(joints)
    js = endpoint(dp, DataWriter, "/joint_states", JointState)
    cmd = None
    if "--no-controller" not in flags:
        ty = Float32MultiArray if "--wrong-type" in flags else Float64MultiArray
        cmd = endpoint(dp, DataReader, "/forward_velocity_controller/commands", ty)
    print("ready", flush=True)
    log = {"names": names, "commands": []}
    t0 = last = time.time()
    while not STOP["now"] and time.time() - t0 < seconds:
        now = time.time()
        for j, v in zip(joints, held):
            q[j] += v * (now - last)
        last = now
        for m in (samples(cmd, Float64MultiArray) if "--wrong-type" not in flags else []) if cmd else []:
            log["commands"].append({"t": now, "data": list(m.data)})
            if len(m.data) == len(joints):
                held = list(m.data)
        stamp = Time(int(now), int((now % 1) * 1e9))
        js.write(JointState(Header(stamp, ""), names, [q[n] for n in names], [0.0] * len(names), []))
        time.sleep(0.005)
    log["held"] = held
    json.dump(log, open(out, "w"))


def client(domain, joints, seconds, out, joint, velocity):
    dp = DomainParticipant(domain)
    js = endpoint(dp, DataReader, "/joint_states", JointState)
    cmd = endpoint(dp, DataWriter, "/forward_velocity_controller/commands", Float64MultiArray)
    print("ready", flush=True)
    t0 = time.time()
    latest = None

    def read():
        nonlocal latest
        for m in samples(js, JointState):
            latest = m
    while latest is None and time.time() - t0 < seconds:
        read()
        time.sleep(0.01)
    if latest is None:
        json.dump({"error": "no joint states"}, open(out, "w"))
        return
    # Until the arm's controller has matched this writer, a command could be lost.
    time.sleep(1.0)
    read()
    before = dict(zip(latest.name, latest.position))
    log = {"names": list(latest.name), "before": before}
    cmd.write(command([0.0]))
    k = joints.index(joint)
    v = [0.0] * len(joints)
    v[k] = velocity
    log["t_on"] = time.time()
    while time.time() - log["t_on"] < 1.0:
        cmd.write(command(v))
        time.sleep(0.02)
    cmd.write(command([0.0] * len(joints)))
    log["t_off"] = time.time()
    time.sleep(0.5)
    read()
    log["after"] = dict(zip(latest.name, latest.position))
    json.dump(log, open(out, "w"))


def wrench(domain, topic, frame, seconds, out):
    dp = DomainParticipant(domain)
    w = endpoint(dp, DataWriter, topic, WrenchStamped)
    print("ready", flush=True)
    t0 = time.time()
    n = 0
    while not STOP["now"] and time.time() - t0 < seconds:
        now = time.time()
        stamp = Time(int(now), int((now % 1) * 1e9))
        w.write(WrenchStamped(Header(stamp, frame), Wrench(Vector3(0.0, 0.0, -10.0), Vector3(0.0, 0.0, 0.0))))
        n += 1
        time.sleep(0.005)
    json.dump({"published": n}, open(out, "w"))


def echo(domain, topic, seconds, out):
    dp = DomainParticipant(domain)
    ty = WrenchStamped if "wrench" in topic else JointState
    r = endpoint(dp, DataReader, topic, ty)
    print("ready", flush=True)
    got = []
    t0 = time.time()
    while not STOP["now"] and time.time() - t0 < seconds:
        for m in samples(r, ty):
            if ty is WrenchStamped:
                f, t = m.wrench.force, m.wrench.torque
                got.append({"t": time.time(), "frame_id": m.header.frame_id,
                            "stamp": m.header.stamp.sec + m.header.stamp.nanosec * 1e-9,
                            "force": [f.x, f.y, f.z], "torque": [t.x, t.y, t.z]})
            else:
                got.append({"t": time.time(), "name": list(m.name), "position": list(m.position)})
        time.sleep(0.002)
    json.dump({"messages": got}, open(out, "w"))


mode, domain = sys.argv[1], int(sys.argv[2])
if mode == "arm":
    arm(domain, json.loads(sys.argv[3]), json.loads(sys.argv[4]), float(sys.argv[5]), sys.argv[6], sys.argv[7:])
elif mode == "client":
    client(domain, json.loads(sys.argv[3]), float(sys.argv[4]), sys.argv[5], sys.argv[6], float(sys.argv[7]))
elif mode == "wrench":
    wrench(domain, sys.argv[3], sys.argv[4], float(sys.argv[5]), sys.argv[6])
elif mode == "echo":
    echo(domain, sys.argv[3], float(sys.argv[4]), sys.argv[5])
else:
    sys.exit("unknown mode " + mode)
