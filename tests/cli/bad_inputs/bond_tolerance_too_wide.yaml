# expect: raised from neighbor.skin to reach key 'material.bond.gap_tolerance' 12
# A bond tolerance of 12 radii: the skin is raised to reach it, the candidate list passes its cap
# before anything is written, and the message names the tolerance as the cause.
specimen:
  lattice: {type: body_centred_cubic, counts: [4, 4, 4], radius: 1.0e-3}
material:
  density: 7800
  kn: 1.0e8
  xi_n: 0.5
  bond: {enabled: true, gap_tolerance: 12}
time: {end: 1.0e-6}
neighbor:
  max_pairs_per_particle: 32
