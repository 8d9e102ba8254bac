# Reaches the run-start checks (solver/start_checks.hpp): overlapping particles (spacing below
# 2 rho) and, with the overrides below, a time step above the critical one.
#set specimen.lattice.spacing=2.0e-3
#set time.dt=1.0e-3
specimen:
  lattice: {type: simple_cubic, counts: [3, 3, 4], radius: 1.0e-3, spacing: 0.5e-3}
material: {density: 2500, kn: 1.0e8, kt_over_kn: 0.2, deformable: true, E_p: 1.0e11, nu_p: 0.3}
walls:
  - {name: base, point: [0, 0, -1.0e-3], normal: [0, 0, 1], kn: 1.0e8, xi_n: 0.5}
time: {end: 1.0e-5}
