# The service layer: tour intake and persistence, per-environment maps and identities, scheduling of the
# detector and the matcher, and the DDS front end; then the smnet-server program.
smnet_add_library(smnet_service
  SOURCES
    dds_front_end.cc
    environment_state.cc
    http_endpoint.cc
    metrics.cc
    object_history.cc
    recovery.cc
    service.cc
    service_options.cc
    tour_intake.cc
    tour_pipeline.cc
    tour_scheduler.cc
    tour_store.cc
    viewer_points.cc
    viewer_routes.cc
  LINKS smnet_proto smnet_detect smnet_match
  PRIVATE_LINKS ZLIB::ZLIB nlohmann_json::nlohmann_json PkgConfig::HTTPLIB)
target_compile_definitions(smnet_service PRIVATE SMNET_VERSION="${PROJECT_VERSION}")

smnet_add_executable(smnet-server
  SOURCES server_main.cc
  LINKS smnet_service CLI11::CLI11 spdlog::spdlog)
target_compile_definitions(smnet-server PRIVATE SMNET_VERSION="${PROJECT_VERSION}")
