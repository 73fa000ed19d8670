"""Receives LCM traffic from a udpm:// group on a socket of its own, for the tools that listen on the bus
(the launcher, the live view, the fault injector).

LCM's Python receive (lcm.LCM.handle) trusts the datagrams it parses: LCM 1.5.3 turns an "LC02" datagram
of 8 bytes or less into a message of about 4 GiB, and random LC02/LC03 headers on the group crash the
process inside lcm._lcm (docs/reliability.md). This receiver reads the socket itself and hands every
datagram to libhdrac_udpm_c (runtime/include/hdrac/runtime/udpm_c.h): the parser and reassembler of the
daemons and hdrac-logger, so the tools complete exactly the messages they complete, and reject and count
exactly what they reject. Sending stays with LCM.

The wire format's constants (SHORT_MAGIC, FRAGMENT_MAGIC, FRAGMENT_HEADER, MAX_CHANNEL, SLOTS,
SLOTS_PER_SENDER) come from the library too (runtime/include/hdrac/runtime/udpm_wire.hpp); reading one
loads it. Without the library built, BusReceiver and those constants raise ToolError naming the target.
"""
import ctypes
import os
import socket
import struct
import urllib.parse

from .paths import ToolError, build_dir

# What a generated decoder raises on a payload it cannot read: a fingerprint not its own (ValueError), bytes too
# few for its fields or a count no format can hold (struct.error).
DECODE_ERRORS = (ValueError, struct.error)

DEFAULT_URL = "udpm://239.255.76.67:7667?ttl=0"
LIBRARY = "libhdrac_udpm_c.so"
TARGET = "hdrac_udpm_c"


class _Wire(ctypes.Structure):
    _fields_ = [(name, ctypes.c_int32) for name in ("wire_bytes", "counters_bytes", "message_bytes")] + \
               [(name, ctypes.c_uint32) for name in ("magic_short", "magic_fragment")] + \
               [(name, ctypes.c_int32) for name in ("magic_at", "seq_at", "short_header", "size_at", "offset_at",
                                                    "number_at", "count_at", "fragment_header", "max_channel",
                                                    "max_datagram", "slots", "slots_per_sender")]


_COUNTERS = ("datagrams", "messages", "malformed", "oversize", "fragments_lost", "fragments_dropped", "duplicates",
             "evicted")


class _Counters(ctypes.Structure):
    _fields_ = [(name, ctypes.c_int64) for name in _COUNTERS]


class _Message(ctypes.Structure):
    _fields_ = [("channel", ctypes.c_void_p), ("data", ctypes.c_void_p), ("channel_len", ctypes.c_int32),
                ("size", ctypes.c_int32), ("channel_at", ctypes.c_int32), ("data_at", ctypes.c_int32)]


_lib = None
_wire = None


def library_path():
    return os.path.join(build_dir(), "lib", LIBRARY)


def _library():
    global _lib, _wire
    if _lib is not None:
        return _lib
    path = library_path()
    try:
        lib = ctypes.CDLL(path)
    except OSError as e:
        raise ToolError(f"{path} is not loadable ({e}); the tools' bus receive needs it: build it with "
                        f"ninja -C {build_dir()} {TARGET} (or make build), or set HDRAC_BUILD_DIR") from None
    lib.hdrac_udpm_wire.argtypes = [ctypes.POINTER(_Wire)]
    lib.hdrac_udpm_wire.restype = None
    lib.hdrac_udpm_new.argtypes = [ctypes.c_int32]
    lib.hdrac_udpm_new.restype = ctypes.c_void_p
    lib.hdrac_udpm_free.argtypes = [ctypes.c_void_p]
    lib.hdrac_udpm_free.restype = None
    # called once per datagram: no argtypes (their conversion doubles the call's cost); every argument is
    # a ctypes object, bytes or a small int (receive() and parse() below)
    lib.hdrac_udpm_feed.restype = ctypes.c_int32
    lib.hdrac_udpm_counters.argtypes = [ctypes.c_void_p, ctypes.POINTER(_Counters)]
    lib.hdrac_udpm_counters.restype = None
    w = _Wire()
    lib.hdrac_udpm_wire(ctypes.byref(w))
    theirs = (w.wire_bytes, w.counters_bytes, w.message_bytes)
    ours = (ctypes.sizeof(_Wire), ctypes.sizeof(_Counters), ctypes.sizeof(_Message))
    if theirs != ours:
        raise ToolError(f"{path} does not match tools/hdrac_tools/busrecv.py (struct sizes {theirs}, expected "
                        f"{ours}): rebuild it with ninja -C {build_dir()} {TARGET}")
    _lib, _wire = lib, w
    return lib


