// Error types and invariant checks shared by every layer.
#pragma once

#include <stdexcept>
#include <string>

namespace smnet {

// Base of every error smnet reports on purpose; what() is a message a user can act on.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// Bad data from outside the process: a file, a DDS sample, a buffer.
class InputError : public Error {
 public:
  using Error::Error;
};

// A configuration value or key that is not allowed; the message names the field.
class OptionsError : public Error {
 public:
  using Error::Error;
};

namespace internal {
[[noreturn]] void CheckFailed(const char* file, int line, const char* condition, const std::string& message);
}  // namespace internal

}  // namespace smnet

// Aborts with file, line and condition when an internal invariant does not hold.
#define SMNET_CHECK(condition)                                                      \
  do {                                                                              \
    if (!(condition)) ::smnet::internal::CheckFailed(__FILE__, __LINE__, #condition, ""); \
  } while (false)

// As SMNET_CHECK, with a message that says what was expected.
#define SMNET_CHECK_MSG(condition, message)                                                \
  do {                                                                                     \
    if (!(condition)) ::smnet::internal::CheckFailed(__FILE__, __LINE__, #condition, (message)); \
  } while (false)
