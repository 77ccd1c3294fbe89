// What every fuzz target shares: bad input must end in smnet::Error (InputError, OptionsError) and nothing
// else, so any other exception escapes to libFuzzer and counts as a crash, as do ASan and UBSan reports.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "common/error.h"

namespace smnet::fuzz {

inline std::string AsString(const uint8_t* data, size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

// Runs `parse`, taking smnet::Error as the expected answer to bad input.
template <typename Parse>
void ExpectOnlySmnetErrors(Parse&& parse) {
  try {
    parse();
  } catch (const Error&) {
  }
}

}  // namespace smnet::fuzz
