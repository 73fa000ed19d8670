"""Receives LCM traffic from a udpm:// group on a socket of its own, for the tools that listen on the bus
(the launcher, the live view, the fault injector).

LCM's Python receive (lcm.LCM.handle) trusts the datagrams it parses: LCM 1.5.3 turns an "LC02" datagram
of 8 bytes or less into a message of about 4 GiB, and random LC02/LC03 headers on the group crash the
process inside lcm._lcm (docs/reliability.md). This receiver parses both forms itself and rejects, and
counts, everything that does not add up: a short or unknown header, a channel that is not NUL-terminated
text of at most 63 bytes, a fragment whose offset, size or number does not fit its message, a message
larger than max_message. Sending stays with LCM.

The wire format (LCM's udpm provider): a short message is "LC02", a 32-bit sequence number, the channel and
a NUL, then the payload. A fragment is "LC03", the message's sequence number, its size, this fragment's
offset (32 bits each), its number and the number of fragments (16 bits each); fragment 0 carries the channel
and a NUL before its data. Integers are big-endian.
"""
import re
import socket
import struct
import urllib.parse

# What a generated decoder raises on a payload it cannot read: a fingerprint not its own (ValueError), bytes too
# few for its fields or a count no format can hold (struct.error).
DECODE_ERRORS = (ValueError, struct.error)

SHORT_MAGIC = b"LC02"
FRAGMENT_MAGIC = b"LC03"
FRAGMENT_HEADER = struct.Struct(">4sIIIHH")
MAX_CHANNEL = 63
DEFAULT_URL = "udpm://239.255.76.67:7667?ttl=0"
_CHANNEL_OK = re.compile(rb"[\x21-\x7e]{1,%d}" % MAX_CHANNEL)  # printable ASCII, no space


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


class _Partial:
    __slots__ = ("seqno", "size", "count", "channel", "data", "have", "received")

    def __init__(self, seqno, size, count):
        self.seqno, self.size, self.count = seqno, size, count
        self.received = 0
        self.channel = None
        self.data = bytearray(size)
        self.have = set()


class Counters:
    __slots__ = ("datagrams", "messages", "rejected", "fragments_dropped", "filtered")

    def __init__(self):
        self.datagrams = self.messages = self.rejected = self.fragments_dropped = self.filtered = 0

    def as_dict(self):
        return {k: getattr(self, k) for k in self.__slots__}


class BusReceiver:
    """A non-blocking socket joined to the URL's group. receive(handler) calls handler(channel, payload) for
    every complete message waiting whose channel `accept` takes (a compiled regex, matched in full, or a
    set of names; None: every channel), and returns how many it delivered. fileno() for select/poll."""

    def __init__(self, url, accept=None, rcvbuf=None, max_message=4 << 20, max_senders=64):
        group, port, url_rbuf = parse_url(url)
        self.port = port
        self.max_message, self.max_senders = max_message, max_senders
        if accept is None or hasattr(accept, "fullmatch"):
            self._accept = accept.fullmatch if accept is not None else (lambda _c: True)
        else:
            names = frozenset(accept)
            self._accept = names.__contains__
        self.counters = Counters()
        self._partial = {}  # sender address -> _Partial (LCM sends one fragmented message at a time)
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
            raise

    def fileno(self):
        return self.sock.fileno()

    def close(self):
        self.sock.close()

    def __enter__(self):
        return self

    def __exit__(self, *_exc):
        self.close()

    def receive(self, handler, limit=None):
        """Handles the datagrams waiting (at most `limit` of them when given); returns the messages delivered."""
        delivered = 0
        n = 0
        while limit is None or n < limit:
            try:
                d, sender = self.sock.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                break
            n += 1
            self.counters.datagrams += 1
            msg = self.parse(d, sender)
            if msg is None:
                continue
            channel, payload = msg
            if not self._accept(channel):
                self.counters.filtered += 1
                continue
            self.counters.messages += 1
            delivered += 1
            handler(channel, payload)
        return delivered

    def _channel(self, d, start):
        """(channel, index after its NUL) or None."""
        nul = d.find(b"\0", start, start + MAX_CHANNEL + 1)
        if nul < 0 or _CHANNEL_OK.fullmatch(d, start, nul) is None:
            return None
        return d[start:nul].decode("ascii"), nul + 1

    def parse(self, d, sender):
        """A complete (channel, payload) from one datagram, or None (rejected, or a fragment of a message
        not yet complete)."""
        magic = d[:4]
        if magic == SHORT_MAGIC and len(d) >= 9:
            ch = self._channel(d, 8)
            if ch is None:
                self.counters.rejected += 1
                return None
            return ch[0], bytes(d[ch[1]:])
        if magic == FRAGMENT_MAGIC and len(d) >= FRAGMENT_HEADER.size:
            return self._fragment(d, sender)
        self.counters.rejected += 1
        return None

    def _fragment(self, d, sender):
        _, seqno, size, offset, number, count = FRAGMENT_HEADER.unpack_from(d)
        start = FRAGMENT_HEADER.size
        if not (0 < size <= self.max_message and 0 < count and number < count and count <= size):
            self.counters.rejected += 1
            return None
        p = self._partial.get(sender)
        if p is not None and (p.seqno != seqno or p.size != size or p.count != count):
            self.counters.fragments_dropped += len(p.have)  # a newer message replaces an incomplete one
            p = None
            del self._partial[sender]
        channel = None
        if number == 0:
            ch = self._channel(d, start)
            if ch is None:
                self.counters.rejected += 1
                return None
            channel, start = ch
        data = d[start:]
        if offset > size or len(data) > size - offset or number in (p.have if p else ()):
            self.counters.rejected += 1
            return None
        if p is None:
            if len(self._partial) >= self.max_senders:
                oldest = next(iter(self._partial))
                self.counters.fragments_dropped += len(self._partial.pop(oldest).have)
            p = self._partial[sender] = _Partial(seqno, size, count)
        if channel is not None:
            p.channel = channel
        p.data[offset:offset + len(data)] = data
        p.have.add(number)
        p.received += len(data)
        if len(p.have) < count:
            return None
        del self._partial[sender]
        if p.channel is None or p.received != size:
            self.counters.rejected += 1
            return None
        return p.channel, bytes(p.data)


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
