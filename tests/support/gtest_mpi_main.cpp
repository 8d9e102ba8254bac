// Shared GoogleTest main: initialises MPI (so any test may use MPI_COMM_WORLD as the
// communicator it passes in) and PETSc, and makes a failure on any rank fail the program on
// every rank.
#include <gtest/gtest.h>
#include <mpi.h>
#include <petscsys.h>

#include "ddem/core/leak_check.hpp"

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  // PETSc for the converged scheme; it reads no options here (tests set what they need).
  PetscInitializeNoArguments();
  ::testing::InitGoogleTest(&argc, argv);
  const int local = RUN_ALL_TESTS();
  int global = 0;
  MPI_Allreduce(&local, &global, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  ddem::check_leaks_before_finalize();
  PetscFinalize();
  MPI_Finalize();
  return global;
}
