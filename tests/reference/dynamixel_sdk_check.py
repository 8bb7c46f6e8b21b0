"""ROBOTIS' own DynamixelSDK (PyPI `dynamixel-sdk`, used unchanged) against an emulated bus.

Usage: dynamixel_sdk_check.py PORT PROTOCOL ID... ; prints one JSON object.

Pings every id (model number), reads and writes the control table with the SDK's own packet
handlers, and drives every servo with its GroupSyncWrite (Protocol 1.0: goal positions and
speeds, read back servo by servo; 2.0: goal velocities, read back with its GroupSyncRead). The test that runs it
checks the numbers against the e-Manual (model numbers, units) and what the servos did.
"""

import json
import sys
import time

from dynamixel_sdk import (COMM_SUCCESS, GroupSyncRead, GroupSyncWrite, PacketHandler,
                           PortHandler)


def main():
    port_name, protocol, ids = sys.argv[1], float(sys.argv[2]), [int(x) for x in sys.argv[3:]]
    port = PortHandler(port_name)
    if not port.openPort() or not port.setBaudRate(1000000):
        raise SystemExit(f"cannot open {port_name}")
    ph = PacketHandler(protocol)
    out = {"ping": {}, "missing": None}

    def ok(result, error, what):
        if result != COMM_SUCCESS:
            raise SystemExit(f"{what}: {ph.getTxRxResult(result)}")
        if error != 0:
            raise SystemExit(f"{what}: {ph.getRxPacketError(error)}")

    for i in ids:
        model, result, error = ph.ping(port, i)
        ok(result, error, f"ping {i}")
        out["ping"][str(i)] = model
    # An id nobody has: the SDK's own timeout.
    _, result, _ = ph.ping(port, 200)
    out["missing"] = ph.getTxRxResult(result)

    first = ids[0]
    if protocol == 1.0:
        # AX-12: Torque Enable (24), Goal Position (30) + Moving Speed (32), Present Position (36).
        out["present_before"], result, error = ph.read2ByteTxRx(port, first, 36)
        ok(result, error, "read Present Position")
        ok(*ph.write1ByteTxRx(port, first, 24, 1), "torque on")
        ok(*ph.write2ByteTxRx(port, first, 32, 200), "Moving Speed")
        ok(*ph.write2ByteTxRx(port, first, 30, 600), "Goal Position")
        time.sleep(1.0)
        out["present_after"], result, error = ph.read2ByteTxRx(port, first, 36)
        ok(result, error, "read Present Position")
        out["moving_speed"], result, error = ph.read2ByteTxRx(port, first, 32)
        ok(result, error, "read Moving Speed")
        # The bridge's path: one GroupSyncWrite of Goal Position (30) and Moving Speed (32) to
        # every servo, each its own goal; then each servo's Present Position read back.
        for i in ids:
            ok(*ph.write1ByteTxRx(port, i, 24, 1), f"torque on {i}")
        sw = GroupSyncWrite(port, ph, 30, 4)
        for i in ids:
            sw.addParam(i, list((512 + 10 * i).to_bytes(2, "little")) + list((300).to_bytes(2, "little")))
        if sw.txPacket() != COMM_SUCCESS:
            raise SystemExit("GroupSyncWrite")
        time.sleep(1.0)
        out["synced_present"] = {}
        for i in ids:
            out["synced_present"][str(i)], result, error = ph.read2ByteTxRx(port, i, 36)
            ok(result, error, f"read Present Position {i}")
            ok(*ph.write1ByteTxRx(port, i, 24, 0), f"torque off {i}")
    else:
        # X-series: Operating Mode (11) = 1, Torque Enable (64), Goal Velocity (104) by
        # GroupSyncWrite, Present Velocity (128) by GroupSyncRead.
        for i in ids:
            ok(*ph.write1ByteTxRx(port, i, 11, 1), f"Operating Mode {i}")
            ok(*ph.write1ByteTxRx(port, i, 64, 1), f"torque on {i}")
        _, error = ph.write1ByteTxRx(port, first, 11, 3)
        out["eeprom_with_torque_on"] = ph.getRxPacketError(error)
        sw = GroupSyncWrite(port, ph, 104, 4)
        for i in ids:
            sw.addParam(i, list((20 * i).to_bytes(4, "little", signed=True)))
        if sw.txPacket() != COMM_SUCCESS:
            raise SystemExit("GroupSyncWrite")
        time.sleep(0.5)
        sr = GroupSyncRead(port, ph, 128, 8)
        for i in ids:
            sr.addParam(i)
        result = sr.txRxPacket()
        if result != COMM_SUCCESS:
            raise SystemExit(f"GroupSyncRead: {ph.getTxRxResult(result)}")
        out["present_velocity"] = {}
        out["present_position"] = {}
        for i in ids:
            v = sr.getData(i, 128, 4)
            p = sr.getData(i, 132, 4)
            out["present_velocity"][str(i)] = v - (1 << 32) if v >= (1 << 31) else v
            out["present_position"][str(i)] = p - (1 << 32) if p >= (1 << 31) else p
        for i in ids:
            ok(*ph.write4ByteTxRx(port, i, 104, 0), f"stop {i}")
            ok(*ph.write1ByteTxRx(port, i, 64, 0), f"torque off {i}")
    port.closePort()
    print(json.dumps(out))


if __name__ == "__main__":
    main()
