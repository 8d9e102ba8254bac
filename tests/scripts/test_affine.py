#!/usr/bin/python3
"""scripts/reproduce/affine.py, the Voigt (affine) stiffness of a packing's own bonds: the bond
search against a brute-force one, the stiffness of an isotropic set of directions against the
closed form, and a simple-cubic lattice against its exact stiffness.

usage: test_affine.py --source DIR
"""
import argparse
import os
import sys
import unittest

import numpy as np

affine = None  # scripts/reproduce/affine.py, imported from --source


class BondSearch(unittest.TestCase):
    def test_matches_brute_force(self):
        rng = np.random.default_rng(7)
        x = rng.uniform(0, 0.01, size=(600, 3))
        r = rng.uniform(0.4e-3, 0.9e-3, size=600)
        for tol in (0.0, 0.05, 0.3):
            d = np.linalg.norm(x[:, None] - x[None], axis=2)
            gap = d - r[:, None] - r[None]
            i, j = np.nonzero(np.triu(gap <= tol * 0.5 * (r[:, None] + r[None]), k=1))
            want = np.stack([i, j], axis=1)
            got = affine.bonded_pairs(x, r, tol, chunk=64)
            self.assertGreater(len(want), 100, tol)
            np.testing.assert_array_equal(got, want[np.lexsort((want[:, 1], want[:, 0]))])


class Stiffness(unittest.TestCase):
    def test_isotropic_directions_give_the_closed_form(self):
        # A Fibonacci sphere: directions isotropic to O(1/N).
        n = 20001
        k = np.arange(n) + 0.5
        phi, theta = np.arccos(1 - 2 * k / n), np.pi * (1 + 5 ** 0.5) * k
        d = 2e-3 * np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi),
                             np.cos(phi)], axis=1)
        for a in (0.0, 0.3, 1.0):
            c = affine.affine_stiffness(d, 1e7, a * 1e7, 1e-4)
            e_want, nu_want = affine.isotropic_voigt(1e7, a * 1e7, n, 4e-6, 1e-4)
            for axis in range(3):
                e, nu = affine.axial_constants(c, axis)
                self.assertAlmostEqual(e / e_want, 1.0, delta=1e-6)
                self.assertAlmostEqual(nu, nu_want, delta=1e-6)
            np.testing.assert_allclose(c, c.T, rtol=0, atol=1e-9 * abs(c).max())

    def test_simple_cubic_lattice(self):
        # m^3 spheres of radius rho touching along the axes, bonds to nearest neighbours only:
        # along z, (m - 1) m^2 springs of length 2 rho in the volume (2 rho m)^3; no Poisson
        # effect, E_z = C_zz = (m - 1) m^2 (2 rho)^2 k_n / (2 rho m)^3.
        m, rho, kn = 5, 1e-3, 1e8
        g = np.arange(m) * 2 * rho
        x = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
        pairs = affine.bonded_pairs(x, np.full(len(x), rho), 1e-6)
        self.assertEqual(len(pairs), 3 * (m - 1) * m * m)
        volume = (2 * rho * m) ** 3
        c = affine.affine_stiffness(x[pairs[:, 1]] - x[pairs[:, 0]], kn, 0.0, volume)
        e, nu = affine.axial_constants(c)
        self.assertAlmostEqual(e / ((m - 1) * m * m * (2 * rho) ** 2 * kn / volume), 1.0,
                               delta=1e-12)
        self.assertAlmostEqual(nu, 0.0, delta=1e-12)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--source", required=True)
    args, rest = ap.parse_known_args()
    sys.path.insert(0, os.path.join(args.source, "scripts"))
    from reproduce import affine  # noqa: E402,F811
    unittest.main(argv=[sys.argv[0]] + rest)
