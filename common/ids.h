// Typed identifiers: an environment, a tour of it, and an object that persists across tours.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <utility>

namespace smnet {

// A name given by a user that is safe as a file name and a DDS key: 1-64 characters of
// [A-Za-z0-9_.-], not starting with '.'.
bool IsValidName(const std::string& name);

// Throws InputError naming `what` when `name` is not IsValidName().
void CheckName(const std::string& name, const char* what);

// A string id whose type says what it names, so an EnvId cannot be passed as a TourId.
template <typename Tag>
class NameId {
 public:
  NameId() = default;
  // Throws InputError when `value` is not a valid name.
  explicit NameId(std::string value) : value_(std::move(value)) { CheckName(value_, Tag::kWhat); }

  const std::string& str() const { return value_; }
  bool empty() const { return value_.empty(); }

  friend bool operator==(const NameId& a, const NameId& b) { return a.value_ == b.value_; }
  friend bool operator!=(const NameId& a, const NameId& b) { return a.value_ != b.value_; }
  friend bool operator<(const NameId& a, const NameId& b) { return a.value_ < b.value_; }

 private:
  std::string value_;
};

// A numeric id whose type says what it names.
template <typename Tag>
class NumericId {
 public:
  constexpr NumericId() = default;
  constexpr explicit NumericId(uint64_t value) : value_(value) {}

  constexpr uint64_t value() const { return value_; }
  constexpr bool valid() const { return value_ != kInvalid; }

  friend constexpr bool operator==(NumericId a, NumericId b) { return a.value_ == b.value_; }
  friend constexpr bool operator!=(NumericId a, NumericId b) { return a.value_ != b.value_; }
  friend constexpr bool operator<(NumericId a, NumericId b) { return a.value_ < b.value_; }

  static constexpr uint64_t kInvalid = 0;

 private:
  uint64_t value_ = kInvalid;
};

struct EnvIdTag {
  static constexpr const char* kWhat = "environment id";
};
struct TourIdTag {
  static constexpr const char* kWhat = "tour id";
};
struct ObjectUidTag {};

// An environment (an apartment, an office), named by the user.
using EnvId = NameId<EnvIdTag>;
// One tour of an environment, named by the user; unique within its environment.
using TourId = NameId<TourIdTag>;
// An object identity that the server keeps across tours; 0 means "not assigned".
using ObjectUid = NumericId<ObjectUidTag>;

}  // namespace smnet

template <typename Tag>
struct std::hash<smnet::NameId<Tag>> {
  size_t operator()(const smnet::NameId<Tag>& id) const { return std::hash<std::string>()(id.str()); }
};

template <typename Tag>
struct std::hash<smnet::NumericId<Tag>> {
  size_t operator()(smnet::NumericId<Tag> id) const { return std::hash<uint64_t>()(id.value()); }
};
