// A PLY file as `smnet upload` and smnet-detect read it (ASCII or binary, points or a mesh's vertices).
#include "common/ply_io.h"
#include "fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  smnet::PlyReadLimits limits;
  limits.max_points = 1'000'000;
  smnet::fuzz::ExpectOnlySmnetErrors([&] {
    smnet::ParsePly(smnet::fuzz::AsString(data, size), "fuzz.ply", limits).CheckConsistent();
  });
  return 0;
}
