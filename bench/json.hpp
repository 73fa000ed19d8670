// The bench report's JSON, built in order through nlohmann::ordered_json: keys in insertion order, numbers
// in full precision (nlohmann's shortest round-trip form), non-finite numbers written as null (JSON has no
// NaN). The builder interface (begin/end, kv) lets a section that throws half-way close what it opened.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace hdrac::bench {

class Json {
 public:
  using Value = nlohmann::ordered_json;

  Json& begin_object(const char* key = nullptr) { return open(key, Value::object()); }
  Json& end_object() { return close(); }
  Json& begin_array(const char* key = nullptr) { return open(key, Value::array()); }
  Json& end_array() { return close(); }

  Json& kv(const char* key, double v) { return put(key, v); }
  Json& kv(const char* key, int64_t v) { return put(key, v); }
  Json& kv(const char* key, int v) { return put(key, int64_t(v)); }
  Json& kv(const char* key, long long v) { return put(key, int64_t(v)); }
  Json& kv(const char* key, bool v) { return put(key, v); }
  Json& kv(const char* key, const std::string& v) { return put(key, v); }
  Json& kv(const char* key, const char* v) { return put(key, std::string(v ? v : "")); }
  Json& null(const char* key) { return put(key, nullptr); }
  Json& value(double v) { return put(nullptr, v); }
  Json& value(const std::string& v) { return put(nullptr, v); }

  std::string text() const { return root_.dump(2) + "\n"; }
  // Open levels; close_to(d) closes levels until d remain (a section that threw half-way stays valid JSON).
  int depth() const { return int(stack_.size()); }
  void close_to(int d) {
    while (int(stack_.size()) > d) close();
  }

 private:
  Value root_;
  std::vector<Value*> stack_;  // the open containers; only the innermost grows, so none of them moves

  Value& slot(const char* key) {
    if (stack_.empty()) return root_;
    Value& top = *stack_.back();
    if (top.is_array()) {
      top.push_back(nullptr);
      return top.back();
    }
    return top[key ? key : ""];
  }
  Json& put(const char* key, Value v) {
    slot(key) = std::move(v);
    return *this;
  }
  Json& open(const char* key, Value empty) {
    Value& v = slot(key);
    v = std::move(empty);
    stack_.push_back(&v);
    return *this;
  }
  Json& close() {
    stack_.pop_back();
    return *this;
  }
};

}  // namespace hdrac::bench
