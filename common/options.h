// Loading `XxxOptions` structs from YAML files under configs/, and the checks their Check() uses.
//
// A loader reads each field it knows with Get(); keys it never asked for are errors, so a typo
// in a config file is reported instead of silently ignored. Every error names the file and the key.
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "common/error.h"

namespace smnet {

// One YAML mapping of a config file, being read into an options struct.
class OptionsNode {
 public:
  // Throws OptionsError when the file cannot be read or is not a YAML mapping.
  static OptionsNode LoadFile(const std::string& path);
  // Parses `yaml`; `source` names it in errors (for example a file name).
  static OptionsNode Parse(const std::string& yaml, const std::string& source);

  OptionsNode(const OptionsNode& other);
  OptionsNode& operator=(const OptionsNode& other);
  ~OptionsNode();

  bool Has(const std::string& key) const;
  // The keys of this mapping in file order (does not mark them as asked for).
  std::vector<std::string> Keys() const;
  // The nested mapping under `key`; throws when it is absent or not a mapping.
  OptionsNode Child(const std::string& key) const;

  // Each Get leaves `*value` unchanged when `key` is absent, and throws OptionsError naming
  // the file, the key and the expected type when the value has the wrong type.
  void Get(const std::string& key, bool* value) const;
  void Get(const std::string& key, int* value) const;
  void Get(const std::string& key, int64_t* value) const;
  void Get(const std::string& key, double* value) const;
  void Get(const std::string& key, std::string* value) const;
  void Get(const std::string& key, std::vector<std::string>* value) const;
  void Get(const std::string& key, std::vector<double>* value) const;

  // Throws OptionsError naming the first key of this mapping that no Get(), Has() or Child() asked for.
  void CheckNoUnknownKeys() const;

  // "file.yaml: section.key" for error messages.
  std::string Where(const std::string& key) const;

 private:
  struct Impl;
  explicit OptionsNode(std::shared_ptr<Impl> impl);
  std::shared_ptr<Impl> impl_;
};

// Reads `node` into `options` with ReadOptions(node, &options), rejects unknown keys, then runs
// options.Check(); an error from Check() is re-thrown prefixed with the node's location.
template <typename Options>
void LoadOptions(const OptionsNode& node, Options* options) {
  ReadOptions(node, options);
  node.CheckNoUnknownKeys();
  try {
    options->Check();
  } catch (const OptionsError& e) {
    throw OptionsError(node.Where("") + e.what());
  }
}

// Loads the mapping under `section` of the YAML file `path` into `options`.
template <typename Options>
Options LoadOptionsFile(const std::string& path, const std::string& section) {
  Options options;
  LoadOptions(OptionsNode::LoadFile(path).Child(section), &options);
  return options;
}

// Throws OptionsError "Owner.field = value: must be in [lo, hi]" when value is outside [lo, hi].
template <typename T>
void CheckOptionRange(const char* owner, const char* field, T value, T lo, T hi) {
  if (!(value >= lo && value <= hi)) {
    std::ostringstream message;
    message << owner << "." << field << " = " << value << ": must be in [" << lo << ", " << hi << "]";
    throw OptionsError(message.str());
  }
}

// Throws OptionsError "Owner.field = value: must be > 0" unless value is finite and > 0.
template <typename T>
void CheckOptionPositive(const char* owner, const char* field, T value) {
  bool ok = value > T(0);
  if constexpr (std::is_floating_point_v<T>) ok = ok && std::isfinite(value);
  if (!ok) {
    std::ostringstream message;
    message << owner << "." << field << " = " << value << ": must be > 0";
    throw OptionsError(message.str());
  }
}

}  // namespace smnet
