"""build/bin/hdrac-logger over real LCM (inside netns-run, its own port): the command line, the log
(lcm_eventlog: LCM's EventLog reads it, lcm-logplayer plays it back), the channel prefix, the seq
accounting, and the drops it counts itself - a ring that fills while the disk does not take the data, a
message larger than the ring can hold - every one accounted for."""
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import unittest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(REPO, "tools"))
from hdrac_tools import harness, paths  # noqa: E402
from hdrac_tools import channels as CH  # noqa: E402

hdrac = paths.import_types()
import lcm  # noqa: E402

LOGGER = paths.build_program("hdrac-logger")
PORT = int(os.environ.get("HDRAC_TEST_PORT", "17793"))
URL = f"udpm://239.255.76.67:{PORT}?ttl=0"


def state(seq, flags=0):
    s = hdrac.joint_state_t()
    s.utime, s.seq, s.num_joints = seq * 1000, seq, 6
    s.position, s.velocity, s.torque_applied, s.flags = [0.1] * 6, [0.2] * 6, [0.3] * 6, flags
    return s.encode()


def command(state_seq):
    c = hdrac.joint_torque_t()
    c.utime, c.state_seq, c.num_joints, c.torque, c.flags = state_seq * 1000, state_seq, 6, [1.5] * 6, 0
    return c.encode()


