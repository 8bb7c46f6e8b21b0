"""A minimal Net F/T RDT client, written from the layouts in ATI's Net F/T manual (RDT request:
uint16 header 0x1234, uint16 command, uint32 sample count; RDT record: uint32 rdt_sequence,
uint32 ft_sequence, uint32 status, then six int32 counts; all big-endian) and the calibration
page /netftcalapi.xml (calcpf, calcpt). Independent of cabwipe's Rust client: it checks that the
emulator speaks the protocol a third-party client expects; then the open-source `NetFT` package
(PyPI) reads one measurement and then N records with its streaming API, unchanged.

usage: netft_client.py HOST RDT_PORT HTTP_PORT N  -> JSON on stdout
"""
import json
import socket
import struct
import sys
import urllib.request
import xml.etree.ElementTree as ET


class _Recording:
    """A socket whose received datagrams are also appended to `raw` (everything else passes)."""

    def __init__(self, sock, raw):
        self._sock, self._raw = sock, raw

    def recv(self, size):
        data = self._sock.recv(size)
        self._raw.append(data)
        return data

    def __getattr__(self, name):
        return getattr(self._sock, name)


def main():
    host, rdt_port, http_port, n = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
    page = urllib.request.urlopen(f"http://{host}:{http_port}/netftcalapi.xml", timeout=5).read()
    root = ET.fromstring(page)
    cpf = float(root.find("calcpf").text)
    cpt = float(root.find("calcpt").text)

    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.settimeout(2.0)
    s.sendto(struct.pack(">HHI", 0x1234, 2, n), (host, rdt_port))  # start, n samples
    sums = [0.0] * 6
    seqs = []
    for _ in range(n):
        data, _ = s.recvfrom(1024)
        rdt_seq, ft_seq, status, *counts = struct.unpack(">IIIiiiiii", data)
        if status != 0:
            raise SystemExit(f"status 0x{status:08x}")
        seqs.append(rdt_seq)
        for i in range(6):
            sums[i] += counts[i] / (cpf if i < 3 else cpt)
    s.sendto(struct.pack(">HHI", 0x1234, 0, 0), (host, rdt_port))  # stop

    # The open-source `NetFT` client from PyPI, unchanged: one measurement (raw counts). Its
    # port is fixed at 49152; the socket is pointed at the test's port instead.
    from NetFT import Sensor

    lib = Sensor(host)
    lib.sock.connect((host, rdt_port))
    lib.sock.settimeout(2.0)
    lib_counts = lib.getMeasurement()
    # Its streaming API (start with count 0, receive record by record, stop), for `n` records.
    # The records it decodes are kept as they came (a wrapper around its socket's recv) for
    # their RDT sequence numbers, which the package itself drops.
    raw = []
    lib.sock = _Recording(lib.sock, raw)
    lib.startStreaming(handler=False)
    streamed = [list(lib.receive()) for _ in range(n)]
    lib.stopStreaming()
    stream_seqs = [struct.unpack(">I", r[:4])[0] for r in raw]
    print(json.dumps({
        "netft_library_counts": list(lib_counts),
        "netft_library_stream": {
            "records": len(streamed),
            "all_equal_to_the_first": all(r == streamed[0] for r in streamed),
            "first": streamed[0],
            "sequences_increase": all(b == a + 1 for a, b in zip(stream_seqs, stream_seqs[1:])),
        },
        "records": len(seqs),
        "counts_per_force": cpf,
        "counts_per_torque": cpt,
        "mean": [x / n for x in sums],
        "sequences_increase": all(b == a + 1 for a, b in zip(seqs, seqs[1:])),
    }))


if __name__ == "__main__":
    main()
