"""A Foxglove WebSocket client written from the protocol's specification (foxglove/ws-protocol,
subprotocol foxglove.sdk.v1), independent of cabwipe's code and of the server crate's client, on
the `websockets` package; messages are decoded with Foxglove's ROS 2 decoder (mcap-ros2-support)
from the schema the server advertised.

  live_client.py watch URL OUT.json TOPIC[,TOPIC...] [SECONDS]
      connect (retrying until the server is up), subscribe, decode every message until the
      server closes or SECONDS pass; write them (topic, decoded) to OUT.json
  live_client.py compare OUT.json RECORDING.mcap
      the same messages in the recording of the same run (matched by header stamp), decoded by
      the same decoder: prints JSON per topic {live, matched, different, bytes_identical} —
      bytes_identical: the message as sent is what Foxglove's encoder writes for its values
  live_client.py stall URL SECONDS
      connect, subscribe to every channel, then never read (a client that stopped reading)
  live_client.py set URL NAME VALUE_JSON
      getParameters, then setParameters NAME=VALUE; prints JSON {before, after, status}
"""
import json
import struct
import sys
import time

from decode_mcap import plain
from mcap.records import Schema
from mcap_ros2._dynamic import serialize_dynamic
from mcap_ros2.decoder import DecoderFactory
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"


def open_ws(url, deadline=20.0):
    t0 = time.time()
    while True:
        try:
            return connect(url, subprotocols=[SUBPROTOCOL], max_size=None, open_timeout=2)
        except (OSError, Exception) as e:  # not up yet
            if time.time() - t0 > deadline:
                raise SystemExit(f"cannot connect to {url}: {e}")
            time.sleep(0.05)


def channels(ws, timeout=10.0):
    """Reads text messages until the advertisement; returns {topic: channel}."""
    t0 = time.time()
    out = {}
    while time.time() - t0 < timeout:
        m = ws.recv(timeout=timeout)
        if isinstance(m, str):
            j = json.loads(m)
            if j.get("op") == "advertise":
                for c in j["channels"]:
                    out[c["topic"]] = c
                return out
    raise SystemExit("no advertise message")


def stamp_of(topic, d):
    """The sample time a message descends from: a std_msgs header's stamp, or a cabwipe_msgs
    lineage header's (seq, source stamp) — a sample's messages on one channel are told apart by
    their own seq."""
    if topic == "/tf":
        s = d["transforms"][0]["header"]["stamp"]
    else:
        s = d["header"]
        if "source_stamp_ns" in s:
            return [s["generation"], s["seq"], s["source_stamp_ns"]]
        s = s["stamp"]
    return s["sec"] * 1_000_000_000 + s["nanosec"]


def watch(url, out, topics, seconds):
    ws = open_ws(url)
    if ws.subprotocol != SUBPROTOCOL:
        raise SystemExit(f"server chose subprotocol {ws.subprotocol!r}")
    chans = channels(ws)
    factory = DecoderFactory()
    subs, decoders = [], {}
    for i, t in enumerate(topics):
        c = chans[t]
        schema = Schema(id=c["id"], name=c["schemaName"], encoding=c["schemaEncoding"], data=c["schema"].encode())
        # The decoder, and Foxglove's own encoder for the same schema: each message's decoded values
        # encoded again must be the bytes the server sent (not only decode to the same values).
        encoder = serialize_dynamic(c["schemaName"], c["schema"])[c["schemaName"]]
        decoders[i] = (t, factory.decoder_for(c["encoding"], schema), encoder)
        subs.append({"id": i, "channelId": c["id"]})
    ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
    got = []
    t0 = time.time()
    try:
        while time.time() - t0 < seconds:
            m = ws.recv(timeout=max(0.1, seconds - (time.time() - t0)))
            if isinstance(m, bytes) and m[0] == 0x01:
                sub, _log_time = struct.unpack_from("<IQ", m, 1)
                topic, dec, enc = decoders[sub]
                decoded = dec(m[13:])
                d = plain(decoded)
                same = bytes(enc(decoded)) == bytes(m[13:])
                got.append({"topic": topic, "stamp": stamp_of(topic, d), "msg": d, "bytes_identical": same})
    except (ConnectionClosed, TimeoutError):  # the server closed (the launch ended), or time is up
        pass
    json.dump({"advertised": sorted(chans), "messages": got}, open(out, "w"))


def compare(live, recording):
    from mcap.reader import make_reader

    live = json.load(open(live))
    want = {m["topic"] for m in live["messages"]}
    rec = {}
    with open(recording, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _s, channel, _m, decoded in reader.iter_decoded_messages(topics=sorted(want)):
            d = plain(decoded)
            rec[(channel.topic, json.dumps(stamp_of(channel.topic, d)))] = d
    out = {t: {"live": 0, "matched": 0, "different": 0, "missing": 0} for t in want}
    for m in live["messages"]:
        o = out[m["topic"]]
        o["live"] += 1
        o["bytes_identical"] = o.get("bytes_identical", 0) + int(m.get("bytes_identical", False))
        r = rec.get((m["topic"], json.dumps(m["stamp"])))
        if r is None:
            o["missing"] += 1
        elif r == m["msg"]:
            o["matched"] += 1
        else:
            o["different"] += 1
            o.setdefault("first_difference", {"live": m["msg"], "recorded": r})
    out["_advertised"] = live["advertised"]
    print(json.dumps(out))


def stall(url, seconds):
    ws = open_ws(url)
    chans = channels(ws)
    ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": i, "channelId": c["id"]} for i, c in enumerate(chans.values())]}))
    print("subscribed", flush=True)
    time.sleep(seconds)


def set_param(url, name, value):
    ws = open_ws(url)
    channels(ws)

    def answer(rid, timeout=30.0):
        status = []
        t0 = time.time()
        while time.time() - t0 < timeout:
            m = ws.recv(timeout=timeout)
            if isinstance(m, str):
                j = json.loads(m)
                if j.get("op") == "status":
                    status.append(j)
                if j.get("op") == "parameterValues" and j.get("id") == rid:
                    return {p["name"]: p.get("value") for p in j["parameters"]}, status
        raise SystemExit(f"no answer to {rid}")

    ws.send(json.dumps({"op": "getParameters", "parameterNames": [], "id": "get"}))
    before, _ = answer("get")
    ws.send(json.dumps({"op": "setParameters", "parameters": [{"name": name, "value": value}], "id": "set"}))
    after, status = answer("set")
    # The swap's answer is a status message sent just before the values; take any late one too.
    try:
        while True:
            m = ws.recv(timeout=0.5)
            if isinstance(m, str) and json.loads(m).get("op") == "status":
                status.append(json.loads(m))
    except Exception:
        pass
    print(json.dumps({"before": before, "after": after, "status": status}))


if __name__ == "__main__":
    cmd = sys.argv[1]
    if cmd == "watch":
        watch(sys.argv[2], sys.argv[3], sys.argv[4].split(","), float(sys.argv[5]) if len(sys.argv) > 5 else 120.0)
    elif cmd == "compare":
        compare(sys.argv[2], sys.argv[3])
    elif cmd == "stall":
        stall(sys.argv[2], float(sys.argv[3]))
    elif cmd == "set":
        set_param(sys.argv[2], sys.argv[3], json.loads(sys.argv[4]))
    else:
        raise SystemExit(__doc__)
