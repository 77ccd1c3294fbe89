smnet_add_test(smnet_match_test
  SOURCES
    alignment_test.cc
    change_states_test.cc
    hungarian_matchers_test.cc
    matching_test.cc
    optimal_transport_test.cc
    reid_metrics_test.cc
    sight_lines_test.cc
  LINKS smnet_match_core smnet_testing)

smnet_add_test(smnet_match_nets_test
  SOURCES
    learned_matchers_test.cc
    matcher_nets_test.cc
  LINKS smnet_match)

smnet_add_test(smnet_match_tools_test
  SOURCES
    match_data_test.cc
    report_truth_test.cc
  LINKS smnet_match_tools)

smnet_add_test(smnet_match_geometry_test
  SOURCES tour_registration_test.cc
  LINKS smnet_match_core smnet_sim smnet_testing)
