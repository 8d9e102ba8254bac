# Paper Section 5.2 (Table 2, specimen 2): the narrower size dispersion (COV 0.174 against
# specimen 1's 0.215), a dense random packing in a cylinder D = H = 50 mm. Only the specimen
# section is meant to be used: generate it once and give the file to the study script,
#   ddem generate examples/specimens/specimen2_packing.yaml --out specimen2.h5
#   scripts/micro_macro_sweep.py --specimen s1=specimen1.h5 --specimen s2=specimen2.h5 --out ...
# (or pass this file as --specimen s2=examples/specimens/specimen2_packing.yaml: the script
# generates and caches it). Radii: normal with Table 2's mean 0.824765 mm and SD 0.143870 mm,
# truncated to [0.363, 1.41568] mm, at Table 2's porosity 0.246694: 28,705 particles (paper
# 28,811), n_c 10.18 at gap tolerance 0.05 (paper 10.24), mean overlap 8.4% of the smaller radius
# (max 38%), about 5 minutes on the loaded 2-core VM (docs/validation.md, "Table 2").
# The material and walls below are Table 3's specimen-2 column (E_p 1.1e11 Pa, nu_p 0.45,
# k_t/k_n 0.2, plates at 0.5 m/s), for a direct run.
title: Specimen 2 packing, cylinder D = H = 50 mm (Rojek et al. 2021, Table 2)
specimen:
  packing:
    cylinder: {diameter: 0.05, height: 0.05}
    radius: {distribution: normal, mean: 0.824765e-3, std: 0.143870e-3, min: 0.363e-3, max: 1.41568e-3}
    porosity: 0.246694                            # Table 2
    seed: 2
material:
  density: 2780
  kn: 3.5e7
  kt_over_kn: 0.2
  friction: 0.83
  xi_n: 0.0
  deformable: true
  E_p: 1.1e11
  nu_p: 0.45
  bond: {enabled: true, normal_strength: 100, shear_strength: 100, gap_tolerance: 0.05,
         reference: initial}
damping: {alpha_t: 0.2, alpha_r: 0.2}
# Plates: Table 3's stiffness. Their contacts use the undeformed overlap (deformed_overlap: false):
# with it, one plate contact alone gives the lagged iteration the factor 3 k_w / (4 pi E_p rho),
# about 8 for the smallest particles, and the run diverges in a few steps (`ddem stability` shows
# it). The plate force still enters the particle stress (Eq. 22).
walls:
  - {name: bottom_plate, point: [0, 0, 0], normal: [0, 0, 1], kn: 7.0e8, kt: 7.0e8, friction: 0.0,
     deformed_overlap: false}
  - {name: top_plate, point: [0, 0, 0.05], normal: [0, 0, -1], velocity: [0, 0, -0.5],
     kn: 7.0e8, kt: 7.0e8, friction: 0.0, deformed_overlap: false}
# Plate stress (Eq. 55), averaged stress (Eq. 42), Bagi strain (Eq. 43, 58), nu (Eq. 56).
macro: {plate: top_plate, base: bottom_plate, cylinder: auto, every: 200}
time: {end: 1.3e-3, dt: auto, safety: 0.8}   # 0.65 mm of plate travel: through the peak
output: {directory: out/specimen2, snapshot_every: 10000}
