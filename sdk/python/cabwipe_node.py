"""Write a cabwipe graph node in Python.

A node declared in a manifest's ``[[launch.node]]`` table with ``python = "my_node.py"`` is started
by ``cabwipe launch`` with this module on its ``PYTHONPATH`` (the launcher writes the copy that
matches its own message layouts). It shares the graph's iceoryx2 shared memory with the Rust
stages through the official ``iceoryx2`` Python package (``pip install iceoryx2==0.10.0``)::

    import cabwipe_node as cw

    node = cw.Node.from_env()
    inp = node.input("wrench", cw.RawWrench)
    out = node.output("wrench", cw.RawWrench)

    def step(w):            # a cw.RawWrench in, a cw.RawWrench (or None) out
        return w

    node.run(inp, step, out)

The message types are ``ctypes`` structures laid out as the ``#[repr(C)]`` Rust structs of
``cabwipe_interfaces`` (type names ``cabwipe/v1/<Type>``; a test round-trips every one between the
two languages). Units SI, frames as in the paper; see the README's "Writing your own component".

What the SDK does for the node, as the Rust SDK does: opens each port by the name the manifest
gives it, checks its declared type, writes the lineage header of every output (the node's own
``seq`` and generation, the sensor sample's ``source_seq``, stamp and wall time copied from the
input), drops stale or duplicated inputs (an older generation of a restarted or swapped producer,
a sample not newer than the last), sends its account to the launcher (``component/stats``), and
in a lockstep graph says when its ports are open and which samples it published nothing for.
"""

import ctypes
import json
import math
import os
import sys
import time

import iceoryx2 as iox2

MAX_JOINTS = 16
MAX_CONTACT_POINTS = 256
STATS_INPUTS = 3
DEVICE_COUNTERS = 8
SKIP_NO_OUTPUT = 0
SKIP_READY = 1

_F64 = ctypes.c_double
_U64 = ctypes.c_uint64
_U32 = ctypes.c_uint32


class _Message(ctypes.Structure):
    """A cabwipe message: iceoryx2 checks its type name, size and alignment on connect."""

    NAME = ""

    @classmethod
    def type_name(cls):
        return "cabwipe/v1/" + cls.NAME


def _message(name, fields):
    return type(name, (_Message,), {"NAME": name, "_fields_": fields})


class Header(ctypes.Structure):
    """Lineage: this message's number, and the sensor sample it descends from."""

    _fields_ = [
        ("seq", _U64),
        ("source_seq", _U64),
        ("source_stamp_ns", _U64),
        ("origin_wall_ns", _U64),
        ("generation", _U32),
        ("_reserved", _U32),
    ]

    @classmethod
    def type_name(cls):
        return "cabwipe/v1/Header"


_H = [("header", Header)]

