# The node tests fly controllers designed by sdtk::lab (demo.h).
set(TEST_DEPS sdtk::runtime sdtk::lab)
