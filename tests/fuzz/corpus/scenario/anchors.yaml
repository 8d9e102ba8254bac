# Seed: anchors, aliases, block scalars and a second document marker.
material: &m {density: 1000, kn: 1e6}
specimen: {lattice: {counts: &c [1, 1, 2], radius: 1}}
time: {end: !!float 1}
title: |
  multi
  line
reference: *m
