# Seed: one of every section and set kind.
title: "fuzz seed"
scheme: lagged
specimen:
  lattice: {type: body_centred_cubic, counts: [3, 2, 2], radius: 1e-3, spacing: 2.5e-3,
            placement: origin, origin: [0, 0, 1], jitter: 0.05, radius_variation: 0.1, seed: 7}
material:
  density: 2600
  kn: 2e8
  kt_over_kn: 0.3
  xi_n: 0.2
  xi_t: 0.1
  friction: 0.5
  deformable: yes
  E_p: 7e10
  nu_p: -0.2
  bond: {enabled: on, normal_strength: 50, shear_strength: inf, gap_tolerance: 0.01,
         reference: initial}
damping: {alpha_t: 0.1, alpha_r: 0.0}
sets:
  up: {layer: {axis: z, side: max, tolerance: 0}}
  low: {layer: {axis: z, side: min}}
  slice: {plane: {axis: y, value: -1e-3, tolerance: 1e-4}}
  cube: {box: {min: [-1, -1, -1], max: [1, 1, 1]}}
  pick: {ids: [0, 3]}
  _all: {all: true}
constraints:
  - {set: low, fix: [z, x]}
loads:
  - {set: up, direction: [1, 0, -1], curve: [[0, 0], [1e-5, -3.5], [2e-5, +4]]}
initial_velocities:
  - {set: pick, velocity: [0, 0, -0.01]}
walls:
  - {name: floor, point: [0, 0, 0], normal: [0, 0, 1], kn: 1e8, friction: 0.2}
  - {point: [0, 0, 1], normal: [0, 0, -1], velocity: [0, 0, -0.05], kn: 1e8, kt: 1e7,
     xi_n: 0.1, xi_t: 0.1}
time: {end: 1e-4, dt: auto, safety: 0.9, force_dt: false}
neighbor: {skin: 0.25, strain_margin: 0}
output: {directory: out, snapshot_every: 0, series_every: 5, progress: off,
         progress_interval: 1.5}
monitor:
  shortening: {top: up, bottom: low, axis: z}
  probe: {id: 2}
reference: {shortening: 1e-6, probe_ux: .inf, source: seed}
partition: {enabled: true, imbalance_threshold: .inf, every: 10}
lagged: {relaxation: 0.75}
converged: {jacobian: contact_operator, tolerance: 1.0e-8}