RawWrench = _message("RawWrench", _H + [("wrench", _F64 * 6)])
JointState = _message(
    "JointState",
    _H
    + [
        ("stamp_ns", _U64),
        ("count", _U32),
        ("_reserved", _U32),
        ("position", _F64 * MAX_JOINTS),
        ("velocity", _F64 * MAX_JOINTS),
    ],
)
JointVelocityCommand = _message(
    "JointVelocityCommand",
    _H
    + [
        ("joint_state_seq", _U64),
        ("force_twist_seq", _U64),
        ("motion_twist_seq", _U64),
        ("count", _U32),
        ("limited", _U32),
        ("velocity", _F64 * MAX_JOINTS),
    ],
)
ContactState = _message(
    "ContactState",
    _H
    + [
        ("wrench_seq", _U64),
        ("joint_state_seq", _U64),
        ("wrench_s", _F64 * 6),
        ("position_g", _F64 * 3),
        ("orientation_g", _F64 * 4),
        ("bias_f", _F64 * 6),
        ("flags", _U32),
        ("_reserved", _U32),
    ],
)
ForceTwist = _message("ForceTwist", _H + [("contact_seq", _U64), ("twist", _F64 * 6)])
MotionTwist = _message(
    "MotionTwist",
    _H
    + [
        ("contact_seq", _U64),
        ("twist", _F64 * 6),
        ("selection", _F64 * 6),
        ("phase", _U32),
        ("_reserved", _U32),
    ],
)
TrackingStatus = _message(
    "TrackingStatus",
    _H
    + [
        ("contact_seq", _U64),
        ("phase", _U32),
        ("fault", _U32),
        ("theta_hat", _F64),
        ("path_length", _F64),
        ("tracking_error", _F64),
        ("projected", _F64 * 2),
        ("closest", _F64 * 2),
    ],
)
SimTruth = _message(
    "SimTruth",
    _H
    + [
        ("normal_force", _F64),
        ("surface_normal", _F64 * 3),
        ("tool_axis", _F64 * 3),
        ("limit_hits", _U64),
        ("max_velocity_ratio", _F64),
        ("missed_cycles", _U64),
        ("contact_count", _U32),
        ("_reserved", _U32),
        ("contact_points", (_F64 * 3) * MAX_CONTACT_POINTS),
    ],
)
ActuatorStatus = _message(
    "ActuatorStatus",
    _H
    + [
        ("command_seq", _U64),
        ("latency_ns", _U64),
        ("rejected", _U64),
        ("clamped", _U64),
        ("watchdog_cycles", _U64),
    ],
)
SampleSkipped = _message(
    "SampleSkipped", _H + [("component", ctypes.c_uint8 * 32), ("reason", _U32), ("_reserved", _U32)]
)
ComponentStats = _message(
    "ComponentStats",
    _H
    + [
        ("component", ctypes.c_uint8 * 32),
        ("rejected", _U64),
        ("dropped", _U64),
        ("cpu_ns", _U64),
        ("input_count", _U64 * STATS_INPUTS),
        ("input_latency_ns", (_U64 * 4) * STATS_INPUTS),
        ("device", _U64 * DEVICE_COUNTERS),
        ("last", _U32),
        ("_reserved", _U32),
    ],
)

#: The message types a node may declare in ``outputs`` (by name).
MESSAGES = {
    t.NAME: t
    for t in [
        RawWrench,
        JointState,
        JointVelocityCommand,
        ContactState,
        ForceTwist,
        MotionTwist,
        TrackingStatus,
        SimTruth,
        ActuatorStatus,
    ]
}

COMPONENT_STATS = "component/stats"
LOCKSTEP_SKIP = "lockstep/skip"


class NodeError(Exception):
    """A node's ports do not match its manifest, or it was not started by ``cabwipe launch``."""


def monotonic_ns():
    """CLOCK_MONOTONIC (ns), the clock of ``Header.origin_wall_ns``."""
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


def _text(s, n=32):
    b = s.encode()[:n]
    return (ctypes.c_uint8 * n)(*b)


def _non_finite(msg):
    """The name of the first float field of ``msg`` that is NaN or infinite, if any."""
    for name, ty in msg._fields_:
        v = getattr(msg, name)
        if isinstance(v, float):
            if not math.isfinite(v):
                return name
        elif isinstance(v, ctypes.Array) and getattr(ty, "_type_", None) is _F64:
            for i, x in enumerate(v):
                if not math.isfinite(x):
                    return f"{name}[{i}]"
    return None


class _Freshness:
    """Drops a message from an older publisher generation, or not newer than the last sample."""

    def __init__(self):
        self.generation = 0
        self.last = None
        self.dropped = 0

    def accept(self, h):
        if h.generation < self.generation or (self.last is not None and h.source_seq <= self.last):
            self.dropped += 1
            return False
        self.generation = h.generation
        self.last = h.source_seq
        return True


class _Service:
    """One service opened as the Rust runtime opens it (the launcher hands over its QoS)."""

    def __init__(self, node, service, ty):
        q = node._qos(service)
        name = iox2.ServiceName.new("cabwipe/" + service)
        self.service = service
        self.ty = ty
        self.lossless = q["lossless"]
        self.pubsub = (
            node._iox.service_builder(name)
            .publish_subscribe(ty)
            .enable_safe_overflow(not q["lossless"])
            .max_publishers(q["max_publishers"])
            .max_subscribers(q["max_subscribers"])
            .subscriber_max_buffer_size(q["buffer"])
            .history_size(0)
            .max_nodes(q["max_nodes"])
            .open_or_create()
        )
        self.event = (
            node._iox.service_builder(iox2.ServiceName.new("cabwipe/" + service + "/event"))
            .event()
            .max_notifiers(q["max_notifiers"])
            .max_listeners(q["max_listeners"])
            .max_nodes(q["max_nodes"])
            .open_or_create()
        )


