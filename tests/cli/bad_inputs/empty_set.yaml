# expect: empty_set.yaml:12: key 'sets.top': expected the predicate to select at least one particle, it selects none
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
  top: {box: {min: [1, 1, 1], max: [2, 2, 2]}}
  bottom: {layer: {axis: z, side: min}}
constraints:
  - {set: bottom, fix: [x, y, z]}
loads:
  - {set: top, curve: [[0, 0], [1.0e-5, 10.0]]}
time: {end: 1.0e-5}
