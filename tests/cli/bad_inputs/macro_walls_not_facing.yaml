# expect: macro_walls_not_facing.yaml:24: key 'macro': the walls 'plate' and 'base' must face each other with normals along the macro axis
# The macro walls are checked before anything is written (they were checked when the
# recorder started, after scenario.resolved.yaml).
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
walls:
  - {name: base, point: [0, 0, -1.0e-3], normal: [0, 0, 1], kn: 1.0e8}
  - {name: plate, point: [0, 0, 3.0e-3], normal: [0, 0, 1], kn: 1.0e8}
macro: {plate: plate, base: base}
