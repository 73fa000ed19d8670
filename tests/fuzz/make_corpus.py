#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz harnesses (tests/fuzz/corpus/<harness>/) from real files and traffic.

  make_corpus.py files [--log LOG...]   scenario/ (scenarios/*.yaml, some with --set lines), urdf/
                                        (robot/*.urdf), decode/ and replay/ (slices of tests/data/*.lcmlog
                                        and of each --log)
  make_corpus.py capture                inside tests/netns-run: a short lockstep run of example2 and of
                                        panda-unreachable, every datagram on the bus captured into udpm/
                                        (with one message of LCM's fragmented kind, published through LCM),
                                        and their logs sliced into decode/ and replay/ as above

The record format of the udpm and decode harnesses is tests/fuzz/fuzz_input.hpp's: [tag][length: 2 bytes
big-endian][bytes]. Run from the repository root with the project's venv (.venv/bin/python).
"""
import argparse
import glob
import os
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CORPUS = os.path.join(ROOT, "tests", "fuzz", "corpus")
SYNC = 0xEDA1DA01
KIND = {"HDRAC_STATE": 0, "HDRAC_COMMAND": 1, "HDRAC_TARGET": 2, "HDRAC_CONFIG": 3, "HDRAC_STATUS": 4,
        "HDRAC_PLANT_STATUS": 5, "HDRAC_TIMING": 6}


def record(tag, data):
    return struct.pack(">BH", tag, len(data)) + data


def write(harness, name, data):
    d = os.path.join(CORPUS, harness)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def read_log(path):
    """The events of an LCM event log: (raw bytes of the event, channel, data)."""
    buf = open(path, "rb").read()
    pos, out = 0, []
    while pos + 28 <= len(buf):
        sync, _num, _t, cl, dl = struct.unpack_from(">IqqiI", buf, pos)
        if sync != SYNC:
            raise SystemExit(f"{path}: no event at byte {pos}")
        end = pos + 28 + cl + dl
        out.append((buf[pos:end], buf[pos + 28:pos + 28 + cl].decode(), buf[pos + 28 + cl:end]))
        pos = end
    return out


def log_slices(path):
    """Replay seeds: the log's first 40 events, and 40 from its middle behind its first controller config."""
    ev = read_log(path)
    base = os.path.splitext(os.path.basename(path))[0]
    write("replay", f"{base}-head.lcmlog", b"".join(e[0] for e in ev[:40]))
    config = next(e for e in ev if e[1] == "HDRAC_CONFIG" and b"controller" in e[2][:40])
    mid = len(ev) // 2
    write("replay", f"{base}-mid.lcmlog", config[0] + b"".join(e[0] for e in ev[mid:mid + 40]))
    # decode seeds: the same events as records, states 3 ms apart and taken as a tick takes them
    settings = 1 if b'"num_joints": 7' in config[2] or b"panda" in config[2] else 0
    for label, part in (("head", ev[:30]), ("mid", ev[mid:mid + 30])):
        recs = []
        for _raw, ch, data in part:
            kind = KIND.get(ch)
            if kind is not None:
                recs.append(record((3 << 3 | kind) if kind == 0 else kind, data))
        # the middle part in real-time mode with the effort limits enforced (clipping)
        write("decode", f"{base}-{label}.bin", bytes([settings | (6 if label == "mid" else 0)]) + b"".join(recs))


def files(logs):
    for y in sorted(glob.glob(os.path.join(ROOT, "scenarios", "*.yaml"))):
        text = open(y, "rb").read()
        base = os.path.splitext(os.path.basename(y))[0]
        write("scenario", f"{base}.yaml", text)
    write("scenario", "example2-sets.yaml", open(os.path.join(ROOT, "scenarios", "example2.yaml"), "rb").read() +
          b"\0controller.kd=20\ncontroller.scheme=darac\nplant.mismatch.friction=[0.1, 0, 0, 0, 0, 0]\n"
          b"initial.joints=[0, -0.5, 0.3, 0, 0.2, 0]\n")
    write("scenario", "ur5-sets.yaml", open(os.path.join(ROOT, "scenarios", "ur5-unreachable.yaml"), "rb").read() +
          b"\0robot.tool_link=tool\ncontroller.limits=scale\ncontroller.damping_params.rho2.rho_max=0.5\n")
    for u in sorted(glob.glob(os.path.join(ROOT, "robot", "*.urdf"))):
        base = os.path.splitext(os.path.basename(u))[0]
        xml = open(u, "rb").read()
        write("urdf", f"{base}.urdf", xml)
    write("urdf", "panda-hand.urdf", b"tool_link=panda_hand\n" + open(os.path.join(ROOT, "robot", "panda.urdf"), "rb").read())
    for log in sorted(glob.glob(os.path.join(ROOT, "tests", "data", "*.lcmlog"))) + list(logs):
        log_slices(log)
    # a target of each kind the controller accepts, from the generated Python bindings
    sys.path.insert(0, os.path.join(ROOT, "build", "lcmtypes"))
    from hdrac import cartesian_target_t
    t = cartesian_target_t()
    t.utime, t.position, t.orientation, t.use_orientation = 5, [0.1, 0.25, 0.8], [1, 0, 0, 0], True
    t2 = cartesian_target_t()
    t2.utime, t2.position, t2.orientation = 7, [0.3, -0.2, 0.5], [0.7071067811865476, 0, 0.7071067811865476, 0]
    write("decode", "targets.bin", bytes([2]) + record(2, t.encode()) + record(2 | 8, t2.encode()))


def capture():
    if os.environ.get("HDRAC_IN_NETNS") != "1":
        raise SystemExit("capture runs inside tests/netns-run (its own network namespace)")
    port = 17999
    url = f"udpm://239.255.76.67:{port}?ttl=0"
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    s.bind(("", port))
    s.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, socket.inet_aton("239.255.76.67") + socket.inet_aton("0.0.0.0"))
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
    s.settimeout(0.5)
    got, stop = [], threading.Event()

    def reader():
        while not stop.is_set():
            try:
                got.append(s.recvfrom(70000))
            except socket.timeout:
                pass
    th = threading.Thread(target=reader)
    th.start()
    tmp = tempfile.mkdtemp()
    logs = []
    runs = (("example2", "scenarios/example2.yaml"), ("panda", "scenarios/panda-unreachable.yaml"))
    marks = []
    for name, scen in runs:
        log = os.path.join(tmp, f"{name}-lockstep.lcmlog")
        subprocess.run([os.path.join(ROOT, "tools", "hdrac"), "launch", scen, "--duration", "0.03", "--lcm-url", url,
                        "--log", log, "-q"], cwd=ROOT, check=True)
        logs.append(log)
        time.sleep(0.3)
        marks.append(len(got))
    # one message larger than a datagram, fragmented by LCM itself (LC03)
    import lcm
    sys.path.insert(0, os.path.join(ROOT, "build", "lcmtypes"))
    from hdrac import config_t
    c = config_t()
    c.utime, c.source, c.text = 1, "controller", "{\"name\": \"" + "x" * 70000 + "\"}"
    lc = lcm.LCM(url)
    lc.publish("HDRAC_CONFIG", c.encode())
    time.sleep(0.5)
    stop.set()
    th.join()
    senders = {}

    def tag(addr):
        k = senders.setdefault(addr, len(senders)) % 16
        return (k >> 2) << 4 | (k & 3)
    start = 0
    for (name, _), end in zip(runs, marks):
        dgs = got[start:end]
        for i in (0, len(dgs) // 2):
            part = dgs[i:i + 14]
            write("udpm", f"{name}-lockstep-{i:04d}.bin", bytes([0]) + b"".join(record(tag(a), d) for d, a in part))
        start = end
    frags = [(d, a) for d, a in got[start:] if d[:4] == b"LC03"]
    if len(frags) < 2:
        raise SystemExit(f"expected LCM to fragment the large message, got {len(frags)} LC03 datagrams")
    write("udpm", "fragmented-config.bin", bytes([3]) + b"".join(record(tag(a), d) for d, a in frags))
    # the same fragments in reverse order, interleaved with a lockstep state from another sender
    state = next(d for d, _ in got if d[:4] == b"LC02" and b"HDRAC_STATE\0" in d[:24])
    mixed = [record(tag(frags[-1][1]), frags[-1][0]), record(0x31, state)] + [record(tag(a), d) for d, a in frags[:-1][::-1]]
    write("udpm", "fragmented-reversed.bin", bytes([3]) + b"".join(mixed))
    files(logs)
    print(f"captured {len(got)} datagrams from {len(senders)} senders ({len(frags)} fragments)")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("what", choices=["files", "capture"])
    p.add_argument("--log", action="append", default=[])
    a = p.parse_args()
    files(a.log) if a.what == "files" else capture()


if __name__ == "__main__":
    main()
