egowam_add_test(data
  tests/data/action_chunk_test.cpp
  tests/data/normalizer_test.cpp
  tests/data/quantile_test.cpp
  tests/data/stats_test.cpp)
# Dataset folders and the synthetic generator (io helper): their own executable, egowam_test_data_store.
egowam_add_test(data_store
  tests/data/dataset_test.cpp
  tests/data/relabel_test.cpp
  tests/data/synthetic_test.cpp)
