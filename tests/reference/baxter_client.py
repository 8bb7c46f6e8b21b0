"""A Baxter client written from baxter_interface's documented behaviour (the Baxter SDK wiki's
"Robot Enable", "Joint Control" and "Joint States" pages; not its code), run against
`cabwipe emulate baxter`: enables the robot, commands one joint's velocity at 100 Hz and sees it
executed, stops commanding and sees the command timeout leave velocity mode and hold the arm,
then e-stops it from software and sees a command ignored until a reset.

usage: baxter_client.py SIDE   (ROS_MASTER_URI names the master); prints one JSON line."""
import json
import sys
import threading
import time

import rospy
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Empty, Float64

from baxter_msgs import classes

JointCommand, AssemblyState = classes()
side = sys.argv[1]
joint = side + "_w2"
rospy.init_node("baxter_client_check", disable_signals=True)

lock = threading.Lock()
last = {"state": None, "js": None}
history = []  # (stamp_s, position, velocity) of `joint`


def on_state(m):
    with lock:
        last["state"] = m


def on_js(m):
    i = m.name.index(joint)
    with lock:
        last["js"] = m
        history.append((m.header.stamp.to_sec(), m.position[i], m.velocity[i]))


rospy.Subscriber("/robot/state", AssemblyState, on_state)
rospy.Subscriber("/robot/joint_states", JointState, on_js)
enable = rospy.Publisher("/robot/set_super_enable", Bool, queue_size=10)
stop = rospy.Publisher("/robot/set_super_stop", Empty, queue_size=10)
reset = rospy.Publisher("/robot/set_super_reset", Empty, queue_size=10)
timeout = rospy.Publisher("/robot/limb/%s/joint_command_timeout" % side, Float64, queue_size=1, latch=True)
cmd = rospy.Publisher("/robot/limb/%s/joint_command" % side, JointCommand, queue_size=1, tcp_nodelay=True)


def wait(pred, seconds, what):
    t0 = time.time()
    while time.time() - t0 < seconds:
        with lock:
            if pred():
                return
        time.sleep(0.01)
    raise SystemExit("timed out waiting for " + what)


def position():
    with lock:
        m = last["js"]
        return m.position[m.name.index(joint)]


out = {}
wait(lambda: last["state"] is not None and last["js"] is not None, 10, "/robot/state and /robot/joint_states")
out["names"] = list(last["js"].name)
# RobotEnable.enable(): publish True until the state says enabled.
t0 = time.time()
while True:
    enable.publish(Bool(True))
    with lock:
        if last["state"].enabled:
            break
    if time.time() - t0 > 5:
        raise SystemExit("the robot did not enable")
    time.sleep(0.1)
out["enabled"] = True
timeout.publish(Float64(0.2))
time.sleep(0.3)
# Velocity mode: 0.3 rad/s on one joint for 1 s at 100 Hz.
q_before = position()
rate = rospy.Rate(100)
t_end = time.time() + 1.0
while time.time() < t_end:
    cmd.publish(JointCommand(mode=JointCommand.VELOCITY_MODE, command=[0.3], names=[joint]))
    rate.sleep()
with lock:
    t_last_cmd = history[-1][0]
q_moving = position()
# Silence: the robot's timeout (0.2 s) leaves velocity mode and holds the position.
time.sleep(0.8)
q_after = position()
with lock:
    after = [h for h in history if h[0] > t_last_cmd]
# When the joint slowed to a sixth of the command (|v| <= 0.05 rad/s), and how still it was
# over the last 0.3 s of the silence (the hold).
slow = [h[0] for h in after if abs(h[2]) <= 0.05]
out["moved_rad"] = q_moving - q_before
out["slowed_after_s"] = slow[0] - t_last_cmd if slow else None
tail = [h[1] for h in after if h[0] >= after[-1][0] - 0.3]
out["hold_motion_rad"] = max(tail) - min(tail)
# Software stop: commands are ignored until a reset (and an enable).
stop.publish(Empty())
wait(lambda: last["state"].stopped, 5, "the stop")
q0 = position()
for _ in range(50):
    cmd.publish(JointCommand(mode=JointCommand.VELOCITY_MODE, command=[0.3], names=[joint]))
    rate.sleep()
out["moved_while_stopped_rad"] = position() - q0
enable.publish(Bool(True))
time.sleep(0.3)
with lock:
    out["enabled_while_stopped"] = bool(last["state"].enabled)
reset.publish(Empty())
wait(lambda: not last["state"].stopped, 5, "the reset")
with lock:
    out["enabled_after_reset"] = bool(last["state"].enabled)
print(json.dumps(out))
rospy.signal_shutdown("done")
