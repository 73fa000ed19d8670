// Splitting one libFuzzer input into the pieces a harness feeds, and the check that ends the run when a
// property fails (libFuzzer saves the input that made it fail as a crash).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>

namespace hdrac::fuzz {

// Records of the form [tag: 1 byte][length: 2 bytes, big-endian][length bytes]; a length beyond the end of
// the input takes what is left. The corpus files of the record-based harnesses are written so
// (tests/fuzz/make_corpus.py).
class Records {
 public:
  Records(const uint8_t* d, size_t n) : p_(d), n_(n) {}
  bool byte(uint8_t& b) {
    if (n_ == 0) return false;
    b = *p_++;
    --n_;
    return true;
  }
  // The next record; false at the end of the input.
  bool next(uint8_t& tag, const uint8_t*& data, int& size) {
    if (n_ < 3) return false;
    tag = p_[0];
    size_t len = size_t(p_[1]) << 8 | p_[2];
    p_ += 3;
    n_ -= 3;
    if (len > n_) len = n_;
    data = p_;
    size = int(len);
    p_ += len;
    n_ -= len;
    return true;
  }

 private:
  const uint8_t* p_;
  size_t n_;
};

[[noreturn]] inline void property_failed(const char* file, int line, const char* what) {
  std::fprintf(stderr, "%s:%d: property failed: %s\n", file, line, what);
  std::abort();
}

}  // namespace hdrac::fuzz

#define FUZZ_CHECK(cond) ((cond) ? (void)0 : ::hdrac::fuzz::property_failed(__FILE__, __LINE__, #cond))
