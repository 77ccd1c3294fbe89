# The service layer and the processing stages under it, over the LibTorch file layer they share.
add_subdirectory(torch_io)
add_subdirectory(detect)
add_subdirectory(match)

# Tools over several stages: training and evaluation of the detector and the matchers.
smnet_add_executable(smnet-train
  SOURCES tools/train_main.cc
  LINKS smnet_detect_tools smnet_match_tools CLI11::CLI11 spdlog::spdlog)

smnet_add_executable(smnet-eval
  SOURCES tools/eval_main.cc
  LINKS smnet_detect_tools smnet_match_tools smnet_service CLI11::CLI11 spdlog::spdlog)

# The service and smnet-server.
add_subdirectory(service)