def wire():
    """The wire format and reassembly constants as the C++ side has them (a _Wire)."""
    _library()
    return _wire


def _fragment_header(w):
    """The LC03 header as a struct.Struct: the magic as 4 bytes, then the fields in the order of their offsets."""
    fields = sorted([(w.seq_at, 4), (w.size_at, 4), (w.offset_at, 4), (w.number_at, 2), (w.count_at, 2)])
    fmt, at = ">4s", w.magic_at + 4
    for offset, width in fields:
        if offset != at:
            raise ToolError(f"{library_path()}: the fragment header has a gap at byte {at}")
        fmt += "I" if width == 4 else "H"
        at += width
    if at != w.fragment_header:
        raise ToolError(f"{library_path()}: the fragment header is {w.fragment_header} bytes, its fields {at}")
    return struct.Struct(fmt)


_CONSTANTS = {
    "SHORT_MAGIC": lambda w: struct.pack(">I", w.magic_short),
    "FRAGMENT_MAGIC": lambda w: struct.pack(">I", w.magic_fragment),
    "FRAGMENT_HEADER": _fragment_header,
    "SHORT_HEADER": lambda w: w.short_header,
    "MAX_CHANNEL": lambda w: w.max_channel,
    "SLOTS": lambda w: w.slots,
    "SLOTS_PER_SENDER": lambda w: w.slots_per_sender,
}


def __getattr__(name):
    make = _CONSTANTS.get(name)
    if make is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = make(wire())
    globals()[name] = value
    return value


def parse_url(url):
    """(group, port, recv_buf_size or None) of a udpm:// URL; ValueError for any other."""
    u = urllib.parse.urlsplit(url or DEFAULT_URL)
    if u.scheme != "udpm":
        raise ValueError(f"{url}: only udpm:// URLs can be listened to")
    host_port = u.netloc or u.path.split("?")[0]
    group, _, port = host_port.partition(":")
    q = urllib.parse.parse_qs(u.query)
    rbuf = int(q["recv_buf_size"][0]) if "recv_buf_size" in q else None
    socket.inet_aton(group)
    return group, int(port) if port else 7667, rbuf


class Counters:
    """datagrams read; messages delivered; rejected: datagrams not taken (malformed, oversize or a repeated
    fragment); fragments_dropped: the fragments of partial messages given up; filtered: complete messages on
    a channel not accepted. The reassembler's own counts beside them (malformed, oversize, duplicates,
    fragments_lost: partial messages given up, evicted: of those, the ones whose slot another message took)."""
    __slots__ = ("datagrams", "messages", "rejected", "fragments_dropped", "filtered", "malformed", "oversize",
                 "duplicates", "fragments_lost", "evicted")

    def __init__(self):
        for k in self.__slots__:
            setattr(self, k, 0)

    def as_dict(self):
        return {k: getattr(self, k) for k in self.__slots__}


