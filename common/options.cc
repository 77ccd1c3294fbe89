#include "common/options.h"

#include <set>

#include <yaml-cpp/yaml.h>

namespace smnet {

struct OptionsNode::Impl {
  YAML::Node node;
  std::string source;  // the file name
  std::string path;    // "a.b" of this mapping inside the file; empty at the top
  mutable std::set<std::string> asked;
};

namespace {

// YAML takes the first of two equal keys of a mapping without a word, so a key pasted twice (the second
// value the one meant) is an error here; `path` is "a.b" of `node` inside `source`.
void CheckNoDuplicateKeys(const YAML::Node& node, const std::string& source, const std::string& path) {
  if (node.IsSequence()) {
    for (size_t k = 0; k < node.size(); ++k) CheckNoDuplicateKeys(node[k], source, path);
  }
  if (!node.IsMap()) return;
  std::set<std::string> keys;
  for (const auto& entry : node) {
    const std::string key = entry.first.Scalar();
    const std::string full = path.empty() ? key : path + "." + key;
    if (!keys.insert(key).second) throw OptionsError(source + ": key '" + full + "' appears twice");
    CheckNoDuplicateKeys(entry.second, source, full);
  }
}

}  // namespace

OptionsNode::OptionsNode(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}
OptionsNode::OptionsNode(const OptionsNode& other) = default;
OptionsNode& OptionsNode::operator=(const OptionsNode& other) = default;
OptionsNode::~OptionsNode() = default;

OptionsNode OptionsNode::Parse(const std::string& yaml, const std::string& source) {
  auto impl = std::make_shared<Impl>();
  impl->source = source;
  try {
    impl->node = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    throw OptionsError(source + ": not valid YAML: " + e.what());
  }
  if (impl->node.IsNull()) impl->node = YAML::Node(YAML::NodeType::Map);
  if (!impl->node.IsMap()) throw OptionsError(source + ": the top level must be a mapping of keys to values");
  CheckNoDuplicateKeys(impl->node, source, "");
  return OptionsNode(impl);
}

OptionsNode OptionsNode::LoadFile(const std::string& path) {
  YAML::Node node;
  try {
    node = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw OptionsError(path + ": cannot open the config file");
  } catch (const YAML::Exception& e) {
    throw OptionsError(path + ": not valid YAML: " + e.what());
  }
  auto impl = std::make_shared<Impl>();
  impl->source = path;
  impl->node = node.IsNull() ? YAML::Node(YAML::NodeType::Map) : node;
  if (!impl->node.IsMap()) throw OptionsError(path + ": the top level must be a mapping of keys to values");
  CheckNoDuplicateKeys(impl->node, path, "");
  return OptionsNode(impl);
}

std::string OptionsNode::Where(const std::string& key) const {
  std::string where = impl_->source + ": ";
  std::string full = impl_->path;
  if (!key.empty()) full += (full.empty() ? "" : ".") + key;
  if (!full.empty()) where += "key '" + full + "': ";
  return where;
}

bool OptionsNode::Has(const std::string& key) const {
  impl_->asked.insert(key);
  return static_cast<bool>(impl_->node[key]);
}

std::vector<std::string> OptionsNode::Keys() const {
  std::vector<std::string> keys;
  for (const auto& entry : impl_->node) keys.push_back(entry.first.as<std::string>());
  return keys;
}

OptionsNode OptionsNode::Child(const std::string& key) const {
  impl_->asked.insert(key);
  const YAML::Node child = impl_->node[key];
  if (!child) throw OptionsError(Where(key) + "missing section");
  if (!child.IsMap()) throw OptionsError(Where(key) + "must be a mapping of keys to values");
  auto impl = std::make_shared<Impl>();
  impl->node = child;
  impl->source = impl_->source;
  impl->path = impl_->path.empty() ? key : impl_->path + "." + key;
  return OptionsNode(impl);
}

namespace {

template <typename T>
void GetScalar(const YAML::Node& parent, const std::string& key, T* value, const char* type,
               const OptionsNode& self) {
  const YAML::Node node = parent[key];
  if (!node) return;
  if (!node.IsScalar()) throw OptionsError(self.Where(key) + "expected " + type);
  try {
    *value = node.as<T>();
  } catch (const YAML::Exception&) {
    throw OptionsError(self.Where(key) + "'" + node.Scalar() + "' is not " + type);
  }
}

template <typename T>
void GetList(const YAML::Node& parent, const std::string& key, std::vector<T>* value, const char* type,
             const OptionsNode& self) {
  const YAML::Node node = parent[key];
  if (!node) return;
  if (!node.IsSequence()) throw OptionsError(self.Where(key) + "expected a list of " + type);
  std::vector<T> out;
  for (size_t i = 0; i < node.size(); ++i) {
    if (!node[i].IsScalar()) throw OptionsError(self.Where(key) + "item " + std::to_string(i) + " is not " + type);
    try {
      out.push_back(node[i].as<T>());
    } catch (const YAML::Exception&) {
      throw OptionsError(self.Where(key) + "item " + std::to_string(i) + " '" + node[i].Scalar() + "' is not " +
                         type);
    }
  }
  *value = std::move(out);
}

}  // namespace

void OptionsNode::Get(const std::string& key, bool* value) const {
  impl_->asked.insert(key);
  GetScalar(impl_->node, key, value, "a boolean (true or false)", *this);
}
void OptionsNode::Get(const std::string& key, int* value) const {
  impl_->asked.insert(key);
  GetScalar(impl_->node, key, value, "an integer", *this);
}
void OptionsNode::Get(const std::string& key, int64_t* value) const {
  impl_->asked.insert(key);
  GetScalar(impl_->node, key, value, "an integer", *this);
}
void OptionsNode::Get(const std::string& key, double* value) const {
  impl_->asked.insert(key);
  GetScalar(impl_->node, key, value, "a number", *this);
}
void OptionsNode::Get(const std::string& key, std::string* value) const {
  impl_->asked.insert(key);
  GetScalar(impl_->node, key, value, "a string", *this);
}
void OptionsNode::Get(const std::string& key, std::vector<std::string>* value) const {
  impl_->asked.insert(key);
  GetList(impl_->node, key, value, "strings", *this);
}
void OptionsNode::Get(const std::string& key, std::vector<double>* value) const {
  impl_->asked.insert(key);
  GetList(impl_->node, key, value, "numbers", *this);
}

void OptionsNode::CheckNoUnknownKeys() const {
  for (const auto& entry : impl_->node) {
    const std::string key = entry.first.as<std::string>();
    if (impl_->asked.count(key)) continue;
    std::string known;
    for (const auto& k : impl_->asked) known += (known.empty() ? "" : ", ") + k;
    throw OptionsError(Where(key) + "unknown key (known keys: " + known + ")");
  }
}

}  // namespace smnet
