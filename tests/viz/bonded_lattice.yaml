# The bonded lattice of tests/support/test_scenarios.hpp (5 x 4 x 7 particles, radius 1 mm),
# its top layer pushed down and sideways until bonds break in tension and shear within 30 us.
# Used by tests/viz/test_paraview.py, which adds output keys with --set (and, for a run with no
# break, raises the bond strengths).
specimen:
  lattice: {type: simple_cubic, counts: [5, 4, 7], radius: 1.0e-3,
            jitter: 0.02, radius_variation: 0.05, seed: 7}
material: {density: 7800, kn: 1.0e8, kt_over_kn: 0.3, xi_n: 0.5, xi_t: 0.2, friction: 0.4,
           deformable: true, E_p: 2.0e11, nu_p: 0.3,
           bond: {normal_strength: 2.0e3, shear_strength: 1.5e3, gap_tolerance: 0.3}}
damping: {alpha_t: 0.05, alpha_r: 0.05}
sets:
  top: {layer: {axis: z, side: max}}
  bottom: {layer: {axis: z, side: min}}
constraints: [{set: bottom, fix: [x, y, z]}]
loads:
  - {set: top, direction: [0.3, 0.1, -1], curve: [[0, 0], [2.0e-5, 3.0e3]]}
time: {end: 3.0e-5}
output: {progress: false, snapshot_every: 40}
