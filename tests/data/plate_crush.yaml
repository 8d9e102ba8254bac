# A bonded, deformable, frictional lattice crushed by a moving plate while a corner is pulled
# sideways: bonds break, contacts open and close, friction and wall springs load, particles
# migrate between ranks. Every kind of history a checkpoint must carry. Used by
# tests/io/mpitest_checkpoint.cpp and tests/cli/test_restart.py (which add output and checkpoint
# keys with --set).
specimen:
  lattice: {type: simple_cubic, counts: [5, 4, 7], radius: 1.0e-3,
            jitter: 0.02, radius_variation: 0.05, seed: 7}
material: {density: 7800, kn: 1.0e8, kt_over_kn: 0.3, xi_n: 0.5, xi_t: 0.2, friction: 0.4,
           deformable: true, E_p: 2.0e11, nu_p: 0.3,
           bond: {normal_strength: 2.0e3, shear_strength: 1.5e3, gap_tolerance: 0.3}}
damping: {alpha_t: 0.05, alpha_r: 0.05}
sets:
  bottom: {layer: {axis: z, side: min}}
  corner: {box: {min: [0.0, 0.0, 0.0], max: [1.0, 1.0, 1.0]}}
constraints: [{set: bottom, fix: [x, y, z]}]
loads: [{set: corner, direction: [1, 0, 0], curve: [[0, 0], [2.0e-5, 500]]}]
walls:
  - {name: plate, point: [0, 0, 0.0132], normal: [0, 0, -1], velocity: [0, 0, -60],
     kn: 2.0e8, kt: 5.0e7, xi_n: 0.3, friction: 0.3}
time: {end: 2.0e-4}
output: {progress: false, snapshot_every: 1000000}
