"""An independent client of cabwipe's gateway: the official zenoh Python package (PyPI:
eclipse-zenoh) and Foxglove's ROS 2 decoder (mcap-ros2-support), none of cabwipe's code.

  zenoh_client.py listen CONNECT KEYEXPR SECONDS OUT.json
      joins the cell as a zenoh peer connected to CONNECT (tcp/127.0.0.1:7447), subscribes to
      KEYEXPR (cabwipe/<graph>/**) for SECONDS and writes every sample as {key, payload hex}.
  zenoh_client.py compare CAPTURED.json RECORDING.mcap PREFIX
      decodes each captured payload with the schema the recording gives the topic of its key
      (PREFIX/wrench/raw -> /wrench/raw) and compares it with the recording's message of the
      same header (seq, generation): prints JSON per topic {captured, matched, bytes_identical,
      restamped, different, missing, undecodable} — bytes_identical: matched, and the payload is
      byte for byte what Foxglove's encoder writes for the recorded values; restamped: equal but for header.origin_wall_ns, which
      the recording host's gateway moved into its own clock (a service it imported).
"""
import hashlib
import json
import struct
import sys
import time

import zenoh
from decode_mcap import plain
from mcap.reader import make_reader
from mcap_ros2._dynamic import serialize_dynamic
from mcap_ros2.decoder import DecoderFactory


