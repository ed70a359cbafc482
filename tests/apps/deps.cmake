set(TEST_DEPS sdtk::model)
