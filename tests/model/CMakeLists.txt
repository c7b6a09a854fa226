# The DSAG generator: network parity with the PyTorch restatement
# (dsag_reference.py, Debian's python3-torch), data, training, sampling.
dsag_test(model_test SOURCES dsag_test.cc DEPS dsag_model dsag_model_base dsag_classifier dsag_formats dsag_core)
target_compile_definitions(model_test PRIVATE DSAG_PYTHON="${DSAG_PYTHON}")
target_precompile_headers(model_test PRIVATE <torch/torch.h>)
if(DSAG_WITH_GLOO)
  target_compile_definitions(model_test PRIVATE DSAG_WITH_GLOO=1)
endif()
