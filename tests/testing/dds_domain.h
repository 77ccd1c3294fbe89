// A DDS domain id that no other test, benchmark or demo on this machine uses at the same time, so that
// CTest can run bus tests, server processes and the demo in parallel without one seeing another's server.
#pragma once

namespace smnet::testing {

// This process's domain, 10 to 209: the first one from getpid() % 200 whose lock file
// /tmp/smnet-dds-domain-N.lock it can flock, held until the process exits (scripts/dds-domain.sh claims
// the same files for shell scripts). Claimed on the first call; throws smnet::Error when all 200 are taken.
int ClaimTestDomain();

}  // namespace smnet::testing
