set(TEST_DEPS sdtk::lab)
