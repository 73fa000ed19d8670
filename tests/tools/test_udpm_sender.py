"""The daemons' udpm sender (UdpmSender, through libhdrac_udpm_c) heard by stock LCM inside netns-run: LCM's
Python module (lcm.LCM.handle) and lcm-logger receive every message it publishes, small and fragmented up to
1 MB, from two senders publishing at once, and from one sender interleaving the fragments of two messages,
identical to what was sent; hdrac-logger, on either transport, logs the same."""
import ctypes
import os
import random
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
import unittest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(REPO, "tools"))
from hdrac_tools import busrecv, harness, paths  # noqa: E402

PORT = int(os.environ.get("HDRAC_TEST_PORT", "17796"))
URL = f"udpm://239.255.76.67:{PORT}?ttl=0"
BIG_URL = URL + "&recv_buf_size=8388608"  # room for a 1 MB message in every receiver's socket
MB = 1 << 20


def library():
    lib = ctypes.CDLL(busrecv.library_path())
    lib.hdrac_udpm_sender_new.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_int32]
    lib.hdrac_udpm_sender_new.restype = ctypes.c_void_p
    lib.hdrac_udpm_sender_free.argtypes = [ctypes.c_void_p]
    lib.hdrac_udpm_sender_port.argtypes = [ctypes.c_void_p]
    lib.hdrac_udpm_publish.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_int32]
    lib.hdrac_udpm_take_seq.argtypes = [ctypes.c_void_p]
    lib.hdrac_udpm_take_seq.restype = ctypes.c_uint32
    lib.hdrac_udpm_send_datagram.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.c_char_p, ctypes.c_char_p,
                                             ctypes.c_int32, ctypes.c_int32]
    lib.hdrac_udpm_datagram_count.argtypes = [ctypes.c_int32, ctypes.c_int32]
    return lib


class Sender:
    def __init__(self, lib, url):
        self.lib = lib
        err = ctypes.create_string_buffer(256)
        self.s = lib.hdrac_udpm_sender_new(url.encode(), err, len(err))
        if not self.s:
            raise RuntimeError(err.value.decode())

    def publish(self, channel, body):
        return self.lib.hdrac_udpm_publish(self.s, channel.encode(), body, len(body)) == 1

    def close(self):
        self.lib.hdrac_udpm_sender_free(self.s)


