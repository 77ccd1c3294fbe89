#include "tests/testing/dds_domain.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <string>

#include "common/error.h"

namespace smnet::testing {
namespace {

constexpr int kFirstDomain = 10;
constexpr int kNumDomains = 200;

int ClaimFreeDomain() {
  const int start = static_cast<int>(getpid() % kNumDomains);
  for (int i = 0; i < kNumDomains; ++i) {
    const int domain = kFirstDomain + (start + i) % kNumDomains;
    const std::string path = "/tmp/smnet-dds-domain-" + std::to_string(domain) + ".lock";
    const int fd = open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
    if (fd < 0) continue;
    if (flock(fd, LOCK_EX | LOCK_NB) == 0) return domain;  // fd stays open: the lock lives as long as the process
    close(fd);
  }
  throw Error("no free DDS domain for the test: all of /tmp/smnet-dds-domain-" + std::to_string(kFirstDomain) +
              ".lock to -" + std::to_string(kFirstDomain + kNumDomains - 1) + ".lock are locked");
}

}  // namespace

int ClaimTestDomain() {
  static const int domain = ClaimFreeDomain();
  return domain;
}

}  // namespace smnet::testing
