"""Many LCM messages of one type and one layout as MCAP Message records at once, by libhdrac_jsonrows (C++,
tools/jsonrows/): the JSON text Python's json.dumps gives each message's decoded fields (as export.message_json),
byte for byte, at a small fraction of its time. available() is False when the library is not built; the export
then renders in Python."""
import ctypes
import os

import numpy as np

from .paths import build_dir

_KINDS = {"double": 0, "float": 1, "int8_t": 2, "int16_t": 3, "int32_t": 4, "int64_t": 5, "byte": 6,
          "boolean": 7, "string": 8}
_VALUE_CHARS = 26  # the longest value ("-2.2250738585072014e-308", an int64) and its comma
_HEADER = 31       # opcode, record length, channel, sequence, log and publish time


class _Op(ctypes.Structure):
    _fields_ = [("kind", ctypes.c_int32), ("count", ctypes.c_int32), ("offset", ctypes.c_int64),
                ("key_off", ctypes.c_int64), ("key_len", ctypes.c_int64), ("width", ctypes.c_int64)]


_lib = None


def _library():
    global _lib
    if _lib is None:
        path = os.path.join(build_dir(), "lib", "libhdrac_jsonrows.so")
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            lib = False
        else:
            f = lib.hdrac_json_records
            f.restype = ctypes.c_int64
            f.argtypes = [ctypes.c_void_p, ctypes.c_int64, ctypes.c_int64, ctypes.c_void_p, ctypes.c_int64,
                          ctypes.c_char_p, ctypes.c_uint16, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                          ctypes.c_void_p, ctypes.c_void_p]
        _lib = lib
    return _lib


def available():
    return bool(_library())


class Program:
    """How to render messages of cls laid out as dtype (logread._layout): one op per field, in field order."""

    def __init__(self, cls, dtype):
        ops, keys, self.row_bound = [], b"", _HEADER + 1
        self.strings, self.counted = [], []   # (field, width); (count field, array field, length)
        for i, (field, typename, dims) in enumerate(zip(cls.__slots__, cls.__typenames__, cls.__dimensions__)):
            key = ("{" if i == 0 else ",").encode() + b'"' + field.encode() + b'":'
            if typename == "string":
                width = dtype[field].itemsize
                op = (8, -1, dtype.fields["_len_" + field][1], width)
                self.strings.append((field, width))
                self.row_bound += 6 * width + 2
            else:
                sub = dtype[field].shape
                count = sub[0] if sub else -1
                op = (_KINDS[typename], count, dtype.fields[field][1], 0)
                self.row_bound += _VALUE_CHARS * max(count, 1) + 2
                if dims is not None and isinstance(dims[0], str):
                    self.counted.append((dims[0], count))
            ops.append(_Op(op[0], op[1], op[2], len(keys), len(key), op[3]))
            keys += key
            self.row_bound += len(key)
        self.ops = (_Op * len(ops))(*ops)
        self.keys = keys
        self.dtype = dtype
        self.fingerprint = np.frombuffer(cls._get_packed_fingerprint(), dtype="V8")[0]

    def fits(self, rows):
        """Which rows of the layout's structured array the layout describes truly (the fingerprint, every
        string's length, every counted array's count)."""
        ok = rows["_fingerprint"] == self.fingerprint
        for field, width in self.strings:
            ok &= rows["_len_" + field] == width
        for count_field, length in self.counted:
            ok &= rows[count_field] == length
        return ok

    def records(self, rows, channel_id, seq, time_ns):
        """(buffer, ends, left): the rows' Message records back to back in buffer (row i's ends at ends[i]),
        left[i] True for a row left to Python (its record empty)."""
        rows = np.ascontiguousarray(rows)
        n = len(rows)
        seq = np.ascontiguousarray(seq, dtype=np.uint32)
        time_ns = np.ascontiguousarray(time_ns, dtype=np.uint64)
        out = np.empty(max(1, n * self.row_bound), np.uint8)
        ends = np.empty(n, np.int64)
        left = np.zeros(n, np.uint8)
        used = _library().hdrac_json_records(
            rows.ctypes.data, n, self.dtype.itemsize, ctypes.addressof(self.ops), len(self.ops), self.keys,
            channel_id, seq.ctypes.data, time_ns.ctypes.data, out.ctypes.data, ends.ctypes.data, left.ctypes.data)
        return out[:used], ends, left.astype(bool)
