#include "common/ids.h"

#include "common/error.h"

namespace smnet {

bool IsValidName(const std::string& name) {
  if (name.empty() || name.size() > 64 || name[0] == '.') return false;
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
                    c == '-' || c == '.';
    if (!ok) return false;
  }
  return true;
}

void CheckName(const std::string& name, const char* what) {
  if (!IsValidName(name)) {
    throw InputError(std::string("invalid ") + what + " '" + name +
                     "': use 1-64 characters of [A-Za-z0-9_.-], not starting with '.'");
  }
}

}  // namespace smnet
