# expect: csv_non_numeric.yaml:3: key 'specimen.file': {dir}/csv_non_numeric.csv:3: column 3 (z): expected a number, got 'abc'
specimen:
  file: csv_non_numeric.csv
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
