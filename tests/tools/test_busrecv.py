"""hdrac_tools.busrecv, the tools' own receive: LCM's sender (short messages and a fragmented one) heard
over real UDP multicast inside netns-run, and hostile datagrams on the same socket counted and rejected
without an exception, while a genuine message after them still arrives."""
import os
import random
import select
import socket
import struct
import sys
import time
import unittest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(REPO, "tools"))
sys.path.insert(0, os.path.join(REPO, "tests", "support"))
from hdrac_tools import busrecv  # noqa: E402

PORT = int(os.environ.get("HDRAC_TEST_PORT", "17795"))
URL = f"udpm://239.255.76.67:{PORT}?ttl=0"
SENDER = ("10.0.0.1", 5000)


def short(channel, payload, seq=1):
    return b"LC02" + struct.pack(">I", seq) + channel + b"\0" + payload


def fragment(seq, size, offset, number, count, data, channel=None):
    head = struct.pack(">4sIIIHH", b"LC03", seq, size, offset, number, count)
    return head + (channel + b"\0" if channel is not None else b"") + data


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
        self.assertEqual(self.rx.parse(short(b"A" * 63, b"x"), SENDER), ("A" * 63, b"x"))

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

    def test_bad_fragments_are_rejected(self):
        r = self.rx
        cases = [fragment(1, 0, 0, 0, 1, b"", b"C"),              # empty message
                 fragment(1, 100, 0, 1, 1, b"x"),                 # number beyond the count
                 fragment(1, 100, 0, 0, 0, b"x", b"C"),           # no fragments
                 fragment(1, 10, 0, 0, 11, b"x", b"C"),           # more fragments than bytes
                 fragment(1, 10, 8, 1, 2, b"xyz"),                # runs past the size
                 fragment(1, 10, 4294967295, 1, 2, b"x"),         # offset far beyond
                 fragment(1, 5 << 20, 0, 0, 100, b"x", b"C"),     # larger than max_message
                 fragment(1, 100, 0, 0, 2, b"x", b"bad channel"),
                 b"LC03" + b"\0" * 10]                            # a header cut short
        for d in cases:
            self.assertIsNone(r.parse(d, SENDER), d)
        self.assertEqual(r.counters.rejected, len(cases))
        # a duplicate fragment is rejected; a message whose fragment 0 never came is never delivered
        self.assertIsNone(r.parse(fragment(2, 8, 4, 1, 2, b"5678"), SENDER))
        self.assertIsNone(r.parse(fragment(2, 8, 4, 1, 2, b"5678"), SENDER))
        self.assertEqual(r.counters.rejected, len(cases) + 1)
        self.assertEqual(r.parse(fragment(2, 8, 0, 0, 2, b"1234", b"CH"), SENDER), ("CH", b"12345678"))
        # every fragment came but they hold less than the size: a gap, rejected
        self.assertIsNone(r.parse(fragment(5, 10, 0, 0, 2, b"1234", b"CH"), SENDER))
        self.assertIsNone(r.parse(fragment(5, 10, 4, 1, 2, b"5678"), SENDER))
        self.assertEqual(r.counters.rejected, len(cases) + 2)
        # a newer message from the same sender drops the incomplete one
        self.assertIsNone(r.parse(fragment(3, 8, 0, 0, 2, b"1234", b"CH"), SENDER))
        self.assertIsNone(r.parse(fragment(4, 8, 4, 1, 2, b"5678"), SENDER))
        self.assertEqual(r.counters.fragments_dropped, 1)

    def test_random_datagrams_never_raise(self):
        rnd = random.Random(20261224)
        heads = [b"LC02", b"LC03", b"LC0", b""]
        for _ in range(20000):
            d = rnd.choice(heads) + rnd.randbytes(rnd.choice((0, 1, 4, 8, 12, 16, 20, 40, 300)))
            self.rx.parse(d, ("10.0.0.%d" % rnd.randrange(200), 1))
        self.assertLessEqual(len(self.rx._partial), self.rx.max_senders)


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
                raw.sendto(d, ("239.255.76.67", PORT))
            lc.publish("HDRAC_STATE", b"state-1")
            lc.publish("OTHER", b"not listened to")
            lc.publish("BIG", big)
            lc.publish("HDRAC_STATE", b"state-2")
            end = time.monotonic() + 5
            while len(got) < 3 and time.monotonic() < end:
                if select.select([rx], [], [], 0.2)[0]:
                    rx.receive(lambda ch, data: got.append((ch, data)))
            raw.close()
            c = rx.counters
        self.assertEqual(got, [("HDRAC_STATE", b"state-1"), ("BIG", big), ("HDRAC_STATE", b"state-2")])
        self.assertEqual(c.messages, 3)
        self.assertEqual(c.filtered, 1)
        self.assertGreaterEqual(c.rejected, 3)  # the random 1000 bytes may not start with a magic


if __name__ == "__main__":
    import unittest_main
    unittest_main.main()
