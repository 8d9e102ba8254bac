# expect: wall_flag_not_boolean.yaml:6: key 'walls.0.deformed_overlap': expected true or false, got 'sometimes'
specimen:
  lattice: {counts: [2, 2, 2], radius: 1.0e-3}
material: {density: 7800, kn: 1.0e8, deformable: true, E_p: 2.0e11, nu_p: 0.3}
walls:
  - {name: base, point: [0, 0, -1.0e-3], normal: [0, 0, 1], kn: 1.0e9, deformed_overlap: sometimes}
time: {end: 1.0e-5}
