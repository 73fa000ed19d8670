"""A long log made of a short one: its events repeated back to back, each repetition's times and sample
counters moved on past the one before, so the result reads as one run of REPEAT times the length (for the
time and memory of the log tools on hour-long logs, without running the daemons for an hour).

Every hdrac message but HDRAC_CONFIG starts with int64 utime; the state, status, command, timing and plant
status messages follow it with their int64 sample counter (seq or state_seq). Both are shifted in the
payload's bytes; the configs are written once, with the first repetition.

    python3 longlog.py SOURCE.lcmlog OUT.lcmlog REPEAT
"""
import struct
import sys

import lcm

COUNTED = ("HDRAC_STATE", "HDRAC_STATUS", "HDRAC_COMMAND", "HDRAC_TIMING", "HDRAC_PLANT_STATUS")


def _span(path):
    """(utime span, seq span, logger time span) of the source: one past its last, so a repetition follows
    on."""
    lo_t = hi_t = lo_s = hi_s = None
    first_ts = last_ts = None
    log = lcm.EventLog(path, "r")
    for ev in log:
        first_ts = ev.timestamp if first_ts is None else first_ts
        last_ts = ev.timestamp
        if ev.channel.endswith("HDRAC_STATE") and len(ev.data) >= 24:
            t, s = struct.unpack_from(">qq", ev.data, 8)
            lo_t, hi_t = (t, t) if lo_t is None else (min(lo_t, t), max(hi_t, t))
            lo_s, hi_s = (s, s) if lo_s is None else (min(lo_s, s), max(hi_s, s))
    log.close()
    if lo_t is None:
        raise SystemExit(f"{path}: no HDRAC_STATE to repeat")
    period = max(1, (hi_t - lo_t) // max(1, hi_s - lo_s))
    return hi_t - lo_t + period, hi_s - lo_s + 1, max(last_ts - first_ts, hi_t - lo_t) + period


def write(source, out, repeat):
    dt, dseq, dts = _span(source)
    dst = lcm.EventLog(out, "w", overwrite=True)
    for r in range(repeat):
        src = lcm.EventLog(source, "r")
        for ev in src:
            name = next((c for c in COUNTED if ev.channel.endswith(c)), None)
            if ev.channel.endswith("HDRAC_CONFIG"):
                if r:
                    continue
                data = ev.data
            elif len(ev.data) >= 16 and (name or ev.channel.endswith("HDRAC_TARGET")
                                         or ev.channel.endswith("HDRAC_TRAJECTORY")):
                buf = bytearray(ev.data)
                t, = struct.unpack_from(">q", buf, 8)
                struct.pack_into(">q", buf, 8, t + r * dt)
                if name and len(buf) >= 24:
                    s, = struct.unpack_from(">q", buf, 16)
                    struct.pack_into(">q", buf, 16, s + r * dseq)
                data = bytes(buf)
            else:
                data = ev.data
            dst.write_event(ev.timestamp + r * dts, ev.channel, data)
        src.close()
    dst.close()
    return out


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__.strip().splitlines()[-1].strip())
    print(write(sys.argv[1], sys.argv[2], int(sys.argv[3])))
