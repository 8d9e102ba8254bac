# Paper Section 6.2 (Figure 29): stability of the lagged DDEM scheme for a body-centred cubic
# specimen. 9 x 9 x 10 cube corners plus 8 x 8 x 9 cell centres = 1386 bonded touching spheres in
# 19 layers (cell size a = 4 rho / sqrt(3), so nearest neighbors touch along the body diagonals;
# the second neighbors, along the cell edges, are 0.31 rho apart and are not bonded).
# Uniaxial compression between two rigid frictionless plates: the bottom plate is fixed, the top
# plate moves down at 0.05 m/s.
#
# E_p and nu_p are placeholders: scripts/stability_map.py sets them for every point of the map,
#   /usr/bin/python3 scripts/stability_map.py examples/stability/bcc_plates.yaml --out out/bcc_map
# The lagged scheme converges only while rho(B) < 1; for a simple-cubic packing that is Eq. B16,
# 3 k_n (1 + nu_p) / (pi E_p rho) < 1. At nu_p = 0.3 this specimen is stable up to
# x = k_n / (E_p rho) = 0.91 and unstable from 0.92 (runs to 2e-4 s), so E_p = 2e11 (x = 0.5)
# is stable.
#
# With k_t = 0 the bonds are central nearest-neighbor springs: C11 = C12, so the Young's modulus
# along z is zero and the specimen is a mechanism between frictionless plates. The plate's impulse
# at first touch sets it moving; it leaves the top plate after 25 us and the bottom plate after
# 36 us, then keeps deforming by inertia (docs/schemes.md, "The BCC specimen between plates").
# That does not affect the stability limit (k_t does not enter rho(B)); with
# --set material.kt_over_kn=0.05 the specimen stays between the plates and carries the load.
# Bonding the second neighbours as well (--set 'material.bond={enabled: true, gap_tolerance: 0.35,
# reference: initial}', 8297 bonds) gives C11 > C12: with k_t = 0 the specimen then stays between
# the plates and carries the load to 1.2 ms.
# The closed-form limit of the infinite BCC lattice is
#   k_n / (E_p rho) < (pi / 3) / max(8 (1 + nu_p) / 9, 4 (1 - 2 nu_p) / 3),
# and with second-neighbour bonds (pi / 3) / max(1 + nu_p, 7 (1 - 2 nu_p) / 3).
#
# Cost: dt is about 4.6e-8 s, so time.end = 2e-4 s is about 4400 steps (1386 particles).
title: BCC specimen between rigid plates, lagged DDEM stability (Rojek et al. 2021, Section 6.2)
scheme: lagged
specimen:
  # Lowest layer at z = 0, centred in x and y; the top layer is at z = 9 a = 20.785e-3 m.
  lattice: {type: body_centred_cubic, counts: [9, 9, 10], radius: 1.0e-3, placement: centred_xy}
material:
  density: 9899
  kn: 1.0e8
  kt_over_kn: 0.0
  xi_n: 1.3
  deformable: true
  E_p: 2.0e11   # placeholder
  nu_p: 0.3     # placeholder
  bond: {enabled: true, gap_tolerance: 1.0e-3}
sets:
  top: {layer: {axis: z, side: max}}
  bottom: {layer: {axis: z, side: min}}
walls:
  # Plates touching the lowest layer (z = -rho) and the top layer (z = 9 a + rho).
  - {name: bottom_plate, point: [0, 0, -1.0e-3], normal: [0, 0, 1],
     kn: 1.0e7, friction: 0.0, xi_n: 1.3}
  - {name: top_plate, point: [0, 0, 2.178460969082653e-2], normal: [0, 0, -1],
     velocity: [0, 0, -0.05], kn: 1.0e7, friction: 0.0, xi_n: 1.3}
time: {end: 2.0e-4, dt: auto, safety: 0.8}
output: {directory: out/bcc_plates, snapshot_every: 1000000000}
monitor:
  shortening: {top: top, bottom: bottom, axis: z}
  probe: {position: [9.237604307034013e-3, 0.0, 9.237604307034013e-3]}  # side-face centre, layer 9 of 19
