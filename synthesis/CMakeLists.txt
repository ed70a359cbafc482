# LAPACK for QZ/Schur (LAPACKE), CSDP for the LMI route of h2_lmi.h (a small Debian package, so
# always part of synthesis rather than an option that would change its interface). yaml-cpp
# (found by model, whose readers it uses) for the Riccati problem file, riccati_problem.h.
sdtk_part_packages(synthesis LAPACKE CSDP)
sdtk_add_part(synthesis DEPS sdtk::model LAPACKE::LAPACKE fmt::fmt Eigen3::Eigen yaml-cpp PRIVATE_DEPS CSDP::CSDP)
