set(TEST_DEPS sdtk::synthesis sdtk::test_support)
