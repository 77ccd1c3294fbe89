# The detector layer: PointNet++ operations, VoteNet in LibTorch, sliding-window inference, metrics.
# Torch-free metrics and detection files, so that the server and the evaluation use them without LibTorch.
smnet_add_library(smnet_detect_metrics
  SOURCES
    detection_io.cc
    detection_metrics.cc
  LINKS smnet_common)
target_link_libraries(smnet_detect_metrics PRIVATE nlohmann_json::nlohmann_json)

# The fused dense-layer kernels of the lean inference engines (detector and matcher), torch-free.
smnet_add_library(smnet_dense
  SOURCES dense_kernels.cc
  LINKS smnet_common)

smnet_add_library(smnet_detect
  SOURCES
    cpu_allocator.cc
    detector.cc
    detector_model.cc
    detector_trainer.cc
    lean_votenet.cc
    pointnet_ops.cc
    scan_preparation.cc
    training_crops.cc
    votenet_decode.cc
    votenet_loss.cc
    votenet_model.cc
    votenet_options.cc
  LINKS smnet_common smnet_dense smnet_detect_metrics smnet_torch_io ${TORCH_LIBRARIES}
  PRIVATE_LINKS TBB::tbb spdlog::spdlog)

# Dataset episodes as labelled scenes, for the tools only (the library itself does not read episodes).
smnet_add_library(smnet_detect_tools
  SOURCES tools/episode_scenes.cc tools/scan_variants.cc
  LINKS smnet_detect smnet_sim
  PRIVATE_LINKS spdlog::spdlog)

smnet_add_executable(smnet-detect
  SOURCES tools/detect_main.cc
  LINKS smnet_detect_tools CLI11::CLI11 spdlog::spdlog)
