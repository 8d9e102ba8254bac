# expect: did_you_mean.yaml:4: key 'time.safty': expected a key among [end, dt, safety, force_dt], got unknown key 'safty'; did you mean 'safety'?
specimen:
  lattice: {counts: [2, 2, 2], radius: 1.0e-3}
time: {end: 1.0e-5, safty: 0.5}
material: {density: 7800, kn: 1.0e8}
