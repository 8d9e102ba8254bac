# expect: csv_huge_id.csv:3: column 5 (id): expected an integer in [0, 2^53], got '1e300'
specimen:
  file: csv_huge_id.csv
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
