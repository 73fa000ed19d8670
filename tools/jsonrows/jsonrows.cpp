// The JSON text of LCM messages laid out alike (one numpy layout of the export's), each as an MCAP Message
// record, with the bytes Python's json.dumps(..., separators=(",", ":")) gives the message's decoded fields:
// floats as repr() spells them, non-finite ones as null, booleans true/false, strings escaped as with
// ensure_ascii. A row whose string holds a byte above 0x7f is left to Python (its fallback flag set).
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace {

enum Kind : int32_t { F64, F32, I8, I16, I32, I64, U8, BOOL, STRING };

struct Op {
    int32_t kind;
    int32_t count;   // -1: a scalar; else an array of that many
    int64_t offset;  // in the row; a string's is that of its u32 length, its bytes follow
    int64_t key_off; // '{"name":' or ',"name":' in keys
    int64_t key_len;
    int64_t width;   // a string's bytes with its NUL
};

template <typename T> T load_be(const uint8_t* p) {
    T v;
    uint8_t b[sizeof(T)];
    for (size_t i = 0; i < sizeof(T); ++i) b[i] = p[sizeof(T) - 1 - i];
    std::memcpy(&v, b, sizeof(T));
    return v;
}

char* put_int(char* o, int64_t v) { return std::to_chars(o, o + 24, v).ptr; }

// repr(float): the shortest digits that read back as v, in exponent form when the decimal point would fall
// more than 16 places after the first digit or 4 or more before it, else positional with at least ".0".
char* put_double(char* o, double v) {
    if (!std::isfinite(v)) {
        std::memcpy(o, "null", 4);
        return o + 4;
    }
    char tmp[40];
    char* end = std::to_chars(tmp, tmp + sizeof tmp, v, std::chars_format::scientific).ptr;
    const char* p = tmp;
    if (*p == '-') *o++ = *p++;
    char digits[24];
    int nd = 0;
    for (; p < end && *p != 'e'; ++p)
        if (*p != '.') digits[nd++] = *p;
    int exp = 0;
    std::from_chars(p + 1 + (p[1] == '+'), end, exp);
    int decpt = exp + 1;
    if (decpt <= -4 || decpt > 16) {
        *o++ = digits[0];
        if (nd > 1) {
            *o++ = '.';
            std::memcpy(o, digits + 1, nd - 1);
            o += nd - 1;
        }
        *o++ = 'e';
        *o++ = exp < 0 ? '-' : '+';
        int a = exp < 0 ? -exp : exp;
        if (a < 10) *o++ = '0';
        return std::to_chars(o, o + 4, a).ptr;
    }
    if (decpt <= 0) {
        *o++ = '0';
        *o++ = '.';
        for (int i = 0; i < -decpt; ++i) *o++ = '0';
        std::memcpy(o, digits, nd);
        return o + nd;
    }
    if (decpt >= nd) {
        std::memcpy(o, digits, nd);
        o += nd;
        for (int i = nd; i < decpt; ++i) *o++ = '0';
        *o++ = '.';
        *o++ = '0';
        return o;
    }
    std::memcpy(o, digits, decpt);
    o += decpt;
    *o++ = '.';
    std::memcpy(o, digits + decpt, nd - decpt);
    return o + (nd - decpt);
}

// false: a byte above 0x7f (Python decodes UTF-8 with replacement first; left to it)
bool put_string(char*& o, const uint8_t* s, int64_t n) {
    static const char hex[] = "0123456789abcdef";
    *o++ = '"';
    for (int64_t i = 0; i < n; ++i) {
        uint8_t c = s[i];
        if (c > 0x7f) return false;
        switch (c) {
        case '"': *o++ = '\\'; *o++ = '"'; break;
        case '\\': *o++ = '\\'; *o++ = '\\'; break;
        case '\n': *o++ = '\\'; *o++ = 'n'; break;
        case '\r': *o++ = '\\'; *o++ = 'r'; break;
        case '\t': *o++ = '\\'; *o++ = 't'; break;
        case '\b': *o++ = '\\'; *o++ = 'b'; break;
        case '\f': *o++ = '\\'; *o++ = 'f'; break;
        default:
            if (c < 0x20 || c == 0x7f) {
                std::memcpy(o, "\\u00", 4);
                o[4] = hex[c >> 4];
                o[5] = hex[c & 15];
                o += 6;
            } else {
                *o++ = char(c);
            }
        }
    }
    *o++ = '"';
    return true;
}

char* put_value(char* o, int32_t kind, const uint8_t* p) {
    switch (kind) {
    case F64: return put_double(o, load_be<double>(p));
    case F32: return put_double(o, double(load_be<float>(p)));
    case I8: return put_int(o, int8_t(p[0]));
    case I16: return put_int(o, load_be<int16_t>(p));
    case I32: return put_int(o, load_be<int32_t>(p));
    case I64: return put_int(o, load_be<int64_t>(p));
    case U8: return put_int(o, p[0]);
    default:
        if (p[0]) {
            std::memcpy(o, "true", 4);
            return o + 4;
        }
        std::memcpy(o, "false", 5);
        return o + 5;
    }
}

const int64_t SIZE[] = {8, 4, 1, 2, 4, 8, 1, 1, 0};

void put_le(char* o, uint64_t v, int n) {
    for (int i = 0; i < n; ++i) o[i] = char((v >> (8 * i)) & 0xff);
}

}  // namespace

extern "C" {

// Renders nrows rows of row_size bytes as MCAP Message records of channel_id with the given sequences and
// times (ns) into out, which must hold them (the caller's bound). ends[i]: the end of row i's record in out;
// fallback[i] = 1 when row i was left out. Returns the bytes written.
int64_t hdrac_json_records(const uint8_t* rows, int64_t nrows, int64_t row_size, const Op* ops, int64_t nops,
                           const char* keys, uint16_t channel_id, const uint32_t* seq, const uint64_t* time_ns,
                           char* out, int64_t* ends, uint8_t* fallback) {
    char* o = out;
    for (int64_t r = 0; r < nrows; ++r) {
        const uint8_t* row = rows + r * row_size;
        char* start = o;
        o[0] = 0x05;  // the Message opcode; its length follows, then the header fields
        put_le(o + 9, channel_id, 2);
        put_le(o + 11, seq[r], 4);
        put_le(o + 15, time_ns[r], 8);
        put_le(o + 23, time_ns[r], 8);
        o += 31;
        bool ok = true;
        for (int64_t k = 0; k < nops && ok; ++k) {
            const Op& op = ops[k];
            std::memcpy(o, keys + op.key_off, op.key_len);
            o += op.key_len;
            const uint8_t* p = row + op.offset;
            if (op.kind == STRING) {
                ok = put_string(o, p + 4, op.width - 1);
            } else if (op.count < 0) {
                o = put_value(o, op.kind, p);
            } else {
                *o++ = '[';
                for (int32_t i = 0; i < op.count; ++i) {
                    if (i) *o++ = ',';
                    o = put_value(o, op.kind, p + i * SIZE[op.kind]);
                }
                *o++ = ']';
            }
        }
        *o++ = '}';
        fallback[r] = !ok;
        if (!ok) o = start;
        else put_le(start + 1, uint64_t(o - start - 9), 8);
        ends[r] = o - out;
    }
    return o - out;
}

}
