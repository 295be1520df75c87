#pragma once
// Hashes for saved states (docs/RELIABILITY.md, "State format"): XXH64 (Yann Collet's
// xxHash, 64-bit variant, seed 0) over a canonical byte image. XXH64 rather than FNV-1a:
// a state holds megabytes of history, and XXH64 reads 32 bytes per round in four
// independent lanes (~10 GB/s) where byte-wise FNV-1a is bound by one multiply per byte
// (~1 GB/s), which would make save/restore several times slower than the copy itself.
// Any single changed byte changes the hash (every round is a bijection of its lane).
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

namespace halfjoint {

// XXH64 of n bytes with the given seed (reference: github.com/Cyan4973/xxHash, xxhash.h).
std::uint64_t xxh64(const void* data, std::size_t n, std::uint64_t seed = 0);

// A canonical byte image for fingerprints: fixed-width little-endian values and
// length-prefixed strings, so that two different inputs cannot produce the same bytes
// ("ab" + "c" vs "a" + "bc"). Doubles go in bit for bit: -0.0 and 0.0 differ, as they may
// in the results.
class CanonicalImage {
 public:
  void u64(std::uint64_t v) { bytes_.append(reinterpret_cast<const char*>(&v), sizeof v); }
  void i64(std::int64_t v) { u64(static_cast<std::uint64_t>(v)); }
  void f64(double v) {
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    u64(bits);
  }
  void str(const std::string& s) {
    u64(s.size());
    bytes_.append(s);
  }
  // A tag naming the next group of fields (skeleton, options, ...): an image of one
  // group can never be read as another's.
  void tag(const char* name) { str(name); }
  std::uint64_t hash() const { return xxh64(bytes_.data(), bytes_.size()); }
  const std::string& bytes() const { return bytes_; }

 private:
  std::string bytes_;
};

static_assert(sizeof(double) == 8, "the state format stores IEEE-754 binary64");

}  // namespace halfjoint
