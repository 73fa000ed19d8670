"""hdrac_tools.busrecv, the tools' own receive, whose parsing and reassembly is libhdrac_udpm_c (the daemons'
and hdrac-logger's UdpmReceiver): crafted datagrams (truncated, duplicated, reordered, interleaved by two
senders and by one sender, up to 1 MB, every slot busy), and over real UDP multicast inside netns-run,
against stock LCM: what LCM's Python module publishes (small and fragmented up to 1 MB, and fragments one
raw sender interleaves) arrives identical here, what LCM's own receiver delivers, and what lcm-logger logs in
the same namespace."""
import json
import os
import random
import re
import select
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
import unittest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(REPO, "tools"))
sys.path.insert(0, os.path.join(REPO, "tests", "support"))
from hdrac_tools import busrecv, harness, paths  # noqa: E402

PORT = int(os.environ.get("HDRAC_TEST_PORT", "17795"))
GROUP = "239.255.76.67"
URL = f"udpm://{GROUP}:{PORT}?ttl=0"
BIG_URL = URL + "&recv_buf_size=8388608"  # room for a 1 MB message in every receiver's socket
SENDER = ("10.0.0.1", 5000)
MB = 1 << 20


def short(channel, payload, seq=1):
    return b"LC02" + struct.pack(">I", seq) + channel + b"\0" + payload


def fragment(seq, size, offset, number, count, data, channel=None):
    head = struct.pack(">4sIIIHH", b"LC03", seq, size, offset, number, count)
    return head + (channel + b"\0" if channel is not None else b"") + data


def fragments(seq, channel, body, part):
    """body on channel cut as LCM cuts it: `part` payload bytes per fragment, the channel in fragment 0."""
    n = (len(body) + part - 1) // part
    return [fragment(seq, len(body), k * part, k, n, body[k * part:(k + 1) * part], channel if k == 0 else None)
            for k in range(n)]


class Wire(unittest.TestCase):
    def test_constants_are_lcms(self):
        """What the library hands Python is LCM's udpm format (lcm/udpm_util.h), and the header LCM's
        sender writes parses with it."""
        self.assertEqual(busrecv.SHORT_MAGIC, b"LC02")
        self.assertEqual(busrecv.FRAGMENT_MAGIC, b"LC03")
        self.assertEqual(busrecv.FRAGMENT_HEADER.format, ">4sIIIHH")
        self.assertEqual(busrecv.FRAGMENT_HEADER.size, 20)
        self.assertEqual(busrecv.SHORT_HEADER, 8)
        self.assertEqual(busrecv.MAX_CHANNEL, 63)
        self.assertEqual((busrecv.SLOTS, busrecv.SLOTS_PER_SENDER), (4, 2))
        with self.assertRaises(AttributeError):
            busrecv.NO_SUCH_CONSTANT  # noqa: B018

    def test_without_the_library_a_clear_error(self):
        code = ("import sys; sys.path.insert(0, sys.argv[1]);\n"
                "from hdrac_tools import busrecv, paths\n"
                "for f in (lambda: busrecv.BusReceiver(sys.argv[2]), lambda: busrecv.SHORT_MAGIC):\n"
                "    try:\n"
                "        f()\n"
                "    except paths.ToolError as e:\n"
                "        print(e)\n")
        env = dict(os.environ, HDRAC_BUILD_DIR=tempfile.mkdtemp())
        out = subprocess.run([sys.executable, "-c", code, os.path.join(REPO, "tools"), URL], env=env,
                             capture_output=True, text=True, timeout=60)
        self.assertEqual(out.returncode, 0, out.stderr)
        lines = out.stdout.splitlines()
        self.assertEqual(len(lines), 2, out.stdout)
        for line in lines:
            self.assertIn("libhdrac_udpm_c.so", line)
            self.assertIn("hdrac_udpm_c", line.split("ninja")[1])