def peer_of(connect):
    """A zenoh peer that joins the cell through the endpoint CONNECT only (no multicast)."""
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps([connect]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return conf


def listen(connect, keyexpr, seconds, out):
    got = []
    with zenoh.open(peer_of(connect)) as session:
        sub = session.declare_subscriber(
            keyexpr, lambda s: got.append({"key": str(s.key_expr), "payload": s.payload.to_bytes().hex()}))
        time.sleep(float(seconds))
        sub.undeclare()
    with open(out, "w") as f:
        json.dump(got, f)
    print(json.dumps({"samples": len(got)}))


def unstamped(d):
    return {**d, "header": {k: v for k, v in d["header"].items() if k != "origin_wall_ns"}}


def compare(captured, recording, prefix):
    with open(captured) as f:
        samples = json.load(f)
    factory = DecoderFactory()
    decoders, recorded, encoded = {}, {}, {}
    with open(recording, "rb") as f:
        reader = make_reader(f, decoder_factories=[factory])
        for schema, channel, _m, decoded in reader.iter_decoded_messages():
            if channel.topic not in decoders:
                decoders[channel.topic] = factory.decoder_for(channel.message_encoding, schema)
                encoded[channel.topic] = serialize_dynamic(schema.name, schema.data.decode())[schema.name]
            d = plain(decoded)
            h = d.get("header", {})
            key = (h.get("seq"), h.get("generation"))
            recorded.setdefault(channel.topic, {})[key] = d
            # The recorded values encoded by Foxglove's own CDR encoder: the bytes the wire must carry.
            encoded.setdefault("_bytes", {}).setdefault(channel.topic, {})[key] = bytes(encoded[channel.topic](decoded))
    out = {}
    for s in samples:
        topic = "/" + s["key"][len(prefix) + 1:]
        o = out.setdefault(
            topic, {"captured": 0, "matched": 0, "restamped": 0, "different": 0, "missing": 0, "undecodable": 0})
        o["captured"] += 1
        dec = decoders.get(topic)
        if dec is None:
            o["missing"] += 1
            continue
        try:
            d = plain(dec(bytes.fromhex(s["payload"])))
        except Exception:
            o["undecodable"] += 1
            continue
        h = d["header"]
        key = (h["seq"], h["generation"])
        r = recorded.get(topic, {}).get(key)
        if r is None:
            o["missing"] += 1
            # Missing before the recorder's first or after its last sample of this generation:
            # the recorder was not running yet (or any more); a sample missing in between was lost.
            seqs = [k[0] for k in recorded.get(topic, {}) if k[1] == key[1]]
            if not seqs or key[0] < min(seqs) or key[0] > max(seqs):
                o["missing_outside_recording"] = o.get("missing_outside_recording", 0) + 1
        elif r == d:
            o["matched"] += 1
            # Not only the values: the payload's bytes are those the independent encoder writes.
            same = encoded["_bytes"][topic][key] == bytes.fromhex(s["payload"])
            o["bytes_identical"] = o.get("bytes_identical", 0) + int(same)
        elif unstamped(r) == unstamped(d):
            o["restamped"] += 1
        else:
            o["different"] += 1
            o.setdefault("first_difference", {"zenoh": d, "recording": r})
    print(json.dumps(out))


def _field(name, type_id, nested=""):
    return {"name": name, "type": {"type_id": type_id, "capacity": 0, "string_capacity": 0, "nested_type_name": nested}}


# REP 2011 field type ids: 1 nested, 6 int32, 7 uint32, 11 float64, 17 string; +144 unbounded sequence.
_TIME = ("builtin_interfaces/msg/Time", [_field("sec", 6), _field("nanosec", 7)])
_HEADER = ("std_msgs/msg/Header", [_field("stamp", 1, "builtin_interfaces/msg/Time"), _field("frame_id", 17)])
_VEC = ("geometry_msgs/msg/Vector3", [_field("x", 11), _field("y", 11), _field("z", 11)])
_QUAT = ("geometry_msgs/msg/Quaternion", [_field(c, 11) for c in "xyzw"])
TYPES = {
    "std_msgs/msg/String": ([_field("data", 17)], []),
    "sensor_msgs/msg/JointState": ([_field("header", 1, "std_msgs/msg/Header"), _field("name", 161)]
                                   + [_field(n, 155) for n in ("position", "velocity", "effort")], [_TIME, _HEADER]),
    "geometry_msgs/msg/WrenchStamped": (
        [_field("header", 1, "std_msgs/msg/Header"), _field("wrench", 1, "geometry_msgs/msg/Wrench")],
        [_TIME, _HEADER, _VEC, ("geometry_msgs/msg/Wrench", [_field("force", 1, _VEC[0]), _field("torque", 1, _VEC[0])])]),
    "tf2_msgs/msg/TFMessage": (
        [_field("transforms", 145, "geometry_msgs/msg/TransformStamped")],
        [_TIME, _HEADER, _VEC, _QUAT,
         ("geometry_msgs/msg/Transform", [_field("translation", 1, _VEC[0]), _field("rotation", 1, _QUAT[0])]),
         ("geometry_msgs/msg/TransformStamped", [_field("header", 1, _HEADER[0]), _field("child_frame_id", 17),
                                                 _field("transform", 1, "geometry_msgs/msg/Transform")])]),
}


def rihs01(name):
    fields, refs = TYPES[name]
    d = {"type_description": {"type_name": name, "fields": fields},
         "referenced_type_descriptions": [{"type_name": n, "fields": f} for n, f in sorted(refs)]}
    return "RIHS01_" + hashlib.sha256(json.dumps(d, separators=(", ", ": ")).encode()).hexdigest()


def dds(name):
    pkg, kind, ty = name.split("/")
    return f"{pkg}::{kind}::dds_::{ty}_"


def ros2(connect, seconds, out):
    got = []
    with zenoh.open(peer_of(connect)) as session:
        sub = session.declare_subscriber("0/**", lambda s: got.append(
            (str(s.key_expr), s.payload.to_bytes().hex(),
             s.attachment.to_bytes().hex() if s.attachment is not None else None)))
        time.sleep(float(seconds))
        sub.undeclare()
        tokens = [str(r.ok.key_expr) for r in session.liveliness().get("@ros2_lv/0/**", timeout=2.0) if r.ok]
    with open(out, "w") as f:
        json.dump({"samples": got, "tokens": tokens}, f)
    print(json.dumps({"samples": len(got), "tokens": len(tokens)}))


def ros2check(captured, recording):
    # The published hashes: std_msgs/String's in rmw_zenoh's README, and those ROS 2 Jazzy installs for
    # the three views (share/<pkg>/msg/<Name>.json, as `ros2 topic info -v` prints them): this
    # computation is REP 2011's, and the keys below must carry exactly these.
    published = {
        "std_msgs/msg/String": "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18",
        "sensor_msgs/msg/JointState": "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
        "geometry_msgs/msg/WrenchStamped": "RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77",
        "tf2_msgs/msg/TFMessage": "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
    }
    for name, h in published.items():
        assert rihs01(name) == h, f"{name}: {rihs01(name)} != published {h}"
    want = {"/joint_states": "sensor_msgs/msg/JointState", "/tf": "tf2_msgs/msg/TFMessage",
            "/viz/wrench_s": "geometry_msgs/msg/WrenchStamped"}
    with open(captured) as f:
        c = json.load(f)
    got = [(k, bytes.fromhex(p), bytes.fromhex(a) if a is not None else None) for k, p, a in c["samples"]]
    tokens = c["tokens"]
    factory = DecoderFactory()
    decoders = {}
    with open(recording, "rb") as f:
        reader = make_reader(f, decoder_factories=[factory])
        summary = reader.get_summary()
        for ch in summary.channels.values():
            if ch.topic in want:
                decoders[ch.topic] = factory.decoder_for(ch.message_encoding, summary.schemas[ch.schema_id])
    out = {"tokens": len(tokens), "node_tokens": sum(1 for t in tokens if "/NN/" in t)}
    for topic, ty in want.items():
        key = f"0/{topic.strip('/')}/{dds(ty)}/{rihs01(ty)}"
        samples = [g for g in got if g[0] == key]
        o = {"key": key, "samples": len(samples), "decoded": 0, "attachment_ok": 0, "consecutive": 0,
             "token": any(f"/MP/%/%/" in t and t.split("/MP/")[1].split("/")[3] == topic.replace("/", "%")
                          and dds(ty) in t and rihs01(ty) in t for t in tokens)}
        last = None
        for _k, payload, att in samples:
            try:
                decoders[topic](payload)
                o["decoded"] += 1
            except Exception:
                pass
            if att is not None and len(att) == 33 and att[16] == 16:
                o["attachment_ok"] += 1
                seq = struct.unpack("<q", att[:8])[0]
                o["consecutive"] += int(last is not None and seq == last + 1)
                last = seq
        out[topic] = o
    out["other_keys"] = sorted({g[0] for g in got} - {o["key"] for o in out.values() if isinstance(o, dict)})[:5]
    print(json.dumps(out))


if __name__ == "__main__":
    if sys.argv[1] == "listen":
        listen(*sys.argv[2:6])
    elif sys.argv[1] == "ros2":
        ros2(*sys.argv[2:5])
    elif sys.argv[1] == "ros2check":
        ros2check(*sys.argv[2:4])
    else:
        compare(*sys.argv[2:5])