class UdpmSenderAgainstStockLcm(unittest.TestCase):
    SIZES = (0, 1, 100, 1500, 4000, 65000, 65491, 65492, 65493, 130_967, 300_000, 1_000_000, MB)

    def test_conformance(self):
        import lcm
        out = os.environ.get("HDRAC_TEST_OUT") or tempfile.mkdtemp()
        os.makedirs(out, exist_ok=True)
        logs = {k: os.path.join(out, f"sender-{k}.lcmlog") for k in ("lcm-logger", "hdrac-udpm", "hdrac-lcm")}
        for log in logs.values():
            if os.path.exists(log):
                os.unlink(log)
        hdrac_logger = os.path.join(busrecv.build_dir(), "bin", "hdrac-logger")
        loggers = {
            "lcm-logger": subprocess.Popen([paths.lcm_bin("lcm-logger"), "-q", "-f", f"--lcm-url={BIG_URL}",
                                            "-c", "CONF_.*", logs["lcm-logger"]]),
            "hdrac-udpm": subprocess.Popen([hdrac_logger, "-q", "--priority", "0", "--transport", "udpm", "--lcm-url",
                                            URL, "--channels", "CONF_.*", logs["hdrac-udpm"]]),
            "hdrac-lcm": subprocess.Popen([hdrac_logger, "-q", "--priority", "0", "--transport", "lcm", "--lcm-url",
                                           BIG_URL, "--channels", "CONF_.*", logs["hdrac-lcm"]]),
        }
        try:
            end = time.monotonic() + 10
            for name, p in loggers.items():
                while not harness.listening(p.pid, PORT):
                    self.assertIsNone(p.poll(), f"{name} exited")
                    self.assertLess(time.monotonic(), end, f"{name} does not listen")
                    time.sleep(0.05)
            time.sleep(0.5)  # lcm-logger subscribes after it binds, without a sign
            self._run(lcm)
            time.sleep(0.5)  # the loggers write what they hold
        finally:
            for p in loggers.values():
                if p.poll() is None:
                    p.send_signal(signal.SIGINT)
            for p in loggers.values():
                p.wait(timeout=10)
        for name, p in loggers.items():
            self.assertEqual(p.returncode, 0, name)
            logged = [(e.channel, bytes(e.data)) for e in lcm.EventLog(logs[name], "r")]
            self.assertEqual(len(logged), len(self.sent), f"{name}: {len(logged)} of {len(self.sent)} logged")
            self.assertEqual(sorted(logged), sorted(self.sent), f"{name}'s log differs from what was sent")
            # in order on each channel
            for ch in {c for c, _ in self.sent}:
                self.assertEqual([d for c, d in logged if c == ch], [d for c, d in self.sent if c == ch], f"{name}: {ch}")

    def _run(self, lcm):
        lib = library()
        ref = lcm.LCM(BIG_URL)
        got = []
        ref.subscribe("CONF_.*", lambda ch, data: got.append((ch, bytes(data))))

        def take(want):
            end = time.monotonic() + 10
            while len(got) < want and time.monotonic() < end:
                if select.select([ref.fileno()], [], [], 0.1)[0]:
                    ref.handle_timeout(0)

        tx1, tx2 = Sender(lib, URL), Sender(lib, URL)
        self.assertNotEqual(lib.hdrac_udpm_sender_port(tx1.s), lib.hdrac_udpm_sender_port(tx2.s))
        rnd = random.Random(11)
        self.sent = []
        for size in self.SIZES:
            body = rnd.randbytes(size)
            self.assertTrue(tx1.publish(f"CONF_{size}", body))
            self.sent.append((f"CONF_{size}", body))
            take(len(self.sent))
        self.assertEqual(got, self.sent, "LCM's receiver differs from what was sent")
        # two senders at once, from two threads (ctypes lets go of the interpreter lock in each call)
        a = [rnd.randbytes(200_000 + 1000 * k) for k in range(6)]
        b = [rnd.randbytes(150_000 + 777 * k) for k in range(6)]
        ta = threading.Thread(target=lambda: [tx1.publish("CONF_A", x) for x in a])
        tb = threading.Thread(target=lambda: [tx2.publish("CONF_B", x) for x in b])
        ta.start(), tb.start()
        ta.join(), tb.join()
        self.sent += [("CONF_A", x) for x in a] + [("CONF_B", x) for x in b]
        take(len(self.sent))
        self.assertEqual([d for c, d in got if c == "CONF_A"], a)
        self.assertEqual([d for c, d in got if c == "CONF_B"], b)
        # one sender interleaving two messages' fragments: c forwards, e backwards
        c, e = rnd.randbytes(400_000), rnd.randbytes(300_000)
        sc, se = lib.hdrac_udpm_take_seq(tx1.s), lib.hdrac_udpm_take_seq(tx1.s)
        nc, ne = lib.hdrac_udpm_datagram_count(6, len(c)), lib.hdrac_udpm_datagram_count(6, len(e))
        self.assertEqual((nc, ne), (7, 5))
        for k in range(nc):
            self.assertEqual(lib.hdrac_udpm_send_datagram(tx1.s, sc, b"CONF_C", c, len(c), k), 1)
            if k < ne:
                self.assertEqual(lib.hdrac_udpm_send_datagram(tx1.s, se, b"CONF_E", e, len(e), ne - 1 - k), 1)
        self.sent += [("CONF_E", e), ("CONF_C", c)]
        take(len(self.sent))
        self.assertEqual(sorted(got), sorted(self.sent))
        self.assertEqual(len(got), len(self.sent))
        print(f"udpm sender: {len(got)} messages heard by LCM's receiver, identical to what was sent", file=sys.stderr)
        tx1.close()
        tx2.close()


if __name__ == "__main__":
    unittest.main()
