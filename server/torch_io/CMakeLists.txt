# The LibTorch file layer shared by the detector and the matchers: archives as crash-safe files, model headers.
smnet_add_library(smnet_torch_io
  SOURCES cpu_threads.cc model_archive.cc
  LINKS smnet_common smnet_dense ${TORCH_LIBRARIES})
