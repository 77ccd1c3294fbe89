# Google Benchmark programs; they measure, they never assert on time.
smnet_add_executable(codec_bench
  SOURCES codec_bench.cc
  LINKS smnet_common smnet_testing benchmark::benchmark)
smnet_add_executable(pointnet_ops_bench
  SOURCES pointnet_ops_bench.cc
  LINKS smnet_detect benchmark::benchmark)
smnet_add_executable(detector_bench
  SOURCES detector_bench.cc
  LINKS smnet_detect smnet_testing benchmark::benchmark)
smnet_add_executable(server_bench
  SOURCES server_bench.cc
  LINKS smnet_service smnet_testing benchmark::benchmark)
smnet_add_executable(matcher_bench
  SOURCES matcher_bench.cc
  LINKS smnet_match benchmark::benchmark)
smnet_add_executable(change_step_bench
  SOURCES change_step_bench.cc
  LINKS smnet_match_core smnet_testing benchmark::benchmark)
