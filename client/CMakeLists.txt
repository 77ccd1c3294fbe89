# The light client: tour upload, change reports, queries and server status over the protocol's DDS topics,
# PNG pictures of change reports; then the `smnet` command line. Links only the common and proto layers.
find_package(PNG REQUIRED)

smnet_add_library(smnet_client
  SOURCES
    bus_errors.cc
    change_picture.cc
    png_io.cc
    query_client.cc
    report_subscriber.cc
    rgbd_frame.cc
    status_client.cc
    tour_source.cc
    tour_uploader.cc
    voxel_filter.cc
  LINKS smnet_proto smnet_common
  PRIVATE_LINKS PNG::PNG nlohmann_json::nlohmann_json)

smnet_add_executable(smnet
  SOURCES cli_output.cc smnet_main.cc
  LINKS smnet_client CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog)
