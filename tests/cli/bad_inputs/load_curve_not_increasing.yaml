# expect: load_curve_not_increasing.yaml:17: key 'loads.0.curve.2.0': expected a time > 2e-06 s (point 1; times must increase strictly), got '1.0e-6'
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
  - {set: top, curve: [[0, 0], [2.0e-6, 5.0], [1.0e-6, 10.0]]}
time: {end: 1.0e-5}
