#include "server/torch_io/model_archive.h"

#include <sstream>

#include "common/error.h"
#include "common/file_io.h"

namespace smnet::torch_io {
namespace {

[[noreturn]] void Missing(const std::string& type, const std::string& key, const std::string& what,
                          const std::string& source) {
  throw InputError(source + ": not a " + what + " (no " + type + " entry '" + key + "')");
}

c10::IValue ReadValue(torch::serialize::InputArchive* archive, const std::string& key, const std::string& type,
                      const std::string& what, const std::string& source) {
  c10::IValue value;
  if (!archive->try_read(key, value)) Missing(type, key, what, source);
  return value;
}

}  // namespace

void SaveArchive(torch::serialize::OutputArchive& archive, const std::string& path) {
  std::ostringstream bytes;
  archive.save_to(bytes);
  WriteFileAtomically(path, bytes.str());
}

void LoadArchive(const std::string& path, torch::serialize::InputArchive* archive) {
  std::istringstream bytes(ReadFileToString(path));
  try {
    archive->load_from(bytes);
  } catch (const c10::Error& e) {
    throw InputError(path + ": not a LibTorch archive: " + e.what_without_backtrace());
  }
}

void WriteHeader(const std::string& kind, int64_t version, torch::serialize::OutputArchive* archive) {
  archive->write("kind", c10::IValue(kind));
  archive->write("version", c10::IValue(version));
}

void CheckHeader(torch::serialize::InputArchive* archive, const std::string& kind, int64_t version,
                 const std::string& what, const std::string& source) {
  if (ReadString(archive, "kind", what, source) != kind) throw InputError(source + ": not a " + what);
  const int64_t found = ReadInt(archive, "version", what, source);
  if (found != version) {
    throw InputError(source + ": " + what + " version " + std::to_string(found) + ", this build reads " +
                     std::to_string(version));
  }
}

std::string ReadString(torch::serialize::InputArchive* archive, const std::string& key, const std::string& what,
                       const std::string& source) {
  const c10::IValue value = ReadValue(archive, key, "string", what, source);
  if (!value.isString()) Missing("string", key, what, source);
  return value.toStringRef();
}

int64_t ReadInt(torch::serialize::InputArchive* archive, const std::string& key, const std::string& what,
                const std::string& source) {
  const c10::IValue value = ReadValue(archive, key, "integer", what, source);
  if (!value.isInt()) Missing("integer", key, what, source);
  return value.toInt();
}

double ReadDouble(torch::serialize::InputArchive* archive, const std::string& key, const std::string& what,
                  const std::string& source) {
  const c10::IValue value = ReadValue(archive, key, "number", what, source);
  if (!value.isDouble()) Missing("number", key, what, source);
  return value.toDouble();
}

void ReadArchive(torch::serialize::InputArchive* archive, const std::string& key, const std::string& what,
                 const std::string& source, torch::serialize::InputArchive* nested) {
  if (!archive->try_read(key, *nested)) Missing("archive", key, what, source);
}

detect::NamedTensors ModuleTensors(const torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  detect::NamedTensors tensors;
  const auto add = [&](const std::string& name, const torch::Tensor& t) {
    const torch::Tensor cpu = t.detach().to(torch::kCPU, torch::kFloat).contiguous();
    detect::NamedTensor& named = tensors[name];
    named.shape.assign(cpu.sizes().begin(), cpu.sizes().end());
    named.values.assign(cpu.data_ptr<float>(), cpu.data_ptr<float>() + cpu.numel());
  };
  for (const auto& p : module.named_parameters()) add(p.key(), p.value());
  for (const auto& b : module.named_buffers()) {
    if (b.value().is_floating_point()) add(b.key(), b.value());
  }
  return tensors;
}

}  // namespace smnet::torch_io
