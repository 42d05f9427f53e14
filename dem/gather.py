"""The per-element gather shared by the element pass and the plasticity trial pass."""
import numpy as np

from .jit import njit


@njit(inline="always")
def gather(i, adj_ptr, adj_b, adj_f, bf, Vinv, plastic, pl):
    """Net bond force, moment and average stress (5) of element i: (Fx, Fy, M, sxx, syy, sxy).

    ``plastic``: ``pl = (adj_nb, Mi, mt, bcon, bst)``; the bond forces ``bf`` are elastic trial
    forces; each is corrected on the fly
    by the matched rule (19)-(21), ``f' = M_k f + (1 - M_k) m_k S n`` with k the end of smaller
    M (ties: the bond's i), and the bond's owner (its i) stores the corrected pair stresses in
    ``bst``. Both ends compute the same corrected force (Newton's third law); nobody else reads
    ``bst`` in this pass, so this is race-free."""
    adj_nb, Mi, mt, bcon, bst = pl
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
        sg = adj_f[k, 0]
        q = adj_f[k, 1]
        ex = bf[b, 0]
        ey = bf[b, 1]
        bfx = bf[b, 2]
        bfy = bf[b, 3]
        if plastic:
            # int64 on both branches (a prange index may be unsigned: mixing it with int32
            # would unify to float)
            j = np.int64(adj_nb[k])
            Mk = min(Mii, Mi[j])
            if Mk < 1.0:
                ii = np.int64(i)
                a = ii if sg > 0.0 else j
                c = j if sg > 0.0 else ii
                kk = a if Mi[a] <= Mi[c] else c
                mst = (1.0 - Mk) * mt[kk] * bcon[b, 5]
                bfx = Mk * bfx + mst * ex
                bfy = Mk * bfy + mst * ey
                if sg > 0.0:
                    bst[b, 1] = (bst[b, 1] - mt[kk]) * Mk + mt[kk]
                    bst[b, 2] = bst[b, 2] * Mk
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
    vi = Vinv[i]
    return Fx, Fy, M, sxx * vi, syy * vi, sxy * vi
