"""Decodes a cabwipe recording with Foxglove's own Python MCAP reader and ROS 2 decoder
(PyPI: mcap, mcap-ros2-support), independently of cabwipe's code: every message of every
channel must decode from the schema text in the file, and encode back to the same bytes with the
package's own encoder. Prints JSON: per topic, the schema, the message count, how many messages
re-encoded to identical bytes, and the first and last message as plain values; and, from the last /tf message
alone, the origin of the contact frame S in the chain's base frame, composed here from the
transforms (with the contact state of the same sample, to compare)."""
import json
import sys

from mcap.reader import make_reader
from mcap_ros2._dynamic import serialize_dynamic
from mcap_ros2.decoder import DecoderFactory


def plain(x):
    if isinstance(x, (int, float, str, bool)) or x is None:
        return x
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if isinstance(x, (bytes, bytearray)):
        return list(x)
    if hasattr(x, "__slots__"):
        return {k: plain(getattr(x, k)) for k in x.__slots__}
    if hasattr(x, "__dict__"):
        return {k: plain(v) for k, v in vars(x).items() if not k.startswith("_")}
    return str(x)


def quat_mul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def rotate(q, v):
    x, y, z, w = q
    p = quat_mul(quat_mul(q, (v[0], v[1], v[2], 0.0)), (-x, -y, -z, w))
    return p[:3]


def origin_in(tf, frame, base):
    """Origin of `frame` in `base`, composing parent <- child transforms."""
    parent = {t.child_frame_id: t for t in tf.transforms}
    p = (0.0, 0.0, 0.0)
    while frame != base:
        t = parent[frame]
        r = t.transform.rotation
        tr = t.transform.translation
        q = rotate((r.x, r.y, r.z, r.w), p)
        p = (q[0] + tr.x, q[1] + tr.y, q[2] + tr.z)
        frame = t.header.frame_id
    return p


def main(path):
    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        out["_profile"] = reader.get_header().profile
        out["_attachments"] = sorted(a.name for a in reader.iter_attachments())
        encoders = {}
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            t = out.setdefault(channel.topic, {"schema": schema.name, "encoding": channel.message_encoding, "count": 0,
                                               "reencoded_identical": 0})
            # The decoded values encoded again by the same package's own CDR encoder, from the schema
            # text alone: the bytes cabwipe wrote must be those.
            if channel.topic not in encoders:
                encoders[channel.topic] = serialize_dynamic(schema.name, schema.data.decode())[schema.name]
            t["reencoded_identical"] += int(bytes(encoders[channel.topic](decoded)) == bytes(message.data))
            if t["count"] == 0:
                t["first"] = plain(decoded)
                t["first_publish_time"] = message.publish_time
            t["last"] = plain(decoded)
            t["count"] += 1
        out["_summary_channels"] = len(summary.channels) if summary else 0
    base = None
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for m in reader.iter_metadata():
            if m.name == "cabwipe":
                base = m.metadata["base"]
    last_tf = None
    contacts = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages(topics=["/tf", "/contact/state"], log_time_order=False):
            if channel.topic == "/tf":
                last_tf = (decoded, message.publish_time)
            else:
                contacts[decoded.header.source_stamp_ns] = list(decoded.position_g)
    if last_tf is not None:
        tf, stamp = last_tf
        out["_tf_check"] = {"s_origin_from_tf": origin_in(tf, "S", base), "contact_position_g": contacts.get(stamp)}
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main(sys.argv[1])
