# Paper Section 5.1 / Appendix A: unconfined uniaxial compression of a 9 x 9 x 20 simple-cubic
# cuboid of bonded rigid spheres (standard DEM).
title: simple-cubic cuboid, standard DEM (rigid particles) (Rojek et al. 2021, Section 5.1)
scheme: lagged
specimen:
  lattice: {type: simple_cubic, counts: [9, 9, 20], radius: 1.0e-3, placement: centred_xy}
material:
  density: 9899
  kn: 1.0e8
  kt_over_kn: 0.1
  xi_n: 1.3
  deformable: false
sets:
  top: {layer: {axis: z, side: max}}
  bottom: {layer: {axis: z, side: min}}
  mid_x: {plane: {axis: x, value: 0.0}}
  mid_y: {plane: {axis: y, value: 0.0}}
constraints:
  - {set: bottom, fix: [z]}
  - {set: mid_x, fix: [x]}
  - {set: mid_y, fix: [y]}
loads:
  - {set: top, direction: [0, 0, -1], curve: [[0, 0], [1.0e-3, 1.0e4], [1.2e-3, 1.0e4]]}
time: {end: 1.2e-3, dt: auto, safety: 0.8}
output: {directory: out/simple_cubic_rigid}
monitor:
  shortening: {top: top, bottom: bottom, axis: z}
  probe: {position: [8.0e-3, 0.0, 18.0e-3]}  # mid-side particle of layer 10 of 20
reference:
  shortening: 1.900e-3
  probe_ux: 0.0
  source: Rojek et al. 2021, Appendix A, Table 1
