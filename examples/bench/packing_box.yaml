# Packing benchmark (scripts/bench_packing.py): uniform radii 0.8-1.2 mm in a cube, a given
# count at porosity 0.40, so looser than jamming (about 0.36): the growth runs to radius scale 1
# without jamming, as the first stage of every packing does. The script sets the count and the
# cube's edge (--set specimen.packing.count=N, box.max=[L, L, L]); only the specimen is used.
title: Packing benchmark, uniform radii 0.8-1.2 mm in a cube
specimen:
  packing:
    box: {min: [0, 0, 0], max: [0.05257, 0.05257, 0.05257]}
    radius: {distribution: uniform, min: 0.8e-3, max: 1.2e-3}
    count: 20000
    seed: 1
material: {density: 2500, kn: 1.0e7, bond: {gap_tolerance: 0.05}}
time: {end: 1.0e-6}