class Logger(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix=f"{self._testMethodName}-", dir=os.environ.get("HDRAC_TEST_OUT"))
        self.log = os.path.join(self.dir, "run.lcmlog")
        self.stats = os.path.join(self.dir, "stats.json")
        self.lc = lcm.LCM(URL)

    def start(self, *args):
        out = os.path.join(self.dir, "logger.out")
        # up once it says it records (after it has subscribed; a bound socket is not yet a subscription)
        p = harness.Child("logger", [LOGGER, "--lcm-url", harness.with_recv_buf(URL), "--stats-json", self.stats,
                                     *args, self.log], output=out,
                          ready=lambda: "recording" in p.output(), ready_what="said it records").start()
        self.assertIsNone(harness.wait_listening(p, PORT, 10), p.output())
        return p

    def stop(self, p, sig=signal.SIGINT):
        time.sleep(0.2)
        p.send(sig)
        self.assertEqual(p.wait(30), 0, p.output())
        with open(self.stats) as f:
            return json.load(f), p.output()

    def test_command_line(self):
        r = subprocess.run([LOGGER, "--help"], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0)
        for flag in ("--lcm-url", "--channel-prefix", "--print-config", "--stats-json", "--ring-mib", "--recv-buf-mib",
                     "--priority", "--channels", "--force"):
            self.assertIn(flag, r.stdout)
        r = subprocess.run([LOGGER, "--bogus", "x.lcmlog"], capture_output=True, text=True)
        self.assertEqual((r.returncode, r.stderr.count("\n")), (2, 1), r.stderr)
        r = subprocess.run([LOGGER, "--set", "a=1", "x.lcmlog"], capture_output=True, text=True)
        self.assertEqual(r.returncode, 2)  # no scenario: --set is no option of the logger
        r = subprocess.run([LOGGER, "--ring-mib", "0", "x.lcmlog"], capture_output=True, text=True)
        self.assertEqual(r.returncode, 2)
        self.assertIn("--ring-mib", r.stderr)
        r = subprocess.run([LOGGER, "--channel-prefix", "A.", "--recv-buf-mib", "8", "--print-config", "x.lcmlog"],
                           capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        cfg = json.loads(r.stdout)
        self.assertEqual((cfg["channel_prefix"], cfg["channels"], cfg["recv_buf_mib"], cfg["priority"], cfg["ring_mib"]),
                         ("A.", CH.pattern("A."), 8, harness.LOGGER_PRIORITY, 64))
        self.assertEqual(cfg["lcm_url"], "udpm://239.255.76.67:7667?ttl=0")
        open(self.log, "w").close()
        r = subprocess.run([LOGGER, "--lcm-url", URL, self.log], capture_output=True, text=True)
        self.assertEqual(r.returncode, 2)
        self.assertIn("exists (--force to overwrite)", r.stderr)

    def test_the_log_the_prefix_and_the_seq_accounting(self):
        p = self.start("--channel-prefix", "T_", "--force")
        sent = []
        seqs = list(range(0, 50)) + [53, 53, 54, 20, 55]  # a gap of 3, a repeat, one out of order
        for k in seqs:
            for ch, data in (("T_" + CH.STATE, state(k)), ("T_" + CH.COMMAND, command(k))):
                self.lc.publish(ch, data)
                sent.append((ch, data))
        self.lc.publish("T_" + CH.STATE, state(56, hdrac.joint_state_t.FLAG_RESEND))
        self.lc.publish("T_" + CH.STATE, state(56, hdrac.joint_state_t.FLAG_RESEND))
        sent += [("T_" + CH.STATE, state(56, hdrac.joint_state_t.FLAG_RESEND))] * 2
        self.lc.publish("T_" + CH.STATE, b"not a state")
        sent.append(("T_" + CH.STATE, b"not a state"))
        self.lc.publish("T_" + CH.CONFIG, b"{}" * 10)
        sent.append(("T_" + CH.CONFIG, b"{}" * 10))
        self.lc.publish(CH.STATE, state(0))  # another prefix: not recorded
        st, err = self.stop(p, signal.SIGTERM)
        got = [(e.channel, bytes(e.data)) for e in lcm.EventLog(self.log, "r")]
        self.assertEqual(got, sent)
        s = st["channels"]["T_" + CH.STATE]
        self.assertEqual((s["messages"], s["gaps"], s["missing"], s["repeats"], s["out_of_order"], s["undecodable"],
                          s["resends"], s["first_seq"], s["last_seq"]), (len(seqs) + 3, 1, 3, 2, 1, 1, 2, 0, 56))
        c = st["channels"]["T_" + CH.COMMAND]
        self.assertEqual((c["seq_field"], c["gaps"], c["missing"], c["repeats"], c["out_of_order"]), ("state_seq", 1, 3, 1, 1))
        self.assertEqual(st["channels"]["T_" + CH.CONFIG], {"messages": 1, "bytes": 20})
        self.assertEqual((st["messages"], st["dropped"]["total"]), (len(sent), 0))
        self.assertIn("warning: T_HDRAC_STATE: seq gap 49 -> 53 (3 missing)", err)
        self.assertRegex(err, r"T_HDRAC_STATE 58 \(seq 0\.\.56\): 1 gaps \(3 missing\), 2 repeats, 1 out of order")

        # lcm-logplayer plays it back, every message on its channel
        heard = []
        sub = self.lc.subscribe(CH.pattern("T_"), lambda ch, data: heard.append((ch, bytes(data))))
        sub.set_queue_capacity(0)  # (LCM's default of 30 would drop most of the playback here)
        play = subprocess.Popen([paths.lcm_bin("lcm-logplayer"), "-s", "20", f"--lcm-url={URL}", self.log])
        end = time.monotonic() + 20
        while time.monotonic() < end and (play.poll() is None or len(heard) < len(sent)):
            self.lc.handle_timeout(50)
        play.wait(10)
        self.lc.unsubscribe(sub)
        self.assertEqual(heard, sent)

    def test_quiet_answers_counts_the_controllers_gaps_without_a_warning(self):
        p = self.start("--quiet-answers")
        for k in (0, 1, 3, 3, 4):  # the controller skipped state 2 and reported state 3 twice
            self.lc.publish(CH.COMMAND, command(k))
        for k in (0, 1, 2, 5):
            self.lc.publish(CH.STATE, state(k))
        st, err = self.stop(p)
        c = st["channels"][CH.COMMAND]
        self.assertEqual((c["gaps"], c["missing"], c["repeats"]), (1, 1, 1))
        self.assertNotIn("warning: HDRAC_COMMAND", err)
        self.assertIn("warning: HDRAC_STATE: seq gap 2 -> 5 (2 missing)", err)

    def test_a_full_ring_is_counted_message_by_message(self):
        # The log is a FIFO nobody reads yet: the writer blocks, the 1 MiB ring fills, messages are dropped.
        os.mkfifo(self.log)
        reader = os.open(self.log, os.O_RDONLY | os.O_NONBLOCK)
        p = self.start("--ring-mib", "1", "--force")
        n, size = 4000, 1000
        for k in range(n):
            self.lc.publish(CH.STATE, state(k) + b"\0" * (size - 176))  # 176 B of state, padded
            if k % 100 == 99:
                time.sleep(0.002)
        time.sleep(1.5)  # the writer's drop check runs once a second
        drained = bytearray()

        def drain():
            os.set_blocking(reader, True)
            while True:
                chunk = os.read(reader, 1 << 16)
                if not chunk:
                    return
                drained.extend(chunk)
        t = threading.Thread(target=drain, daemon=True)
        t.start()
        st, err = self.stop(p)
        t.join(10)
        os.close(reader)
        d = st["dropped"]
        self.assertGreater(d["ring_full"], 0, err)
        self.assertEqual(d["by_channel"][CH.STATE], d["ring_full"])
        self.assertEqual(st["messages"] + d["ring_full"] + d["oversize"] + d["socket"], n, st)
        self.assertEqual(d["total"], d["ring_full"] + d["socket"])
        self.assertRegex(err, r"warning: dropped \d+ message\(s\)")
        self.assertRegex(err, rf"dropped {d['total']} \(ring full {d['ring_full']}")
        # what was written is a readable log, in order, each message intact
        out = os.path.join(self.dir, "copy.lcmlog")
        with open(out, "wb") as f:
            f.write(drained)
        seqs = [hdrac.joint_state_t.decode(bytes(e.data)[:176]).seq for e in lcm.EventLog(out, "r")]
        self.assertEqual(len(seqs), st["messages"])
        self.assertEqual(seqs, sorted(seqs))
        self.assertEqual(st["channels"][CH.STATE]["missing"], seqs[-1] + 1 - len(seqs))

    def test_a_message_larger_than_the_ring_can_hold(self):
        p = self.start("--ring-mib", "1", "--force")
        self.lc.publish(CH.CONFIG, b"x" * 600_000)  # over half the ring
        self.lc.publish(CH.CONFIG, b"y" * 1000)
        st, err = self.stop(p)
        self.assertEqual((st["dropped"]["oversize"], st["dropped"]["total"], st["messages"]), (1, 1, 1), err)
        self.assertEqual(st["dropped"]["by_channel"]["other"], 1)
        self.assertEqual([bytes(e.data) for e in lcm.EventLog(self.log, "r")], [b"y" * 1000])

    def test_garbage_datagrams_are_counted_and_fragments_reassembled(self):
        # The logger reads LCM's wire format itself: a datagram that is not an LCM message is counted as
        # malformed and not logged; a message LCM fragments (here 200 kB, ~140 fragments) is logged whole.
        p = self.start("--force")
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        garbage = [b"", b"LC02", b"LC02\0\0\0\1", b"XXXX" + bytes(40), b"LC02\0\0\0\2" + b"A" * 80,
                   b"LC03" + bytes(16), b"LC03\0\0\0\1\0\0\0\x10\0\0\0\x20\0\0\0\1" + b"z" * 20]
        for g in garbage:
            sock.sendto(g, ("239.255.76.67", PORT))
        big = bytes(range(256)) * 800
        self.lc.publish(CH.CONFIG, big)
        self.lc.publish(CH.STATE, state(1))
        st, err = self.stop(p)
        self.assertEqual(st["malformed"]["total"], len(garbage), err)
        self.assertEqual((st["messages"], st["dropped"]["total"], st["fragments_lost"]), (2, 0, 0), err)
        self.assertEqual(sorted(len(e.data) for e in lcm.EventLog(self.log, "r")), [176, len(big)])
        self.assertIn(big, [bytes(e.data) for e in lcm.EventLog(self.log, "r")])

    def test_a_channel_that_is_not_printable_ascii_is_malformed(self):
        # "HDRAC_\xff\xfe" would match HDRAC_.*, but a log holding it could not be read by the tools (LCM's
        # Python EventLog takes channel names as UTF-8): counted as malformed, not logged
        p = self.start("--force")
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for name in (b"HDRAC_\xff\xfe", b"HDRAC STATE", b"HDRAC_\x01"):
            sock.sendto(b"LC02\0\0\0\1" + name + b"\0" + b"payload", ("239.255.76.67", PORT))
        self.lc.publish(CH.STATE, state(1))
        st, err = self.stop(p)
        self.assertEqual((st["messages"], st["malformed"]["total"]), (1, 3), err)
        self.assertEqual([e.channel for e in lcm.EventLog(self.log, "r")], [CH.STATE])

if __name__ == "__main__":
    if not os.access(LOGGER, os.X_OK):
        print("skipped: hdrac-logger not built")
        sys.exit(77)
    if os.environ.get("HDRAC_TEST_OUT"):
        shutil.rmtree(os.environ["HDRAC_TEST_OUT"], ignore_errors=True)
        os.makedirs(os.environ["HDRAC_TEST_OUT"])
    unittest.main(verbosity=2)
