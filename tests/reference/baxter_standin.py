"""A stand-in Baxter on a ROS 1 master, independent of cabwipe's ROS code (rospy, and genpy's
classes from the SDK's .msg text): it publishes /robot/joint_states at 100 Hz (every joint by
name; the limb's joints integrate the velocity commands it receives) and /robot/state (enabled
once /robot/set_super_enable says so), and logs every JointCommand it receives with the
connection header rospy checked it against. `--wrong-type` subscribes the command topic with
another message type instead (std_msgs/Float64MultiArray), as a misconfigured robot would.

usage: baxter_standin.py SIDE Q0_JSON SECONDS OUT.json [--wrong-type]
(ROS_MASTER_URI names the master; prints "ready" when its topics are up.)"""
import json
import signal
import sys
import threading
import time

import rospy
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64, Float64MultiArray, UInt16

from baxter_msgs import all_joint_names, classes, joint_names

JointCommand, AssemblyState = classes()
side, q0, seconds, out_path = sys.argv[1], json.loads(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
wrong = "--wrong-type" in sys.argv[5:]
rospy.init_node("baxter_standin", disable_signals=True)

names = all_joint_names()
own = joint_names(side)
lock = threading.Lock()
q = {n: 0.0 for n in names}
q.update(dict(zip(own, q0)))
v = {n: 0.0 for n in names}
log = {"commands": [], "timeout": None, "rate": None, "header": None, "enables": 0}
state = {"enabled": False}


def on_cmd(m):
    now = time.time()
    with lock:
        h = m._connection_header
        if log["header"] is None:
            log["header"] = {k: h.get(k) for k in ("type", "md5sum", "callerid", "tcp_nodelay", "latching")}
        log["commands"].append({"t": now, "mode": m.mode, "names": list(m.names), "command": list(m.command),
                                "q": [q[n] for n in own]})
        if m.mode == JointCommand.VELOCITY_MODE:
            for n, c in zip(m.names, m.command):
                v[n] = c
        else:
            for n in own:
                v[n] = 0.0


def on_enable(m):
    with lock:
        log["enables"] += 1
        state["enabled"] = bool(m.data)


def on_timeout(m):
    with lock:
        log["timeout"] = m.data


def on_rate(m):
    with lock:
        log["rate"] = m.data


if wrong:
    rospy.Subscriber("/robot/limb/%s/joint_command" % side, Float64MultiArray, lambda m: None)
else:
    rospy.Subscriber("/robot/limb/%s/joint_command" % side, JointCommand, on_cmd, tcp_nodelay=True, queue_size=100)
rospy.Subscriber("/robot/set_super_enable", Bool, on_enable)
rospy.Subscriber("/robot/limb/%s/joint_command_timeout" % side, Float64, on_timeout)
rospy.Subscriber("/robot/joint_state_publish_rate", UInt16, on_rate)
js_pub = rospy.Publisher("/robot/joint_states", JointState, queue_size=10)
st_pub = rospy.Publisher("/robot/state", AssemblyState, queue_size=10, latch=True)

done = threading.Event()
signal.signal(signal.SIGTERM, lambda *_: done.set())
print("ready", flush=True)
t0 = time.time()
rate = rospy.Rate(100)
while not done.is_set() and time.time() - t0 < seconds:
    with lock:
        for n in own:
            q[n] += v[n] * 0.01
        m = JointState(name=names, position=[q[n] for n in names], velocity=[v[n] for n in names],
                       effort=[0.0] * len(names))
        enabled = state["enabled"]
    m.header.stamp = rospy.Time.now()
    js_pub.publish(m)
    st_pub.publish(AssemblyState(ready=enabled, enabled=enabled, stopped=False, error=False,
                                 estop_button=0, estop_source=0))
    rate.sleep()
time.sleep(0.2)
with lock:
    with open(out_path, "w") as f:
        json.dump(log, f)
rospy.signal_shutdown("done")
