"""The Voigt (affine) elastic constants of a bonded packing from its own bonds.

Voigt's hypothesis (paper Section 4.2) moves every particle with the macroscopic strain and
keeps it from rotating; the paper's Eq. 44-48 then average over an isotropic fabric with one
mean square radius (Eq. 59). Here the same hypothesis is evaluated on the packing's actual bonds:
a bond between centres x_i and x_j (branch d = x_j - x_i, length l, direction n) stretches by
n.eps.d = l n.eps.n and shears by (I - n n).eps.d, so the stored energy is
  W = (1 / 2V) sum_c l^2 [k_n (n.eps.n)^2 + k_t (|eps.n|^2 - (n.eps.n)^2)] = eps : C : eps / 2,
with V the specimen's volume. C is the affine stiffness of this network: by the principle of
minimum potential energy no displacement field stiffer than the affine one exists, so the
measured E along an axis can only lie below E of C (the non-affine part of the motion relaxes
it). Comparing C's E with the statistical formula separates what the packing's geometry does
(fabric, the correlation of radius and coordination) from what the non-affine motion does.
"""
import numpy as np


def bonded_pairs(x, r, gap_tolerance, chunk=512):
    """Pairs (i, j), i < j, whose gap |x_j - x_i| - r_i - r_j is at most gap_tolerance (r_i +
    r_j) / 2: the solver's bond rule (ContactStore::create_bonds). x (N, 3), r (N,)."""
    x, r = np.asarray(x, float), np.asarray(r, float)
    order = np.argsort(x[:, 2], kind="stable")
    xs, rs = x[order], r[order]
    z = xs[:, 2]
    reach = 2 * r.max() * (1 + 0.5 * gap_tolerance)
    out = []
    for start in range(0, len(r), chunk):
        stop = min(len(r), start + chunk)
        hi = int(np.searchsorted(z, z[stop - 1] + reach, side="right"))
        d = np.linalg.norm(xs[start:stop, None, :] - xs[None, start:hi, :], axis=2)
        ra, rb = rs[start:stop, None], rs[None, start:hi]
        ii, jj = np.nonzero(d - ra - rb <= gap_tolerance * 0.5 * (ra + rb))
        ii, jj = ii + start, jj + start
        keep = jj > ii
        a, b = order[ii[keep]], order[jj[keep]]
        out.append(np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1))
    pairs = np.concatenate(out) if out else np.zeros((0, 2), int)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


VOIGT_INDEX = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)]  # 11 22 33 23 13 12


def affine_stiffness(branches, kn, kt, volume):
    """The 6 x 6 stiffness (Voigt notation, engineering shear strains) of the affine field over
    the given branch vectors (M, 3), each a spring pair k_n, k_t; volume in m^3, result in Pa."""
    d = np.asarray(branches, float)
    l2 = np.einsum("ci,ci->c", d, d)
    n = d / np.sqrt(l2)[:, None]
    delta = np.eye(3)
    nnnn = np.einsum("c,ci,cj,ck,cl->ijkl", l2, n, n, n, n)
    nn = np.einsum("c,cj,cl->jl", l2, n, n)
    # k_t (delta_ik n_j n_l - n_i n_j n_k n_l), symmetrised in (ij), (kl).
    shear = 0.25 * (np.einsum("ik,jl->ijkl", delta, nn) + np.einsum("jk,il->ijkl", delta, nn) +
                    np.einsum("il,jk->ijkl", delta, nn) + np.einsum("jl,ik->ijkl", delta, nn))
    c4 = (kn * nnnn + kt * (shear - nnnn)) / volume
    c = np.empty((6, 6))
    for a, (i, j) in enumerate(VOIGT_INDEX):
        for b, (k, m) in enumerate(VOIGT_INDEX):
            c[a, b] = c4[i, j, k, m]
    return c


def axial_constants(c, axis=2):
    """Young's modulus along the axis and Poisson's ratio (the mean of the two lateral ones) of
    the stiffness c under uniaxial stress. The strain of a unit stress is solved in the least-
    squares sense: a network without shear stiffness (central springs on a cubic lattice) has a
    singular c, and uniaxial stress along a cube axis is still in its range."""
    stress = np.zeros(6)
    stress[axis] = 1.0
    eps = np.linalg.lstsq(c, stress, rcond=None)[0]
    lateral = [k for k in range(3) if k != axis]
    return 1.0 / eps[axis], -0.5 * sum(eps[k] for k in lateral) / eps[axis]


def isotropic_voigt(kn, kt, contacts, mean_l2, volume):
    """The closed form of Voigt's estimate over an isotropic fabric (the average over directions
    of the sums above): with A = N <l^2> / V, lambda = A (k_n - k_t) / 15 and mu = A (2 k_n +
    3 k_t) / 30, so E = A k_n (2 + 3a) / (3 (4 + a)) with a = k_t / k_n, and nu = (1 - a) /
    (4 + a). For checking affine_stiffness and for comparison."""
    a = kt / kn
    return (kn * contacts * mean_l2 * (2 + 3 * a) / (3 * volume * (4 + a)), (1 - a) / (4 + a))
