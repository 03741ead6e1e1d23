// What every target does with the expected answer to bad bytes (a clear error): nothing, or print
// it when ASPARAGUS_FUZZ_VERBOSE is set, to see why a seed is refused.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <exception>

namespace asparagus::fuzz {

inline void Refused(const char* reason) {
  static const bool verbose = std::getenv("ASPARAGUS_FUZZ_VERBOSE") != nullptr;
  if (verbose) std::fprintf(stderr, "refused: %s\n", reason);
}
inline void Refused(const std::exception& e) { Refused(e.what()); }

}  // namespace asparagus::fuzz
