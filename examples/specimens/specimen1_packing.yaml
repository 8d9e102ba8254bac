# Paper Section 5.2 (Table 2, specimen 1): a dense random packing in a cylinder D = H = 50 mm for
# the unconfined uniaxial compression test, with the Table 3 parameters of specimen 1.
#
# Generate the specimen once, look at its statistics and keep it in a file:
#   ddem generate examples/specimens/specimen1_packing.yaml --out specimen1.h5
# (or --out specimen1.csv). Running this scenario directly generates the same packing on every
# rank first (bitwise the same: the generator is serial and deterministic).
#
# The radii follow a normal distribution with the paper's mean radius 1.116637 mm and SD
# 0.240521 mm, truncated to the paper's [0.39, 2.031] mm, at Table 2's porosity 0.246246 (the
# paper's Labra-Onate packing: 11,118 particles, n_c 9.68). This compaction with gap closing
# gives 11,243 particles, n_c 9.97 at gap tolerance 0.05 (of the pair's mean radius), overlaps of
# 9.0% of the smaller radius on average (max 38%), in about 1.5 minutes (docs/validation.md,
# "Table 2"). At porosity 0.30 (--set specimen.packing.porosity=0.30): 10,418 particles, n_c 9.43,
# mean overlap 6.4%. See docs/scenario.md, "specimen.packing".
# The rest follows Table 3 (E_p = 7e10 Pa, nu_p = 0.05, k_t/k_n = 0.1; plates at 0.5 m/s).
# To run it on the generated file (relative specimen paths are relative to this file):
#   mpirun -n 2 build/ddem run examples/specimens/specimen1_packing.yaml \
#     --set "specimen={file: $PWD/specimen1.h5}" [--set material.deformable=false]
# Measured on the earlier porosity-0.30 packing (10,418 particles, n_c 8.23): 1.3 ms is 141,230
# steps, 140 s rigid and 181 s deformable on 2 ranks here (README, "Failure of specimen 1 and
# wall times"); the rigid specimen peaked at 102.6 MPa at 1.06% plate strain, the deformable one
# later (time.end=1.8e-3 to see its post-peak). Broken bonds: broken_bonds.xdmf.
title: Specimen 1 packing, cylinder D = H = 50 mm (Rojek et al. 2021, Table 2)
specimen:
  packing:
    cylinder: {diameter: 0.05, height: 0.05}      # m; axis z, bottom at z = 0, centred at x = y = 0
    radius: {distribution: normal, mean: 1.116637e-3, std: 0.240521e-3, min: 0.39e-3, max: 2.031e-3}
    porosity: 0.246246                            # Table 2
    seed: 1
material:
  density: 2780
  kn: 3.5e7
  kt_over_kn: 0.1
  friction: 0.83
  xi_n: 0.0
  deformable: true
  E_p: 7.0e10
  nu_p: 0.05
  # Contacts (and bonds) within 5% of the pair's mean radius, as counted for n_c.
  bond: {enabled: true, normal_strength: 180, shear_strength: 180, gap_tolerance: 0.05,
         reference: initial}
damping: {alpha_t: 0.2, alpha_r: 0.2}
# Plates: Table 3's stiffness. Their contacts use the undeformed overlap (deformed_overlap: false):
# with it, one plate contact alone gives the lagged iteration the factor 3 k_w / (4 pi E_p rho),
# about 8 for the smallest particles, and the run diverges in a few steps (`ddem stability` shows
# it). The plate force still enters the particle stress (Eq. 22).
walls:
  - {name: bottom_plate, point: [0, 0, 0], normal: [0, 0, 1], kn: 9.5e8, kt: 9.5e8, friction: 0.0,
     deformed_overlap: false}
  - {name: top_plate, point: [0, 0, 0.05], normal: [0, 0, -1], velocity: [0, 0, -0.5],
     kn: 9.5e8, kt: 9.5e8, friction: 0.0, deformed_overlap: false}
# Plate stress (Eq. 55), averaged stress (Eq. 42), Bagi strain (Eq. 43, 58), nu (Eq. 56).
macro: {plate: top_plate, base: bottom_plate, cylinder: auto, every: 200}
time: {end: 1.3e-3, dt: auto, safety: 0.8}   # 0.65 mm of plate travel: through the peak
output: {directory: out/specimen1, snapshot_every: 10000}
