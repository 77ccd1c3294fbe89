smnet_add_test(smnet_torch_io_test
  SOURCES cpu_threads_test.cc model_archive_test.cc
  LINKS smnet_torch_io)
