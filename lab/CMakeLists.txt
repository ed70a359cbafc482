# The flight lab's QBall-X4 content beyond the model: the X-axis designs `sdtk compare` compares
# (qball_designs.h) and the nonlinear single-axis simulation they are flown on (axis_hybrid.h,
# compare's vehicle callback for them), the cascade of thesis section 5.6 and its analysis
# (built with every sdtk: `sdtk compare` and `sdtk compare --structure cascade` are the main
# job), and, with runtime, the demo's controller and flight-file composition and the benchmark's
# controllers (demo.h, demo_flight.h). Above model, synthesis, discretize and runtime, below
# apps; the runtime does not depend on it (it flies files).
if(TARGET sdtk::runtime)
  sdtk_add_part(lab DEPS sdtk::model sdtk::synthesis sdtk::discretize sdtk::runtime Eigen3::Eigen fmt::fmt)
else()
  sdtk_add_part(lab DEPS sdtk::model sdtk::synthesis sdtk::discretize Eigen3::Eigen fmt::fmt
                EXCLUDE demo.cpp demo.h demo_flight.cpp demo_flight.h)
endif()
