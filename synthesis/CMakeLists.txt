# LAPACK for QZ/Schur (LAPACKE), CSDP for the LMI route of h2_lmi.h (a small Debian package, so
# always part of synthesis rather than an option that would change its interface).
sdtk_part_packages(synthesis LAPACKE CSDP)
sdtk_add_part(synthesis DEPS sdtk::model LAPACKE::LAPACKE fmt::fmt Eigen3::Eigen PRIVATE_DEPS CSDP::CSDP)
