/* The C interface to CSDP used by h2_lmi.cpp. CSDP's <csdp/declarations.h> clashes with
   LAPACKE's prototypes, so it is included only in csdp_sdp.c and this header is all that
   C++ code sees.

   Problem: minimize c'y subject to sum_i y_i F_i - F_0 >= 0 (positive semidefinite), with
   F_i block diagonal and symmetric: CSDP's dual form. */
#ifndef SDTK_SYNTHESIS_CSDP_SDP_H
#define SDTK_SYNTHESIS_CSDP_SDP_H

#ifdef __cplusplus
extern "C" {
#endif

/* One entry of the upper triangle (row <= col) of F_var in one block; var = 0 is F_0, var
   1..num_vars the decision variables; block, row and col count from 1. Every (var, block,
   row, col) appears at most once; every variable must appear at least once. */
struct sdtk_sdp_entry {
  int var;
  int block;
  int row;
  int col;
  double value;
};

/* Solves the problem with CSDP's easy_sdp (its iteration log is discarded). On return y
   (num_vars values) holds the solution and *primal_objective, *dual_objective CSDP's two
   objective values (the dual one is c'y). Returns CSDP's status (0 success, 1 primal
   infeasible, 2 dual infeasible, 3 partial success, 4 iteration limit, 5-9 numerical
   trouble) or -1 for inconsistent input or a failed allocation. */
int sdtk_csdp_solve(int num_blocks, const int* block_sizes, int num_vars, const double* objective,
                    const struct sdtk_sdp_entry* entries, int num_entries, double* y, double* primal_objective,
                    double* dual_objective);

#ifdef __cplusplus
}
#endif

#endif
