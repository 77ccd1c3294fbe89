smnet_add_test(smnet_service_test
  SOURCES service_test.cc
  LINKS smnet_service)
