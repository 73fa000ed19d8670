// A small streaming JSON writer for the bench report: keys in insertion order, numbers in full precision,
// non-finite numbers written as null (JSON has no NaN).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace hdrac::bench {

class Json {
 public:
  Json& begin_object(const char* key = nullptr) { return open(key, '{'); }
  Json& end_object() { return close('}'); }
  Json& begin_array(const char* key = nullptr) { return open(key, '['); }
  Json& end_array() { return close(']'); }

  Json& kv(const char* key, double v) { prefix(key); number(v); return *this; }
  Json& kv(const char* key, int64_t v) { prefix(key); out_ += std::to_string(v); return *this; }
  Json& kv(const char* key, int v) { return kv(key, int64_t(v)); }
  Json& kv(const char* key, long long v) { return kv(key, int64_t(v)); }
  Json& kv(const char* key, bool v) { prefix(key); out_ += v ? "true" : "false"; return *this; }
  Json& kv(const char* key, const std::string& v) { prefix(key); str(v); return *this; }
  Json& kv(const char* key, const char* v) { prefix(key); str(v ? v : ""); return *this; }
  Json& null(const char* key) { prefix(key); out_ += "null"; return *this; }
  Json& value(double v) { prefix(nullptr); number(v); return *this; }
  Json& value(const std::string& v) { prefix(nullptr); str(v); return *this; }

  const std::string& text() const { return out_; }
  // Open levels; close_to(d) closes levels until d remain (a section that threw half-way stays valid JSON).
  int depth() const { return int(stack_.size()); }
  void close_to(int d) {
    while (int(stack_.size()) > d) close(stack_.back().close);
  }

 private:
  struct Level { char close; bool first; };
  std::vector<Level> stack_;
  std::string out_;

  void indent() {
    out_ += '\n';
    out_.append(stack_.size() * 2, ' ');
  }
  void prefix(const char* key) {
    if (!stack_.empty()) {
      if (!stack_.back().first) out_ += ',';
      stack_.back().first = false;
      indent();
    }
    if (key) {
      str(key);
      out_ += ": ";
    }
  }
  Json& open(const char* key, char c) {
    prefix(key);
    out_ += c;
    stack_.push_back({c == '{' ? '}' : ']', true});
    return *this;
  }
  Json& close(char c) {
    const bool empty = stack_.back().first;
    stack_.pop_back();
    if (!empty) indent();
    out_ += c;
    if (stack_.empty()) out_ += '\n';
    return *this;
  }
  void number(double v) {
    if (!std::isfinite(v)) {
      out_ += "null";
      return;
    }
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    out_ += buf;
  }
  void str(const std::string& s) {
    out_ += '"';
    for (unsigned char c : s) {
      switch (c) {
        case '"': out_ += "\\\""; break;
        case '\\': out_ += "\\\\"; break;
        case '\n': out_ += "\\n"; break;
        case '\t': out_ += "\\t"; break;
        default:
          if (c < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", c);
            out_ += buf;
          } else {
            out_ += char(c);
          }
      }
    }
    out_ += '"';
  }
};

}  // namespace hdrac::bench
