# A half-size specimen 2 (cylinder D = H = 25 mm) with Table 2's radius distribution of
# specimen 2, for the Section 5.2 sweep at a cost this machine can afford
# (scripts/micro_macro_sweep.py --specimen s2=examples/specimens/specimen2_d25_packing.yaml;
# README, "Micro-macro sweep"). Only the specimen section is used by the script.
title: Specimen 2 radii in a cylinder D = H = 25 mm
specimen:
  packing:
    cylinder: {diameter: 0.025, height: 0.025}
    radius: {distribution: normal, mean: 0.824765e-3, std: 0.143870e-3, min: 0.363e-3, max: 1.41568e-3}
    porosity: 0.30
    seed: 2
material: {density: 2780, kn: 3.5e7, bond: {enabled: true, gap_tolerance: 0.05}}
time: {end: 1.0e-4}
