"""The Python side of the SDK's layout test (tests/user_nodes_cli.rs): for every message type the
node has an input `<type>` and an output `<type>`; each message received is sent back as it is
(bytes untouched) and its fields, as the ctypes layout reads them, printed as one JSON line
(`{"type": ..., "fields": {name: value or [values]}}`). Exits after one message of each type."""

import ctypes
import json
import sys

import cabwipe_node as cw


def value(v):
    return [value(x) for x in v] if isinstance(v, ctypes.Array) else v


node = cw.Node.from_env()
ports = [(t, node.input(t, cw.MESSAGES[t]), node.output(t, cw.MESSAGES[t])) for t in cw.MESSAGES]
pending = {t for t, _, _ in ports}


def on(_):
    for t, inp, out in ports:
        for m in inp.drain():
            fields = {"header." + h: getattr(m.header, h) for h, _ in cw.Header._fields_}
            fields.update({n: value(getattr(m, n)) for n, _ in m._fields_ if n != "header"})
            print(json.dumps({"type": t, "size": ctypes.sizeof(m), "fields": fields}), flush=True)
            out.send_as_is(m)
            pending.discard(t)
    if not pending:
        sys.exit(0)


node.serve([i for _, i, _ in ports], on)
