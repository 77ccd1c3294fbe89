# The episode generator: environments, object assets, layouts, tours, Embree rendering, episodes on disk, and
# the worker pool its tools (and the detector's dataset tools) run on.
smnet_add_library(smnet_sim
  SOURCES
    assets.cc
    environment.cc
    episode.cc
    episode_io.cc
    furniture_catalog.cc
    layout.cc
    mesh.cc
    mesh_io.cc
    navigation.cc
    place_visibility.cc
    reconstruction.cc
    renderer.cc
    sensor.cc
    topdown.cc
    tour.cc
    worker_pool.cc
  LINKS smnet_common
  PRIVATE_LINKS embree Open3D::Open3D assimp::assimp PkgConfig::MINIZIP ${OpenCV_LIBS} TBB::tbb nlohmann_json::nlohmann_json yaml-cpp)

smnet_add_executable(smnet-sim
  SOURCES tools/sim_main.cc
  LINKS smnet_sim CLI11::CLI11 TBB::tbb)
