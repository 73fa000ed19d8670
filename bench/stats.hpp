// Order statistics of a sample of durations (ns) and their JSON form.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "json.hpp"

namespace hdrac::bench {

struct Summary {
  int64_t n = 0;
  double p50 = 0, p90 = 0, p99 = 0, p999 = 0, max = 0, min = 0, mean = 0;  // same unit as the sample
};

// Nearest-rank percentiles; sorts a copy.
template <class T>
Summary summarize(std::vector<T> v) {
  Summary s;
  s.n = int64_t(v.size());
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto at = [&](double p) {
    size_t i = size_t(p * double(v.size()));
    if (i >= v.size()) i = v.size() - 1;
    return double(v[i]);
  };
  s.p50 = at(0.50);
  s.p90 = at(0.90);
  s.p99 = at(0.99);
  s.p999 = at(0.999);
  s.min = double(v.front());
  s.max = double(v.back());
  double sum = 0;
  for (const T& x : v) sum += double(x);
  s.mean = sum / double(v.size());
  return s;
}

// Writes {"n":..,"p50_us":..,...}: a summary of ns values in microseconds.
inline void write_us(Json& j, const char* key, const Summary& s) {
  j.begin_object(key)
      .kv("n", s.n)
      .kv("p50_us", s.p50 / 1e3)
      .kv("p90_us", s.p90 / 1e3)
      .kv("p99_us", s.p99 / 1e3)
      .kv("p999_us", s.p999 / 1e3)
      .kv("max_us", s.max / 1e3)
      .kv("min_us", s.min / 1e3)
      .kv("mean_us", s.mean / 1e3)
      .end_object();
}

// a / b; NaN (JSON null) when b is not positive.
inline double ratio(double a, double b) { return b > 0 ? a / b : std::nan(""); }

// {"p50":..,"p99":..,"max":..} of a/b.
inline void write_ratios(Json& j, const char* key, const Summary& a, const Summary& b) {
  j.begin_object(key)
      .kv("p50", ratio(a.p50, b.p50))
      .kv("p99", ratio(a.p99, b.p99))
      .kv("max", ratio(a.max, b.max))
      .end_object();
}

}  // namespace hdrac::bench
