smnet_add_test(smnet_sim_test
  SOURCES
    assets_test.cc
    environment_test.cc
    episode_test.cc
    layout_test.cc
    mesh_io_test.cc
    mesh_test.cc
    navigation_test.cc
    renderer_test.cc
    tour_test.cc
  LINKS smnet_sim)
