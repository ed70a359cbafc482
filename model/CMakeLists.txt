sdtk_part_packages(model "Eigen3 3.4 NO_MODULE" yaml-cpp "nlohmann_json 3" fmt "Boost 1.74")
sdtk_add_part(model DEPS Eigen3::Eigen yaml-cpp nlohmann_json::nlohmann_json fmt::fmt Boost::headers)
# odeint's state wrappers trip a false -Wmaybe-uninitialized with fixed-size Eigen vectors.
set_source_files_properties(src/simulate.cpp PROPERTIES COMPILE_OPTIONS $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