class BusReceiver:
    """A non-blocking socket joined to the URL's group. receive(handler) calls handler(channel, payload) for
    every complete message waiting whose channel `accept` takes (a compiled regex, matched in full, or a
    set of names; None: every channel), and returns how many it delivered. fileno() for select/poll."""

    def __init__(self, url, accept=None, rcvbuf=None, max_message=4 << 20):
        group, port, url_rbuf = parse_url(url)
        self.port = port
        self.max_message = max_message
        lib = _library()
        if accept is None or hasattr(accept, "fullmatch"):
            self._accept = accept.fullmatch if accept is not None else (lambda _c: True)
        else:
            names = frozenset(accept)
            self._accept = names.__contains__
        self._counters = Counters()
        self._c = _Counters()
        self._msg = _Message()
        self._out = ctypes.pointer(self._msg)
        self._senders = {}  # (host, port) -> c_int64(address << 16 | port)
        self._names = {}    # channel bytes -> str
        rx = lib.hdrac_udpm_new(int(max_message))
        if not rx:
            raise ToolError(f"cannot allocate the reassembly of messages up to {max_message} bytes")
        self._rx = ctypes.c_void_p(rx)
        self._feed = lib.hdrac_udpm_feed
        self._max_datagram = wire().max_datagram
        self._lib = lib
        s = self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            want = rcvbuf or url_rbuf
            if want:
                s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, int(want))
            s.bind(("", port))
            s.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, socket.inet_aton(group) + socket.inet_aton("0.0.0.0"))
            s.setblocking(False)
        except OSError:
            s.close()
            self._free()
            raise

    @property
    def counters(self):
        """The counts so far (Counters); after close(), the counts at the close."""
        if self._rx is not None:
            self._lib.hdrac_udpm_counters(self._rx, ctypes.byref(self._c))
        c, k = self._counters, self._c
        c.malformed, c.oversize, c.duplicates = k.malformed, k.oversize, k.duplicates
        c.fragments_lost, c.fragments_dropped, c.evicted = k.fragments_lost, k.fragments_dropped, k.evicted
        c.rejected = k.malformed + k.oversize + k.duplicates
        return c

    def fileno(self):
        return self.sock.fileno()

    def _free(self):
        if self._rx is not None:
            self._lib.hdrac_udpm_free(self._rx)
            self._rx = None

    def close(self):
        self.sock.close()
        _ = self.counters  # refreshed once more: the last counts outlive the close
        self._free()

    def __del__(self):
        if getattr(self, "_rx", None) is not None:
            self._free()

    def __enter__(self):
        return self

    def __exit__(self, *_exc):
        self.close()

    def receive(self, handler, limit=None):
        """Handles the datagrams waiting (at most `limit` of them when given); returns the messages delivered."""
        delivered = 0
        n = 0
        c = self._counters
        while limit is None or n < limit:
            try:
                d, sender = self.sock.recvfrom(self._max_datagram)
            except (BlockingIOError, InterruptedError):
                break
            n += 1
            c.datagrams += 1
            msg = self.parse(d, sender)
            if msg is None:
                continue
            channel, payload = msg
            if not self._accept(channel):
                c.filtered += 1
                continue
            c.messages += 1
            delivered += 1
            handler(channel, payload)
        return delivered

    def parse(self, d, sender):
        """A complete (channel, payload) from one datagram (bytes) from sender (host, port), or None
        (rejected, or a fragment of a message not yet complete)."""
        key = self._senders.get(sender)
        if key is None:
            if len(self._senders) > 4096:
                self._senders.clear()
            host, port = sender
            key = self._senders[sender] = ctypes.c_int64(int.from_bytes(socket.inet_aton(host), "big") << 16 | port)
        if self._feed(self._rx, d, len(d), key, self._out) != 1:
            return None
        m = self._msg
        at = m.channel_at
        if at >= 0:  # a whole message, inside d
            name = d[at:at + m.channel_len]
            payload = d[m.data_at:m.data_at + m.size]
        else:
            name = ctypes.string_at(m.channel, m.channel_len)
            payload = ctypes.string_at(m.data, m.size) if m.size else b""
        channel = self._names.get(name)
        if channel is None:
            if len(self._names) > 4096:
                self._names.clear()
            channel = self._names[name] = name.decode("ascii")
        return channel, payload


class Decoder:
    """Decodes the payloads a tool takes off the bus with their generated types, and counts by channel those
    that do not decode (a foreign type, a truncated or hostile payload) instead of raising."""

    def __init__(self):
        self.undecodable = {}  # channel -> payloads that did not decode

    def decode(self, cls, channel, data):
        """The message, or None (counted) when data is not one of cls."""
        try:
            return cls.decode(data)
        except DECODE_ERRORS:
            self.undecodable[channel] = self.undecodable.get(channel, 0) + 1
            return None

    def summary(self):
        """"N undecodable payloads (CHANNEL n, ...)", or None when every payload decoded."""
        if not self.undecodable:
            return None
        total = sum(self.undecodable.values())
        return f"{total} undecodable payloads (" + ", ".join(
            f"{c} {n}" for c, n in sorted(self.undecodable.items())) + ")"
