#pragma once
// `ddem analyze RUN_DIR [--range LO HI] [--strain bagi|plate] [--json FILE]`: elastic constants of a uniaxial
// compression run (paper Section 5.2) beside Voigt's estimates (Eq. 44-48, 59). With --json FILE
// every printed value is also written to FILE as one flat JSON object (full precision; null for
// the E_p, nu_p, k_n/(E_p rho) of rigid runs).

/// Runs on the calling process only (no MPI). argv[1] is "analyze". Returns the exit code:
/// 0 done, 2 bad arguments, not a run directory, no macro data or too few samples in range.
int analyze_command(int argc, char** argv);
