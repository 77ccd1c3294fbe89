# The second process of the cross-process bus tests (bus_cross_process_test.cc starts it).
smnet_add_executable(smnet_proto_peer SOURCES proto_peer_main.cc LINKS smnet_proto smnet_testing)

smnet_add_test(smnet_proto_test
  SOURCES
    bus_cross_process_test.cc
    bus_test.cc
    message_json_test.cc
    messages_test.cc
    tour_chunks_test.cc
  LINKS smnet_proto smnet_testing)
target_compile_definitions(smnet_proto_test PRIVATE SMNET_PROTO_PEER="$<TARGET_FILE:smnet_proto_peer>")
add_dependencies(smnet_proto_test smnet_proto_peer)