class Parse(unittest.TestCase):
    def setUp(self):
        self.rx = busrecv.BusReceiver(URL)

    def tearDown(self):
        self.rx.close()

    def test_short_message(self):
        self.assertEqual(self.rx.parse(short(b"HDRAC_STATE", b"abc"), SENDER), ("HDRAC_STATE", b"abc"))
        self.assertEqual(self.rx.parse(short(b"X", b""), SENDER), ("X", b""))

    def test_bad_short_messages_are_rejected(self):
        bad = [b"LC02", b"LC02\0\0\0\1", b"LC02\0\0\0\1X",          # 8 bytes or less; no NUL
               short(b"", b"x"), short(b"A" * 64, b"x"),             # empty channel, 64 bytes
               short(b"HDRAC STATE", b"x"), short(b"\xff\xfe", b"x"),  # a space, not ASCII
               b"LC04" + b"\0" * 20, b"", b"noise"]
        for d in bad:
            self.assertIsNone(self.rx.parse(d, SENDER), d)
        self.assertEqual(self.rx.counters.rejected, len(bad))
        self.assertEqual(self.rx.counters.malformed, len(bad))
        self.assertEqual(self.rx.parse(short(b"A" * 63, b"x"), SENDER), ("A" * 63, b"x"))

    def test_counts_outlive_close(self):
        # the launcher writes its summary after it closed the bus
        self.assertIsNone(self.rx.parse(b"noise", SENDER))
        self.rx.parse(short(b"X", b"y"), SENDER)
        before = self.rx.counters.as_dict()
        self.rx.close()
        self.assertEqual(self.rx.counters.as_dict(), before)
        self.assertEqual(before["rejected"], 1)

    def test_fragments_in_any_order(self):
        body = bytes(range(256)) * 40  # 10 240 bytes in 3 fragments
        parts = [fragment(7, len(body), 0, 0, 3, body[:4000], b"HDRAC_CONFIG"),
                 fragment(7, len(body), 4000, 1, 3, body[4000:8000]),
                 fragment(7, len(body), 8000, 2, 3, body[8000:])]
        for order in ((0, 1, 2), (2, 0, 1), (1, 2, 0)):
            got = [self.rx.parse(parts[i], SENDER) for i in order]
            self.assertEqual(got[:2], [None, None])
            self.assertEqual(got[2], ("HDRAC_CONFIG", body))
        # two senders interleaved do not mix
        other = ("10.0.0.2", 5000)
        self.assertIsNone(self.rx.parse(parts[0], SENDER))
        self.assertIsNone(self.rx.parse(parts[1], other))
        self.assertIsNone(self.rx.parse(parts[1], SENDER))
        self.assertEqual(self.rx.parse(parts[2], SENDER), ("HDRAC_CONFIG", body))
        self.assertIsNone(self.rx.parse(parts[0], other))
        self.assertEqual(self.rx.parse(parts[2], other), ("HDRAC_CONFIG", body))
        self.assertEqual(self.rx.counters.fragments_lost, 0)

    def test_duplicates_and_truncation(self):
        body = os.urandom(5000)
        f = fragments(3, b"DUP", body, 1400)
        got = [self.rx.parse(d, SENDER) for d in (f[3], f[3], f[1], f[0], f[1], f[2])]
        self.assertEqual(got, [None] * 5 + [("DUP", body)])
        self.assertEqual(self.rx.counters.duplicates, 2)
        self.assertEqual(self.rx.counters.rejected, 2)
        # cut inside the header: malformed; cut inside the payload of the last fragment: every fragment
        # came but not every byte, malformed, never delivered short
        f = fragments(4, b"CUT", body, 1400)
        self.assertIsNone(self.rx.parse(f[1][:19], SENDER))
        self.assertEqual(self.rx.counters.malformed, 1)
        for d in f[:-1]:
            self.assertIsNone(self.rx.parse(d, SENDER))
        self.assertIsNone(self.rx.parse(f[-1][:-7], SENDER))
        self.assertEqual(self.rx.counters.malformed, 2)
        self.assertEqual(self.rx.counters.messages, 0)  # parse() alone delivers nothing to a handler

    def test_bad_fragments_are_rejected(self):
        r = self.rx
        cases = [fragment(1, 0, 0, 0, 1, b"", b"C"),              # empty message
                 fragment(1, 100, 0, 1, 1, b"x"),                 # number beyond the count
                 fragment(1, 100, 0, 0, 0, b"x", b"C"),           # no fragments
                 fragment(1, 10, 0, 0, 11, b"x", b"C"),           # more fragments than bytes
                 fragment(1, 10, 8, 1, 2, b"xyz"),                # runs past the size
                 fragment(1, 10, 4294967295, 1, 2, b"x"),         # offset far beyond
                 fragment(1, 5 << 20, 0, 0, 100, b"x", b"C"),     # larger than max_message
                 fragment(1, 5 << 20, 0, 0, 101, b"x", b"C"),     # ... and not its message's count
                 fragment(2, 100, 0, 0, 2, b"x", b"bad channel"),
                 b"LC03" + b"\0" * 10]                            # a header cut short
        bad_sender = ("10.0.0.9", 1)
        for d in cases:
            self.assertIsNone(r.parse(d, bad_sender), d)
        self.assertEqual(r.counters.rejected, len(cases))
        self.assertEqual(r.counters.oversize, 0)  # one fragment of a huge message is no message yet
        # a message whose fragment 0 comes last completes; one whose pieces leave a gap is rejected
        self.assertIsNone(r.parse(fragment(2, 8, 4, 1, 2, b"5678"), SENDER))
        self.assertEqual(r.parse(fragment(2, 8, 0, 0, 2, b"1234", b"CH"), SENDER), ("CH", b"12345678"))
        self.assertIsNone(r.parse(fragment(5, 10, 0, 0, 2, b"1234", b"CH"), SENDER))
        self.assertIsNone(r.parse(fragment(5, 10, 4, 1, 2, b"5678"), SENDER))
        self.assertEqual(r.counters.rejected, len(cases) + 1)

    def test_one_sender_interleaves_two_messages(self):
        a, b = os.urandom(9000), os.urandom(7000)
        fa, fb = fragments(70, b"A", a, 1000), fragments(71, b"B", b, 1000)
        got = []
        for k in range(len(fa)):  # a forwards, b backwards, alternating
            got.append(self.rx.parse(fa[k], SENDER))
            if k < len(fb):
                got.append(self.rx.parse(fb[len(fb) - 1 - k], SENDER))
        self.assertEqual([g for g in got if g is not None], [("B", b), ("A", a)])
        c = self.rx.counters
        self.assertEqual((c.fragments_lost, c.evicted, c.rejected), (0, 0, 0))

    def test_eviction_when_every_slot_is_busy(self):
        """A sender's third open message takes its own oldest slot; with every slot busy, a new sender's
        takes the least recently used; the messages left open complete."""
        bodies = [os.urandom(3000) for _ in range(6)]
        f = [fragments(1, b"E", body, 1400) for body in bodies]
        senders = [(f"10.0.1.{k}", 7000) for k in range(6)]
        for k in range(4):
            self.assertIsNone(self.rx.parse(f[k][1], senders[k]))  # four slots busy
        c = self.rx.counters
        self.assertEqual((c.evicted, c.fragments_lost), (0, 0))
        self.assertIsNone(self.rx.parse(f[4][0], senders[4]))   # sender 0's is the least recently used
        c = self.rx.counters
        self.assertEqual((c.evicted, c.fragments_lost, c.fragments_dropped), (1, 1, 1))
        for k in range(1, 5):
            got = [self.rx.parse(d, senders[k]) for i, d in enumerate(f[k]) if not (k < 4 and i == 1)]
            self.assertEqual(got[-1], ("E", bodies[k]))
        # garbage from one sender: 100 messages opened, only its own two slots turn over
        self.assertIsNone(self.rx.parse(f[5][0], senders[5]))
        for seq in range(1000, 1100):
            self.rx.parse(fragment(seq, 3000, 1400, 1, 3, os.urandom(1400)), SENDER)
        c = self.rx.counters
        self.assertEqual((c.evicted, c.fragments_lost), (1 + 98, 1 + 98))
        self.assertIsNone(self.rx.parse(f[5][1], senders[5]))
        self.assertEqual(self.rx.parse(f[5][2], senders[5]), ("E", bodies[5]))

    def test_one_megabyte(self):
        body = os.urandom(MB)
        f = fragments(9, b"HDRAC_CONFIG", body, 65000)
        self.assertEqual(len(f), 17)
        order = [(k * 5) % len(f) for k in range(len(f))]
        got = [self.rx.parse(f[k], SENDER) for k in order]
        self.assertEqual(got[-1], ("HDRAC_CONFIG", body))
        self.assertEqual(got[:-1], [None] * 16)
        rx = busrecv.BusReceiver(URL, max_message=MB - 1)
        try:
            for d in f:
                self.assertIsNone(rx.parse(d, SENDER))
            self.assertEqual(rx.counters.oversize, 1)
        finally:
            rx.close()

    def test_random_datagrams_never_raise(self):
        rnd = random.Random(20261224)
        heads = [b"LC02", b"LC03", b"LC0", b""]
        for _ in range(20000):
            d = rnd.choice(heads) + rnd.randbytes(rnd.choice((0, 1, 4, 8, 12, 16, 20, 40, 300)))
            self.rx.parse(d, ("10.0.0.%d" % rnd.randrange(200), 1))
        c = self.rx.counters
        self.assertGreater(c.malformed, 10000)
        self.assertLessEqual(c.rejected, 20000)


