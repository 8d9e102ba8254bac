# expect: candidate_pairs_over_cap.yaml:22: key 'neighbor.max_pairs_per_particle': a rank holding
# More candidate pairs than the cap allows (a cube of 8 touching particles has 12 touching pairs
# and more within the skin, 1 per particle is allowed): refused before the list grows past it.
specimen:
  lattice: {counts: [2, 2, 2], radius: 1.0e-3}
material:
  density: 7800
  kn: 1.0e8
  xi_n: 0.5
  deformable: true
  E_p: 2.0e11
  nu_p: 0.3
sets:
  top: {layer: {axis: z, side: max}}
  bottom: {layer: {axis: z, side: min}}
constraints:
  - {set: bottom, fix: [x, y, z]}
loads:
  - {set: top, curve: [[0, 0], [1.0e-5, 10.0]]}
time: {end: 1.0e-5}
neighbor:
  max_pairs_per_particle: 1
