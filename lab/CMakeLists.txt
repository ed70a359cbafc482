# The flight lab's QBall-X4 content beyond the model: the cascade of thesis section 5.6 and its
# analysis, the demo's controller and flight-file composition, the benchmark's controllers.
# Above model, synthesis, discretize and runtime (it composes the runtime's flight files), below
# apps; the runtime does not depend on it (it flies files).
sdtk_add_part(lab DEPS sdtk::model sdtk::synthesis sdtk::discretize sdtk::runtime Eigen3::Eigen fmt::fmt)
