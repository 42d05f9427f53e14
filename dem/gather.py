"""The per-element gather shared by the element pass and the plasticity trial pass."""
import numpy as np

from .jit import njit
from .model import AF_Q, AF_SIGN, BC_ST
from .state import BF_FX, BF_FY, BF_NX, BF_NY, BS_SIG, BS_TAU, LINKED

#: the antisymmetric part w of ``T^-1 R`` that :func:`average_stress` moves onto the external face
#: (:data:`dem.surface.MOMENT_TO_FACE`) is gated smoothly, ``w^3 / (w^2 + w0^2)`` with ``w0`` this
#: fraction of ``|T^-1 R|``: the round-off of the single-precision bond constants (about 1e-7 of the
#: stress in the patch tests) is left out, and no w is missed by more than ``w0 / 2``
ANTISYM_NOISE = 1e-6


@njit(inline="always")
def gather(i, adj_ptr, adj_b, adj_f, adj_nb, bcon, bf, plastic, Mi, mt, bst, status):
    """Net bond force, moment and the sums of (5) of element i: (Fx, Fy, M, Rxx, Ryy, Rxy) with
    ``R = sum_j q n (x) f`` (``Rxy`` its symmetric part; the antisymmetric part is ``M / 2``).
    :func:`average_stress` turns them into the element's average stress.

    The arrays of :class:`dem.model.Topology` and the bond and plastic state come one by one
    (inside a parallel region numba takes no bundle of arrays; see :mod:`dem.kernels`).
    ``plastic``: the bond forces ``bf`` are elastic trial forces;
    each is corrected on the fly by the matched rule (19)-(21), ``f' = M_k f + (1 - M_k) m_k S n``
    with k the end of smaller M (ties: the bond's i), and the bond's owner (its i) stores the
    corrected pair stresses in ``bst``. Both ends compute the same corrected force (Newton's
    third law); nobody else reads ``bst`` in this pass, so this is race-free. ``status``: the pair
    states (fracture, :mod:`dem.fracture`; empty without): an unlinked pair is not corrected (it
    carries what its contact law allows, and ``bst`` keeps its elastic history)."""
    Fx = 0.0
    Fy = 0.0
    M = 0.0
    sxx = 0.0
    syy = 0.0
    sxy = 0.0
    Mii = Mi[i] if plastic else 1.0
    iu = np.uint64(i)  # (unsigned indices: no negative-index wraparound code)
    for ks in range(adj_ptr[iu], adj_ptr[iu + np.uint64(1)]):
        k = np.uint64(ks)
        b = np.uint64(adj_b[k])
        sg = adj_f[k, AF_SIGN]
        q = adj_f[k, AF_Q]
        ex = bf[b, BF_NX]
        ey = bf[b, BF_NY]
        bfx = bf[b, BF_FX]
        bfy = bf[b, BF_FY]
        if plastic:
            # int64 on both branches (a prange index may be unsigned: mixing it with int32
            # would unify to float)
            j = np.int64(adj_nb[k])
            Mk = min(Mii, Mi[j])
            if Mk < 1.0 and status.shape[0] > 0 and status[b] != LINKED:
                Mk = 1.0
            if Mk < 1.0:
                ii = np.int64(i)
                a = ii if sg > 0.0 else j
                c = j if sg > 0.0 else ii
                kk = a if Mi[a] <= Mi[c] else c
                mst = (1.0 - Mk) * mt[kk] * bcon[b, BC_ST]
                bfx = Mk * bfx + mst * ex
                bfy = Mk * bfy + mst * ey
                if sg > 0.0:
                    bst[b, BS_SIG] = (bst[b, BS_SIG] - mt[kk]) * Mk + mt[kk]
                    bst[b, BS_TAU] = bst[b, BS_TAU] * Mk
        Fx += sg * bfx
        Fy += sg * bfy
        # S tau = f . t with t = (-ey, ex): the moment q S tau has the same sign on both ends
        qfx = q * bfx
        qfy = q * bfy
        M += ex * qfy - ey * qfx
        # average stress (5): (q / V) n (x) f, the xy part symmetrised
        sxx += ex * qfx
        syy += ey * qfy
        sxy += 0.5 * (ex * qfy + ey * qfx)
    return Fx, Fy, M, sxx, syy, sxy


@njit(inline="always")
def average_stress(i, r, fax, fay, fixm, Vinv, cslot, tinv, qn):
    """Average stress (sxx, syy, sxy) of element i from its gathered sums ``r`` = (Fx, Fy, M,
    Rxx, Ryy, Rxy) of :func:`gather`: (5), ``R / V``, on a closed cell; on a cell that its bonds
    do not close (``cslot[i] >= 0``, :mod:`dem.surface`) the least-squares stress
    ``T^-1 (R + q_e n_e (x) F_e + n_e (x) g)`` with F_e the force on its external face: the applied
    force (``fax``, ``fay``) on free components and, on prescribed ones (``fixm`` bits 1, 2), the
    support reaction, so that the face carries minus the bond force sum there; g = 0 by default
    (sym of T^-1 (...)), or with :data:`dem.surface.MOMENT_TO_FACE` the g of least norm that makes
    it symmetric (the moment that the slaved rotation leaves unbalanced)."""
    Fx, Fy, M, rxx, ryy, rxy = r
    c = cslot[i]
    if c < 0:
        vi = Vinv[i]
        return rxx * vi, ryy * vi, rxy * vi
    fx = -Fx if fixm & 1 else fax
    fy = -Fy if fixm & 2 else fay
    qx = qn[c, 0]
    qy = qn[c, 1]
    Rxx = rxx + qx * fx
    Ryy = ryy + qy * fy
    Rxy = rxy + 0.5 * M + qx * fy
    Ryx = rxy - 0.5 * M + qy * fx
    a = tinv[c, 0]
    b = tinv[c, 1]
    e = tinv[c, 2]
    # G = T^-1 R; its antisymmetric part w = G_yx - G_xy (the moment that the slaved rotation
    # leaves unbalanced) is moved onto the external face: sigma = sym(G) - w C, the symmetric
    # T^-1 (R + n_e (x) g) of least |g| (tinv[c, 3:6] = C, dem.surface.MOMENT_TO_FACE; C = 0, the
    # default: sigma = sym(G)); the correction vanishes where G is symmetric
    gxy = a * Rxy + e * Ryy
    gyx = e * Rxx + b * Ryx
    w = gyx - gxy
    gxx = a * Rxx + e * Ryx
    gyy = e * Rxy + b * Ryy
    # the round-off gate (ANTISYM_NOISE): w^3 / (w^2 + w0^2)
    den = w * w + ANTISYM_NOISE * ANTISYM_NOISE * (gxx * gxx + gyy * gyy + gxy * gxy + gyx * gyx)
    wg = w * w * w / den if den > 0.0 else 0.0
    # (the sums in the old order: with C = 0, dem.surface.MOMENT_TO_FACE off, bit-identical to sym(G))
    return (gxx - wg * tinv[c, 3], gyy - wg * tinv[c, 4],
            0.5 * (a * Rxy + e * Ryy + e * Rxx + b * Ryx) - wg * tinv[c, 5])
