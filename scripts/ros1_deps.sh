#!/usr/bin/env bash
# Debian's ROS 1 (Noetic-era, 1.15) master and Python client for the Baxter tests, unpacked into
# target/ros1 without root: `apt-get download` the packages and `dpkg -x` them (nothing is
# installed on the system). Their Python dependencies from PyPI go into target/pydeps with the
# other test packages (tests/reference/requirements.txt). The tests run
#   PYTHONPATH=target/pydeps:target/ros1/usr/lib/python3/dist-packages python3 target/ros1/usr/bin/rosmaster
# and rospy/rostopic/genpy from the same place. Fails (non-zero, with the install line) where
# apt cannot download: the tests never skip silently.
set -euo pipefail
cd "$(dirname "$0")/.."
dest=target/ros1
packages=(python3-rosmaster python3-rospy python3-rostopic python3-genpy python3-genmsg python3-rosgraph
    python3-rosgraph-msgs python3-roslib python3-std-msgs python3-roscpp-msg python3-rosbag python3-roslz4
    python3-rospkg python3-catkin-pkg python3-catkin python3-sensor-msgs python3-geometry-msgs)
if [ -f "$dest/.complete" ] && [ "$(cat "$dest/.complete")" = "${packages[*]}" ]; then
    exit 0
fi
if ! command -v apt-get >/dev/null || ! command -v dpkg >/dev/null; then
    echo "ros1_deps: needs Debian's apt-get and dpkg (Debian 12 ships ROS 1): or install by hand:" >&2
    echo "  sudo apt-get install ${packages[*]}" >&2
    exit 1
fi
rm -rf "$dest" && mkdir -p "$dest/debs"
# The package lists may be missing on a fresh machine (root can update them; others need them).
if ! (cd "$dest/debs" && apt-get download -qq "${packages[@]}" 2>/dev/null); then
    if [ "$(id -u)" = 0 ]; then
        apt-get update -qq
        (cd "$dest/debs" && apt-get download -qq "${packages[@]}" 2>/dev/null)
    else
        echo "ros1_deps: apt-get download failed; run \`sudo apt-get update\` or install by hand:" >&2
        echo "  sudo apt-get install ${packages[*]}" >&2
        exit 1
    fi
fi
for d in "$dest"/debs/*.deb; do
    dpkg -x "$d" "$dest"
done
echo "${packages[*]}" > "$dest/.complete"
