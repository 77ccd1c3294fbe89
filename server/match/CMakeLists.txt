# The matcher layer. The torch-free core: the matcher interface, the Hungarian matchers, tour alignment
# (objects, then verified on the structure), geometric evidence per object, change states, the inference optimal transport and the re-identification metrics.
smnet_add_library(smnet_match_core
  SOURCES
    alignment.cc
    change_states.cc
    hungarian_matchers.cc
    matching.cc
    object_evidence.cc
    optimal_transport.cc
    reid_metrics.cc
    tour_geometry.cc
    tour_registration.cc
  LINKS smnet_common smnet_detect_metrics
  PRIVATE_LINKS nlohmann_json::nlohmann_json)

# Tour alignment from the static structure of the two clouds (PCL), for when too few objects agree.
smnet_add_library(smnet_match_registration
  SOURCES structure_registration.cc
  LINKS smnet_common
  PRIVATE_LINKS pcl_common pcl_filters pcl_kdtree pcl_search pcl_features pcl_registration)
target_include_directories(smnet_match_registration SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
# GCC 12 flags Eigen's unaligned loads inside PCL's registration templates; the code is PCL's, not ours.
target_compile_options(smnet_match_registration PRIVATE -Wno-array-bounds)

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
  LINKS smnet_match smnet_match_registration smnet_sim smnet_proto
  PRIVATE_LINKS ${OpenCV_LIBS})
