smnet_add_test(smnet_sim_test
  SOURCES
    assets_test.cc
    environment_furniture_test.cc
    environment_test.cc
    episode_test.cc
    furniture_catalog_test.cc
    layout_test.cc
    mesh_io_test.cc
    mesh_test.cc
    navigation_test.cc
    place_visibility_test.cc
    renderer_test.cc
    sensor_test.cc
    tour_test.cc
    worker_pool_test.cc
  LINKS smnet_sim smnet_testing)

# The smnet-sim command line, end to end.
add_test(NAME smnet_sim_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sim_cli_test.sh $<TARGET_FILE:smnet-sim>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(smnet_sim_cli PROPERTIES LABELS "cli" TIMEOUT 300)
