"""An independent client of cabwipe's gateway: the official zenoh Python package (PyPI:
eclipse-zenoh) and Foxglove's ROS 2 decoder (mcap-ros2-support), none of cabwipe's code.

  zenoh_client.py listen CONNECT KEYEXPR SECONDS OUT.json
      joins the cell as a zenoh peer connected to CONNECT (tcp/127.0.0.1:7447), subscribes to
      KEYEXPR (cabwipe/<graph>/**) for SECONDS and writes every sample as {key, payload hex}.
  zenoh_client.py compare CAPTURED.json RECORDING.mcap PREFIX
      decodes each captured payload with the schema the recording gives the topic of its key
      (PREFIX/wrench/raw -> /wrench/raw) and compares it with the recording's message of the
      same header (seq, generation): prints JSON per topic {captured, matched, restamped,
      different, missing, undecodable} — restamped: equal but for header.origin_wall_ns, which
      the recording host's gateway moved into its own clock (a service it imported).
"""
import json
import sys
import time

import zenoh
from decode_mcap import plain
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def listen(connect, keyexpr, seconds, out):
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps([connect]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    got = []
    with zenoh.open(conf) as session:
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
    decoders, recorded = {}, {}
    with open(recording, "rb") as f:
        reader = make_reader(f, decoder_factories=[factory])
        for schema, channel, _m, decoded in reader.iter_decoded_messages():
            if channel.topic not in decoders:
                decoders[channel.topic] = factory.decoder_for(channel.message_encoding, schema)
            d = plain(decoded)
            h = d.get("header", {})
            recorded.setdefault(channel.topic, {})[(h.get("seq"), h.get("generation"))] = d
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
        r = recorded.get(topic, {}).get((h["seq"], h["generation"]))
        if r is None:
            o["missing"] += 1
        elif r == d:
            o["matched"] += 1
        elif unstamped(r) == unstamped(d):
            o["restamped"] += 1
        else:
            o["different"] += 1
            o.setdefault("first_difference", {"zenoh": d, "recording": r})
    print(json.dumps(out))


if __name__ == "__main__":
    if sys.argv[1] == "listen":
        listen(*sys.argv[2:6])
    else:
        compare(*sys.argv[2:5])
