# expect: --set specimen.latice.radius: key 'specimen.latice': expected a key among [lattice, packing, file, max_overlap], got unknown key 'latice'; did you mean 'lattice'?
# args: check {case} --set specimen.latice.radius=1.0e-3
specimen:
  lattice: {counts: [2, 2, 2], radius: 1.0e-3}
time: {end: 1.0e-5}
material: {density: 7800, kn: 1.0e8}
