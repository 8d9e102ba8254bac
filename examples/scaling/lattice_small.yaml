# Quick test of the strong-scaling tools: lattice_216k.yaml at 20 x 20 x 20 = 8,000 particles
# (the Section 5.1 material, compressed from the top). Runs in seconds on a laptop; use it to
# check scripts/strong_scaling.py and the job scripts before the real study.
#
# The run is short on purpose: dt = 0.8 x dt_crit = about 4.56e-8 s, so time.end = 1.4e-5 s is
# about 307 steps. Snapshots are written only at the first and the last step, and the series every
# 30 steps, so the time loop is dominated by the solver. The figures are meant for timing, not for
# physics.
title: strong-scaling lattice 20 x 20 x 20 (8,000 deformable particles, quick test)
scheme: lagged
specimen:
  lattice: {type: simple_cubic, counts: [20, 20, 20], radius: 1.0e-3, placement: centred_xy}
material:
  density: 9899
  kn: 1.0e8
  kt_over_kn: 0.1
  xi_n: 1.3
  deformable: true
  E_p: 2.0e11
  nu_p: 0.33
sets:
  top: {layer: {axis: z, side: max}}
  bottom: {layer: {axis: z, side: min}}
constraints:
  - {set: bottom, fix: [x, y, z]}
loads:
  # The Section 5.1 load (10 kN per top-layer particle, ramped over 1 ms): the run covers the
  # first 1.4% of the ramp, so the lattice stays in the quasi-static regime of the paper and the
  # Verlet list is hardly ever rebuilt (the steady state of a long run).
  - {set: top, direction: [0, 0, -1], curve: [[0, 0], [1.0e-3, 1.0e4], [1.2e-3, 1.0e4]]}
time: {end: 1.4e-5, dt: auto, safety: 0.8}
output:
  directory: out/scaling_small
  snapshot_every: 100000  # larger than the step count: snapshots at the start and the end only
  series_every: 30
  progress: false
monitor:
  shortening: {top: top, bottom: bottom, axis: z}