class Input:
    """An input: drains every fresh message, oldest first."""

    def __init__(self, node, service, ty):
        s = _Service(node, service, ty)
        self.service = service
        self.ty = ty
        self._sub = s.pubsub.subscriber_builder().create()
        self.listener = s.event.listener_builder().create()
        self._fresh = _Freshness()
        self.count = 0
        self._latency = []

    def drain(self):
        """The fresh messages received since the last call (copies), oldest first."""
        self.listener.try_wait()
        out = []
        while True:
            sample = self._sub.receive()
            if sample is None:
                return out
            m = self.ty.from_buffer_copy(sample.payload().contents)
            del sample
            if self._fresh.accept(m.header):
                self.count += 1
                if m.header.origin_wall_ns > 0 and len(self._latency) < 1_000_000:
                    self._latency.append(max(0, monotonic_ns() - m.header.origin_wall_ns))
                out.append(m)

    def _percentiles(self):
        v = sorted(self._latency)
        if not v:
            return [0, 0, 0, 0]

        def q(p):
            return v[min(len(v), max(1, int(-(-p * len(v) // 1)))) - 1]

        return [q(0.5), q(0.99), q(0.999), v[-1]]


class Output:
    """An output: every message goes out with the node's own header."""

    def __init__(self, node, service, ty):
        s = _Service(node, service, ty)
        self.service = service
        self.ty = ty
        strategy = iox2.BackpressureStrategy.RetryUntilDelivered if s.lossless else iox2.BackpressureStrategy.DiscardData
        self._pub = s.pubsub.publisher_builder().backpressure_strategy(strategy).create()
        self._notifier = s.event.notifier_builder().create()
        self._generation = node.generation
        self.seq = 0
        self.rejected = 0

    def send(self, msg, source):
        """Publishes ``msg`` as descending from the message whose header is ``source``. A message
        with a non-finite number is not published (returns False; the stages downstream would
        reject it anyway): the node's account counts it, and stderr names the field once."""
        if not isinstance(msg, self.ty):
            raise NodeError(f"output `{self.service}` carries {self.ty.NAME}, not {type(msg).__name__}")
        bad = _non_finite(msg)
        if bad is not None:
            self.rejected += 1
            if self.rejected == 1:
                print(f"{self.service}: not published: `{bad}` is not finite", file=sys.stderr, flush=True)
            return False
        h = msg.header
        h.seq = self.seq
        h.generation = self._generation
        h.source_seq = source.source_seq
        h.source_stamp_ns = source.source_stamp_ns
        h.origin_wall_ns = source.origin_wall_ns
        h._reserved = 0
        self.seq += 1
        self.send_as_is(msg)
        return True

    def send_as_is(self, msg):
        """Publishes ``msg`` with its header untouched (for tools that forward messages)."""
        self._pub.send_copy(msg)
        self._notifier.notify()


class Node:
    """The node as ``cabwipe launch`` started it: its graph, its ports by name, its parameters."""

    def __init__(self, spec, prefix, generation):
        self.spec = spec
        self.name = spec["name"]
        self.rate_hz = spec["rate_hz"]
        self.params = spec.get("params", {})
        self.generation = generation
        cfg = iox2.config.default()
        cfg.global_cfg.prefix = iox2.FileName.new(prefix)
        self._iox = (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new(self.name))
            .config(cfg)
            .signal_handling_mode(iox2.SignalHandlingMode.HandleTerminationRequests)
            .create(iox2.ServiceType.Ipc)
        )
        lossless = self._qos(LOCKSTEP_SKIP)["lossless"]
        self._skips = Output(self, LOCKSTEP_SKIP, SampleSkipped) if lossless else None
        self._stats = Output(self, COMPONENT_STATS, ComponentStats)
        self._stats_seq = 0
        self._inputs = []
        self._outputs = []
        self.rejected = 0

    @classmethod
    def from_env(cls):
        """The node described by ``CABWIPE_NODE`` in the graph ``CABWIPE_GRAPH``."""
        for var in ("CABWIPE_NODE", "CABWIPE_GRAPH"):
            if var not in os.environ:
                raise NodeError(f"not started by `cabwipe launch`: {var} is not set")
        spec = json.loads(os.environ["CABWIPE_NODE"])
        return cls(spec, os.environ["CABWIPE_GRAPH"], int(os.environ.get("CABWIPE_GENERATION", "0")))

    def _qos(self, service):
        q = self.spec.get("qos", {}).get(service)
        if q is None:
            raise NodeError(f"the launcher gave no settings for service `{service}`")
        return q

    def _port(self, kind, ports, name, ty):
        for p in ports:
            if p["name"] == name:
                if p["type"] != ty.NAME:
                    raise NodeError(
                        f"{kind} `{name}` of node `{self.name}` is {p['type']} in the manifest, "
                        f"but the node opens it as {ty.NAME}"
                    )
                return p["service"]
        have = ", ".join(p["name"] for p in ports) or "none"
        raise NodeError(f"node `{self.name}` has no {kind} `{name}` in the manifest (its {kind}s: {have})")

    def input(self, name, ty):
        """The input the manifest names ``name``, of message type ``ty``."""
        i = Input(self, self._port("input", self.spec["inputs"], name, ty), ty)
        self._inputs.append(i)
        return i

    def output(self, name, ty):
        """The output the manifest names ``name``, of message type ``ty``."""
        o = Output(self, self._port("output", self.spec["outputs"], name, ty), ty)
        self._outputs.append(o)
        return o

    def param(self, key, default=None):
        return self.params.get(key, default)

    def _lockstep(self, reason, source_seq):
        if self._skips is None:
            return
        m = SampleSkipped(component=_text(self.name), reason=reason)
        self._skips.send(m, Header(source_seq=source_seq))

    def ready(self):
        """Every port is open (a lockstep plant waits for this before its first sample)."""
        self._lockstep(SKIP_READY, 2**64 - 1)

    def skip(self, header):
        """The sample ``header`` descends from gets nothing from this node."""
        self._lockstep(SKIP_NO_OUTPUT, header.source_seq)

    def send_account(self, last=False):
        """The node's account in the launcher's summary (rejected, dropped, CPU, latencies)."""
        rejected = self.rejected + sum(o.rejected for o in self._outputs)
        s = ComponentStats(component=_text(self.name), rejected=rejected, last=int(last))
        s.cpu_ns = time.process_time_ns()
        for k, i in enumerate(self._inputs[:STATS_INPUTS]):
            s.dropped += i._fresh.dropped
            s.input_count[k] = i.count
            for j, v in enumerate(i._percentiles()):
                s.input_latency_ns[k][j] = v
        s.header.seq = self._stats_seq
        s.header.generation = self.generation
        self._stats_seq += 1
        self._stats.send_as_is(s)

    def serve(self, inputs, on):
        """Sleeps until one of ``inputs`` has data (or five periods pass), then calls
        ``on(index or None)``. Says ``ready`` first; sends the account about once a second and at
        the end. Returns on SIGINT/SIGTERM."""
        ws = iox2.WaitSetBuilder.new().create(iox2.ServiceType.Ipc)
        guards = [ws.attach_notification(i.listener) for i in inputs]
        timeout = iox2.Duration.from_secs_f64(5.0 / self.rate_hz)
        self.ready()
        last = monotonic_ns()
        try:
            while True:
                ids, result = ws.wait_and_process_with_timeout(timeout)
                if result in (iox2.WaitSetRunResult.Interrupt, iox2.WaitSetRunResult.TerminationRequest):
                    return
                woken = [k for k, g in enumerate(guards) if any(a.has_event_from(g) for a in ids)]
                for k in woken or [None]:
                    on(k)
                if monotonic_ns() - last >= 1_000_000_000:
                    last = monotonic_ns()
                    self.send_account()
        finally:
            self.send_account(last=True)

    def run(self, inp, step, out):
        """One input, one output: ``step(message)`` for every fresh message, oldest first; what it
        returns is published as descending from it, ``None`` publishes nothing (and says so to a
        lockstep plant)."""

        def on(_):
            for m in inp.drain():
                r = step(m)
                if r is None or not out.send(r, m.header):
                    self.skip(m.header)

        self.serve([inp], on)
