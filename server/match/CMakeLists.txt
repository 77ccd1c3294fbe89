# The matcher layer. The torch-free core: the matcher interface, the Hungarian matchers, tour alignment
# (proposed by the objects, verified on the structure), geometric evidence per object, the change step,
# the inference optimal transport and the re-identification metrics.
smnet_add_library(smnet_match_core
  SOURCES
    alignment.cc
    change_states.cc
    hungarian_matchers.cc
    lean_matcher_net.cc
    matching.cc
    object_evidence.cc
    optimal_transport.cc
    reid_metrics.cc
    sight_lines.cc
    tour_geometry.cc
    tour_registration.cc
  LINKS smnet_common smnet_dense smnet_detect_metrics
  PRIVATE_LINKS nlohmann_json::nlohmann_json)

# The learned matchers in LibTorch (Sinkhorn, 3D-SMNet): optimal transport with dustbins and its loss.
smnet_add_library(smnet_match
  SOURCES
    learned_matchers.cc
    matcher_nets.cc
  LINKS smnet_match_core smnet_torch_io ${TORCH_LIBRARIES})

# Dataset episodes as matching episodes, and change reports against an episode's truth, for the tools only.
smnet_add_library(smnet_match_tools
  SOURCES
    tools/match_data.cc
    tools/pr_curve.cc
    tools/report_truth.cc
  LINKS smnet_match smnet_sim smnet_proto
  PRIVATE_LINKS ${OpenCV_LIBS})
