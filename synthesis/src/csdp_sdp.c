/* CSDP behind the small interface of csdp_sdp.h. CSDP stores matrices in Fortran order
   and indexes blocks, entries and y from 1. */
#include "csdp_sdp.h"

#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include <csdp/declarations.h>

static int valid_entry(const struct sdtk_sdp_entry* e, int num_blocks, const int* block_sizes, int num_vars) {
  return e->var >= 0 && e->var <= num_vars && e->block >= 1 && e->block <= num_blocks && e->row >= 1 &&
         e->row <= e->col && e->col <= block_sizes[e->block - 1];
}

/* Builds the sparse block of variable `var` in `block` from the entries that belong to it.
   Returns NULL when there are none or on allocation failure (*failed is then set). */
static struct sparseblock* make_block(int var, int block, int block_size, const struct sdtk_sdp_entry* entries,
                                      int num_entries, int* failed) {
  int count = 0;
  for (int i = 0; i < num_entries; ++i) count += entries[i].var == var && entries[i].block == block;
  if (count == 0) return NULL;
  struct sparseblock* b = calloc(1, sizeof(struct sparseblock));
  if (b == NULL) {
    *failed = 1;
    return NULL;
  }
  b->entries = malloc((count + 1) * sizeof(double));
  b->iindices = malloc((count + 1) * sizeof(int));
  b->jindices = malloc((count + 1) * sizeof(int));
  if (b->entries == NULL || b->iindices == NULL || b->jindices == NULL) {
    free(b->entries);
    free(b->iindices);
    free(b->jindices);
    free(b);
    *failed = 1;
    return NULL;
  }
  b->numentries = count;
  b->blocknum = block;
  b->blocksize = block_size;
  b->constraintnum = var;
  b->issparse = 1;
  int k = 1;
  for (int i = 0; i < num_entries; ++i) {
    if (entries[i].var != var || entries[i].block != block) continue;
    b->iindices[k] = entries[i].row;
    b->jindices[k] = entries[i].col;
    b->entries[k] = entries[i].value;
    ++k;
  }
  return b;
}

int sdtk_csdp_solve(int num_blocks, const int* block_sizes, int num_vars, const double* objective,
                    const struct sdtk_sdp_entry* entries, int num_entries, double* y_out, double* primal_objective,
                    double* dual_objective) {
  if (num_blocks < 1 || num_vars < 1) return -1;
  int n = 0;
  for (int b = 0; b < num_blocks; ++b) {
    if (block_sizes[b] < 1) return -1;
    n += block_sizes[b];
  }
  for (int i = 0; i < num_entries; ++i)
    if (!valid_entry(&entries[i], num_blocks, block_sizes, num_vars)) return -1;

  /* From here on everything allocated belongs to the problem that free_prob releases. */
  struct blockmatrix C;
  C.nblocks = num_blocks;
  C.blocks = calloc(num_blocks + 1, sizeof(struct blockrec));
  double* a = calloc(num_vars + 1, sizeof(double));
  struct constraintmatrix* constraints = calloc(num_vars + 1, sizeof(struct constraintmatrix));
  if (C.blocks == NULL || a == NULL || constraints == NULL) {
    free(C.blocks);
    free(a);
    free(constraints);
    return -1;
  }
  int failed = 0;
  for (int b = 1; b <= num_blocks; ++b) {
    const int size = block_sizes[b - 1];
    C.blocks[b].blockcategory = MATRIX;
    C.blocks[b].blocksize = size;
    C.blocks[b].data.mat = calloc((size_t)size * size, sizeof(double));
    if (C.blocks[b].data.mat == NULL) failed = 1;
  }
  for (int i = 0; i < num_entries && !failed; ++i) {
    const struct sdtk_sdp_entry* e = &entries[i];
    if (e->var != 0) continue;
    double* m = C.blocks[e->block].data.mat;
    const int size = block_sizes[e->block - 1];
    m[ijtok(e->row, e->col, size)] = e->value;
    m[ijtok(e->col, e->row, size)] = e->value;
  }
  for (int var = 1; var <= num_vars && !failed; ++var) {
    a[var] = objective[var - 1];
    /* Prepending in descending block order leaves each list in ascending block order. */
    for (int b = num_blocks; b >= 1 && !failed; --b) {
      struct sparseblock* block = make_block(var, b, block_sizes[b - 1], entries, num_entries, &failed);
      if (block == NULL) continue;
      block->next = constraints[var].blocks;
      constraints[var].blocks = block;
    }
    if (constraints[var].blocks == NULL) failed = 1; /* a variable that appears nowhere */
  }

  struct blockmatrix X, Z;
  double* y = NULL;
  int status = -1;
  if (!failed) {
    /* easy_sdp prints its iteration log on stdout, which carries the CLI's JSON: send it to
       /dev/null for the duration of the solve. */
    fflush(stdout);
    const int saved_stdout = dup(STDOUT_FILENO);
    const int devnull = open("/dev/null", O_WRONLY);
    if (saved_stdout >= 0 && devnull >= 0) dup2(devnull, STDOUT_FILENO);
    /* easy_sdp starts from (and overwrites) the initial point that initsoln allocates. */
    initsoln(n, num_vars, C, a, constraints, &X, &y, &Z);
    status = easy_sdp(n, num_vars, C, a, constraints, 0.0, &X, &y, &Z, primal_objective, dual_objective);
    fflush(stdout);
    if (saved_stdout >= 0 && devnull >= 0) dup2(saved_stdout, STDOUT_FILENO);
    if (saved_stdout >= 0) close(saved_stdout);
    if (devnull >= 0) close(devnull);
    for (int i = 1; i <= num_vars; ++i) y_out[i - 1] = y[i];
    free_prob(n, num_vars, C, a, constraints, X, y, Z);
    return status;
  }
  /* Allocation failed before the solve: release what exists (free_prob needs X, y, Z). */
  for (int b = 1; b <= num_blocks; ++b) free(C.blocks[b].data.mat);
  free(C.blocks);
  for (int var = 1; var <= num_vars; ++var) {
    struct sparseblock* p = constraints[var].blocks;
    while (p != NULL) {
      struct sparseblock* next = p->next;
      free(p->entries);
      free(p->iindices);
      free(p->jindices);
      free(p);
      p = next;
    }
  }
  free(constraints);
  free(a);
  return status;
}
