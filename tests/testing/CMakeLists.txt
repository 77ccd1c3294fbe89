# Seeded synthetic inputs shared by tests and benchmarks; never linked into the product.
smnet_add_library(smnet_testing
  SOURCES dds_domain.cc synthetic.cc
  LINKS smnet_common)
