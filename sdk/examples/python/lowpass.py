"""A user node in Python: a first-order low-pass on every axis of the F/T wrench,
y <- y + a (x - y) with a = 1 - exp(-2 pi f_c / f_s) — the same filter as the Rust example.

Wired in launch/examples/baxter_spiral_lowpass_py.toml between the sensor and frame_transform."""

import math

import cabwipe_node as cw

node = cw.Node.from_env()
alpha = 1.0 - math.exp(-2.0 * math.pi * node.param("cutoff_hz", 30.0) / node.rate_hz)
inp = node.input("wrench", cw.RawWrench)
out = node.output("wrench", cw.RawWrench)
state = None


def step(w):
    global state
    if state is None:
        state = list(w.wrench)
    for i in range(6):
        state[i] += alpha * (w.wrench[i] - state[i])
    w.wrench[:] = state
    return w


node.run(inp, step, out)
