# Seeded synthetic inputs shared by tests and benchmarks; never linked into the product.
smnet_add_library(smnet_testing
  SOURCES dds_domain.cc furniture_catalogs.cc synthetic.cc
  LINKS smnet_common)

# The shipped models' world at test size, for the tests of the shipped models.
smnet_add_library(smnet_testing_homes
  SOURCES homes_episodes.cc
  LINKS smnet_sim smnet_testing)
