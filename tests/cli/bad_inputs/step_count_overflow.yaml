# expect: step_count_overflow.yaml:18: keys 'time.end' and 'time.dt': time.end 1e+300 s at dt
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
time: {end: 1.0e+300}
