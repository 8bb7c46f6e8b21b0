"""Decodes a cabwipe recording with Foxglove's own Python MCAP reader and ROS 2 decoder
(PyPI: mcap, mcap-ros2-support), independently of cabwipe's code: every message of every
channel must decode from the schema text in the file. Prints JSON: per topic, the schema, the
message count and the first and last message as plain values."""
import json
import sys

from mcap.reader import make_reader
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


def main(path):
    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        out["_profile"] = reader.get_header().profile
        out["_attachments"] = sorted(a.name for a in reader.iter_attachments())
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            t = out.setdefault(channel.topic, {"schema": schema.name, "encoding": channel.message_encoding, "count": 0})
            if t["count"] == 0:
                t["first"] = plain(decoded)
                t["first_publish_time"] = message.publish_time
            t["last"] = plain(decoded)
            t["count"] += 1
        out["_summary_channels"] = len(summary.channels) if summary else 0
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main(sys.argv[1])
