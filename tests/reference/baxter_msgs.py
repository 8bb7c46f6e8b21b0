"""baxter_core_msgs classes for rospy, generated at test time by genpy from RethinkRobotics' .msg
text (vendored in devices/baxter/msg) — genpy computes their MD5 sums and (de)serializers itself,
independently of cabwipe's ROS code. Also the ROS environment helpers the Baxter checks share."""
import os
import genpy.dynamic

HERE = os.path.dirname(os.path.abspath(__file__))
MSG_DIR = os.path.join(HERE, "..", "..", "devices", "baxter", "msg", "baxter_core_msgs")


def classes():
    out = {}
    for name in ("JointCommand", "AssemblyState"):
        with open(os.path.join(MSG_DIR, name + ".msg")) as f:
            out.update(genpy.dynamic.generate_dynamic("baxter_core_msgs/" + name, f.read()))
    return out["baxter_core_msgs/JointCommand"], out["baxter_core_msgs/AssemblyState"]


def joint_names(side):
    return ["%s_%s" % (side, j) for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]


def all_joint_names():
    return ["head_nod", "head_pan"] + joint_names("left") + joint_names("right") + ["torso_t0"]
