// An options file: YAML parsed into OptionsNode, then read into the options structs of the layers below
// the server (codec, chunking, voxel grid) with unknown keys and Check() enforced.
#include "common/draco_codec.h"
#include "common/options.h"
#include "common/point_cloud_ops.h"
#include "fuzz/fuzz_common.h"
#include "proto/tour_chunks.h"

namespace {

template <typename Options>
void TryLoad(const smnet::OptionsNode& root, const char* section) {
  smnet::fuzz::ExpectOnlySmnetErrors([&] {
    Options options;
    smnet::LoadOptions(root.Child(section), &options);
  });
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  smnet::fuzz::ExpectOnlySmnetErrors([&] {
    const smnet::OptionsNode root = smnet::OptionsNode::Parse(smnet::fuzz::AsString(data, size), "fuzz.yaml");
    TryLoad<smnet::DecodeLimits>(root, "decode");
    TryLoad<smnet::DracoEncodeOptions>(root, "encode");
    TryLoad<smnet::proto::ChunkingOptions>(root, "chunking");
    TryLoad<smnet::VoxelGridOptions>(root, "voxel_grid");
  });
  return 0;
}