def serve(rx, got, want, timeout=10.0):
    """Receives into got until it holds `want` messages or the timeout passes."""
    end = time.monotonic() + timeout
    while len(got) < want and time.monotonic() < end:
        if select.select([rx], [], [], 0.1)[0]:
            rx.receive(lambda ch, data: got.append((ch, data)))


class OverUdp(unittest.TestCase):
    """LCM's own sender, heard by the receiver: short and fragmented, filtered by channel."""

    def test_lcm_sender_and_garbage(self):
        import lcm
        got = []
        with busrecv.BusReceiver(URL, accept={"HDRAC_STATE", "BIG"}) as rx:
            lc = lcm.LCM(URL)
            raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            raw.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
            big = os.urandom(200_000)  # LCM sends this in fragments
            for d in (b"LC02", b"LC02\0\0\0\1\0", fragment(9, 1 << 30, 0, 0, 3, b"x", b"BIG"), os.urandom(1000)):
                raw.sendto(d, (GROUP, PORT))
            lc.publish("HDRAC_STATE", b"state-1")
            lc.publish("OTHER", b"not listened to")
            lc.publish("BIG", big)
            lc.publish("HDRAC_STATE", b"state-2")
            serve(rx, got, 3, 5)
            raw.close()
            c = rx.counters
        self.assertEqual(got, [("HDRAC_STATE", b"state-1"), ("BIG", big), ("HDRAC_STATE", b"state-2")])
        self.assertEqual(c.messages, 3)
        self.assertEqual(c.filtered, 1)
        self.assertGreaterEqual(c.rejected, 3)  # the random 1000 bytes may not start with a magic

    def test_batched_reads(self):
        import lcm
        got = []
        with busrecv.BusReceiver(URL, accept={"BATCH"}, rcvbuf=1 << 22) as rx:
            lc = lcm.LCM(URL)
            for i in range(100):
                lc.publish("BATCH", b"%03d" % i)
            select.select([rx], [], [], 2)
            time.sleep(0.05)  # all 100 queued on the loopback by now
            handler = lambda ch, data: got.append(data)  # noqa: E731
            self.assertEqual(rx.receive(handler, limit=10), 10)
            self.assertEqual(rx.receive(handler, limit=7), 7)
            self.assertEqual(rx.receive(handler), 83)
            self.assertEqual(rx.receive(handler), 0)
            self.assertEqual(rx.counters.datagrams, 100)
        self.assertEqual(got, [b"%03d" % i for i in range(100)])


