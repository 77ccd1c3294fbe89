# The light client: tour upload, change reports, queries and server status over the protocol's DDS topics,
# PNG pictures of change reports; then the `smnet` command line. Links only the common and proto layers.
find_package(PNG REQUIRED)
# JPEG colour frames (ScanNet's layout) through libjpeg-turbo's TurboJPEG API, which has no CMake package;
# installed users link it by name (cmake/smnetConfig.cmake.in checks it is there).
find_path(SMNET_TURBOJPEG_INCLUDE_DIR turbojpeg.h REQUIRED)
find_library(SMNET_TURBOJPEG_LIBRARY turbojpeg REQUIRED)

smnet_add_library(smnet_client
  SOURCES
    bus_errors.cc
    change_picture.cc
    jpeg_io.cc
    png_io.cc
    query_client.cc
    report_subscriber.cc
    rgbd_frame.cc
    status_client.cc
    tour_source.cc
    tour_uploader.cc
    voxel_filter.cc
  LINKS smnet_proto smnet_common
  PRIVATE_LINKS PNG::PNG nlohmann_json::nlohmann_json
    $<BUILD_INTERFACE:${SMNET_TURBOJPEG_LIBRARY}> $<INSTALL_INTERFACE:turbojpeg>)
target_include_directories(smnet_client PRIVATE ${SMNET_TURBOJPEG_INCLUDE_DIR})

smnet_add_executable(smnet
  SOURCES cli_output.cc smnet_main.cc
  LINKS smnet_client CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog)
