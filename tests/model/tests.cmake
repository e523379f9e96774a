egowam_add_test(model
  tests/model/model_config_test.cpp
  tests/model/action_head_test.cpp
  tests/model/wam_test.cpp
  tests/model/overfit_test.cpp
  tests/model/dino_encoder_test.cpp)