class AgainstStockLcm(unittest.TestCase):
    """Stock LCM on the same group: LCM's Python publish (and a raw sender interleaving two fragmented
    messages, which LCM's receiver keys by sequence number too) heard by busrecv, by LCM's own receiver
    (lcm.LCM.handle) and by lcm-logger; all three hold the same messages, byte for byte."""

    SIZES = (0, 1, 100, 1300, 1500, 4000, 65000, 65600, 300_000, 1_000_000, MB)

    def test_conformance(self):
        import lcm
        out = os.environ.get("HDRAC_TEST_OUT") or tempfile.mkdtemp()
        os.makedirs(out, exist_ok=True)
        log = os.path.join(out, "conformance.lcmlog")
        logger = subprocess.Popen([paths.lcm_bin("lcm-logger"), "-q", "-f", f"--lcm-url={BIG_URL}", "-c", "CONF_.*",
                                   log])
        try:
            self._run(lcm, logger)
        finally:
            if logger.poll() is None:
                logger.send_signal(signal.SIGINT)
            logger.wait(timeout=10)
        logged = [(e.channel, e.data) for e in lcm.EventLog(log, "r")]
        self.assertEqual(logged, self.sent, "lcm-logger's log differs from what was sent")

    def _run(self, lcm, logger):
        end = time.monotonic() + 10
        while not harness.listening(logger.pid, PORT):
            self.assertLess(time.monotonic(), end, "lcm-logger does not listen")
            time.sleep(0.05)
        time.sleep(0.5)  # lcm-logger subscribes after it binds, without a sign
        ref = lcm.LCM(BIG_URL)
        got_lcm = []
        ref.subscribe("CONF_.*", lambda ch, data: got_lcm.append((ch, bytes(data))))
        tx = lcm.LCM(BIG_URL)
        self.sent, got = [], []
        with busrecv.BusReceiver(URL, accept=re.compile("CONF_.*"), rcvbuf=8 << 20) as rx:
            def take(want):
                end = time.monotonic() + 10
                while (len(got) < want or len(got_lcm) < want) and time.monotonic() < end:
                    r = select.select([rx, ref.fileno()], [], [], 0.1)[0]
                    if rx in r:
                        rx.receive(lambda ch, data: got.append((ch, data)))
                    if ref.fileno() in r:
                        ref.handle_timeout(0)
            rnd = random.Random(7)
            for size in self.SIZES:
                body = rnd.randbytes(size)
                tx.publish(f"CONF_{size}", body)
                self.sent.append((f"CONF_{size}", body))
                take(len(self.sent))
            # one raw sender interleaving the fragments of two messages, as LCM's sender never does
            raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            raw.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
            a, b = rnd.randbytes(200_000), rnd.randbytes(150_000)
            fa, fb = fragments(500, b"CONF_A", a, 60000), fragments(501, b"CONF_B", b, 60000)
            self.assertEqual((len(fa), len(fb)), (4, 3))  # a0 b0 a1 b1 a2 b2 a3: b completes first
            for k in range(max(len(fa), len(fb))):
                for f in (fa, fb):
                    if k < len(f):
                        raw.sendto(f[k], (GROUP, PORT))
            raw.close()
            self.sent += [("CONF_B", b), ("CONF_A", a)]
            take(len(self.sent))
            c = rx.counters
        print(f"conformance: {len(got)} messages through busrecv, {len(got_lcm)} through LCM's receiver, "
              f"{c.datagrams} datagrams", file=sys.stderr)
        self.assertEqual(got, self.sent)
        self.assertEqual(got_lcm, self.sent)
        self.assertEqual((c.rejected, c.fragments_lost, c.evicted), (0, 0, 0))
        time.sleep(0.3)  # lcm-logger writes what it holds


