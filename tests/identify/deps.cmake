set(TEST_DEPS sdtk::identify)
