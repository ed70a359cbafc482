set(TEST_DEPS sdtk::runtime)