class AgainstHdracLogger(unittest.TestCase):
    """hdrac-logger (UdpmReceiver) and busrecv on the same group under garbage from four senders: fragmented
    messages on the hdrac channels, some with a fragment missing, interleaved within and across senders so
    that slots are evicted, random fragment headers, LC02 garbage and noise, and LCM's own fragmented
    messages. Both complete the same messages in the same order and count the same."""

    CHANNELS = [b"HDRAC_STATE", b"HDRAC_COMMAND", b"HDRAC_STATUS", b"HDRAC_TARGET", b"HDRAC_CONFIG"]

    def datagrams(self, rnd):
        events = []  # (time, sender, datagram)
        for j in range(600):
            sender = rnd.randrange(4)
            body = rnd.randbytes(rnd.randint(1500, 5000))
            f = fragments(rnd.getrandbits(32), rnd.choice(self.CHANNELS), body, 1400)
            if rnd.random() < 0.15:
                del f[rnd.randrange(len(f))]
            events += [(j + rnd.uniform(0, 8), sender, d) for d in f]
        for _ in range(3000):
            kind = rnd.randrange(4)
            if kind == 0:
                size = rnd.choice((1, rnd.randint(1, 1 << 16), rnd.getrandbits(32)))
                d = struct.pack(">4sIIIHH", b"LC03", rnd.getrandbits(32), size, rnd.choice((0, rnd.getrandbits(32))),
                                rnd.getrandbits(16) if rnd.random() < 0.5 else 0, rnd.getrandbits(16))
                ch = rnd.choice(self.CHANNELS) + b"\0" if rnd.random() < 0.5 else b""
                d += ch + rnd.randbytes(rnd.randint(0, 1400))
            elif kind == 1:
                d = short(rnd.choice(self.CHANNELS), rnd.randbytes(rnd.randint(0, 700)), rnd.getrandbits(32))
            elif kind == 2:
                d = rnd.choice((b"LC02", b"LC03")) + rnd.randbytes(rnd.randint(0, 15))
            else:
                d = rnd.randbytes(rnd.randint(1, 1400))
            events.append((rnd.uniform(0, 600), rnd.randrange(4), d))
        events.sort(key=lambda e: e[0])
        return [(s, d) for _, s, d in events]

    def test_same_messages_as_hdrac_logger(self):
        import lcm
        out = os.environ.get("HDRAC_TEST_OUT") or tempfile.mkdtemp()
        os.makedirs(out, exist_ok=True)
        log, stats = os.path.join(out, "blast.lcmlog"), os.path.join(out, "blast-logger.json")
        for f in (log, stats):
            if os.path.exists(f):
                os.unlink(f)
        logger = subprocess.Popen([paths.build_program("hdrac-logger"), "--lcm-url", URL, "--channels", "HDRAC_.*",
                                   "--stats-json", stats, "--priority", "0", "-q", log])
        got = []
        try:
            end = time.monotonic() + 10
            while not os.path.exists(log):
                self.assertLess(time.monotonic(), end, "hdrac-logger did not start")
                self.assertIsNone(logger.poll(), "hdrac-logger exited")
                time.sleep(0.02)
            rnd = random.Random(20261225)
            traffic = self.datagrams(rnd)
            socks = []
            for _ in range(4):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
                socks.append(s)
            tx = lcm.LCM(BIG_URL)
            with busrecv.BusReceiver(URL, accept=re.compile("HDRAC_.*"), rcvbuf=8 << 20) as rx:
                def drain():
                    while select.select([rx], [], [], 0)[0]:
                        rx.receive(lambda ch, data: got.append((ch, data)))
                for i, (sender, d) in enumerate(traffic):
                    socks[sender].sendto(d, (GROUP, PORT))
                    if i % 1000 == 500:
                        tx.publish("HDRAC_CONFIG", rnd.randbytes(70_000))
                    if i % 100 == 99:
                        drain()
                        time.sleep(0.003)
                time.sleep(0.3)
                drain()
                c = rx.counters
            for s in socks:
                s.close()
            time.sleep(0.2)
        finally:
            logger.send_signal(signal.SIGINT)
            logger.wait(timeout=20)
        with open(stats) as f:
            st = json.load(f)
        logged = [(e.channel, e.data) for e in lcm.EventLog(log, "r")]
        print(f"against hdrac-logger: {len(traffic)} datagrams sent, {len(got)} messages through busrecv "
              f"({sum(1 for ch, d in got if len(d) >= 1500 and ch != 'HDRAC_CONFIG')} garbage ones reassembled), "
              f"{len(logged)} logged; malformed {c.malformed} / {st['malformed']['total']}, fragments lost "
              f"{c.fragments_lost} / {st['fragments_lost']}, evicted {c.evicted}", file=sys.stderr)
        self.assertEqual(st["dropped"]["total"], 0, f"hdrac-logger dropped messages: {st['dropped']}")
        self.assertEqual(len(got), len(logged))
        self.assertEqual(got, logged)
        self.assertEqual(c.malformed, st["malformed"]["total"])
        self.assertEqual(c.fragments_lost, st["fragments_lost"])
        self.assertGreater(c.evicted, 0)
        self.assertGreater(sum(1 for ch, _ in got if ch == "HDRAC_CONFIG"), 4)

if __name__ == "__main__":
    import unittest_main
    unittest_main.main()
