// A PCD file as `smnet upload` reads it (ascii, binary or binary_compressed, with any fields).
#include "common/pcd_io.h"
#include "fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  smnet::PcdReadLimits limits;
  limits.max_points = 1'000'000;
  smnet::fuzz::ExpectOnlySmnetErrors([&] {
    smnet::ParsePcd(smnet::fuzz::AsString(data, size), "fuzz.pcd", limits).CheckConsistent();
  });
  return 0;
}
