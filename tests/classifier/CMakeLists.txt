# The built-in classifier: graph, networks, input transform, checkpoints and
# PyTorch interchange (the Python side runs Debian's python3-torch).
dsag_test(classifier_graph_test SOURCES graph_test.cc input_test.cc DEPS dsag_classifier_base dsag_core)
dsag_test(classifier_torch_test SOURCES ctrgcn_test.cc interop_test.cc extractor_test.cc
          DEPS dsag_classifier dsag_formats dsag_core)
target_compile_definitions(classifier_torch_test PRIVATE DSAG_PYTHON="${DSAG_PYTHON}")
