"""dfsph's density solve on one state, three ways, in float64 numpy (a measurement, not a test).

    python bench/bench_pressure_solvers.py [--scene statue_in_hot_water] [--steps 3] [--tolerance 1e-4]

The scene (its CI size, --fast's options) is stepped on the CPU; at the state reached, the
density solve of one substep (dfsph.py: v* = v + dt g, the cubic kernel, akinci walls, c = 1) is
run to the same mean density error as dfsph's Jacobi iterations, by
1. Bender & Koschier's Jacobi iterations (pressure only added: what dfsph.py runs);
2. preconditioned conjugate gradients (Jacobi preconditioner, the M-weighted inner product in
   which M A is symmetric for c = 1) on the equality system rho* = rho0 for every water particle
   with rho >= 0.97 rho0 or compressed (a free surface held at zero pressure), negative pressures
   clamped after;
3. MPRGP (Dostal & Schoberl 2005) on the bound-constrained problem the density solve is,
   min 1/2 K^T (M A) K - K^T M e with K >= 0, Jacobi-scaled.
It prints iterations, matrix-vector products (one is two neighbour passes, as one Jacobi
iteration), the error left and the pressures' sum. Neighbours are found by numpy (r_e cells).
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="statue_in_hot_water")
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--tolerance", type=float, default=1e-4, help="mean density error over the water (dfsph's default)")
    ap.add_argument("--max-iterations", type=int, default=300)
    ap.add_argument("--abar", type=float, default=1.0, help="MPRGP's projection step on the scaled problem (< 2 / |A|)")
    a = ap.parse_args(argv)
    from ice_melt_sim.scene.fast import FAST_OVERRIDES
    from ice_melt_sim.solver.simulation import Simulation

    sim = Simulation(a.scene, overrides=list(FAST_OVERRIDES), device="cpu")
    sim.step(a.steps)
    P = sim.model.params
    h, d, rho0, cn, dt = P.support_radius_m, P.d, P.rho0, P.cubic_norm, sim.dt_sub
    n = sim.state.n
    x = sim.state.x.numpy()[:n].astype(np.float64)
    v = sim.state.v.numpy()[:n].astype(np.float64)
    ph = sim.state.phase.numpy()[:n]
    mass = sim.model.mass.numpy()[:n].astype(np.float64)
    water = np.flatnonzero(ph == 1)
    bound = np.flatnonzero((ph == 0) | (ph == 2))
    mb = rho0 * d**3
    keys = np.floor(x / h).astype(np.int64)
    cells = defaultdict(list)
    for i, k in enumerate(map(tuple, keys)):
        cells[k].append(i)
    cells = {k: np.array(c) for k, c in cells.items()}
    IW, J, DX = [], [], []
    off = [(p, q, r) for p in (-1, 0, 1) for q in (-1, 0, 1) for r in (-1, 0, 1)]
    empty = np.empty(0, int)
    for i in water:
        k = keys[i]
        cand = np.concatenate([cells.get((k[0] + o[0], k[1] + o[1], k[2] + o[2]), empty) for o in off])
        dx = x[i] - x[cand]
        m = (np.linalg.norm(dx, axis=1) < h) & (cand != i) & (ph[cand] <= 2)
        IW.append(np.full(m.sum(), i))
        J.append(cand[m])
        DX.append(dx[m])
    IW, J, DX = np.concatenate(IW), np.concatenate(J), np.concatenate(DX)
    R = np.linalg.norm(DX, axis=1)
    q = R / h
    kk = 48 / (np.pi * h**3)
    GW = cn * (np.where(q <= 0.5, kk * q * (3 * q - 2), -kk * (1 - q) ** 2) / (R * h))[:, None] * DX

    def w_cubic(r):
        q = r / h
        k = 8 / (np.pi * h**3)
        return np.where(q >= 1, 0, np.where(q <= 0.5, k * (6 * q**3 - 6 * q**2 + 1), 2 * k * (1 - q) ** 3))

    is_w = ph[J] == 1
    mj = np.where(is_w, mass[J], mb)
    rho = np.zeros(n)
    np.add.at(rho, IW, mj * cn * w_cubic(R))
    rho[water] += mass[water] * cn * w_cubic(0.0)
    gw, gb, g2 = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n)
    np.add.at(gw, IW[is_w], mj[is_w, None] * GW[is_w])
    np.add.at(gb, IW[~is_w], mj[~is_w, None] * GW[~is_w])
    np.add.at(g2, IW[is_w], mass[IW[is_w]] * mass[J[is_w]] * (GW[is_w] ** 2).sum(1))
    den = np.einsum("ij,ij->i", gw + gb, gw + gb) + g2
    alpha = np.where(den > 1e-12 * mass**2 / d**8, 1 / np.maximum(den, 1e-300), 0.0)
    vs = v.copy()
    vs[water] += dt * np.array(sim.scene.gravity_m_s2, float)

    def rate(u):  # D rho / Dt at velocities u (boundaries at theirs)
        out = np.zeros(n)
        np.add.at(out, IW, mj * np.einsum("ij,ij->i", u[IW] - u[J], GW))
        return out

    def push(K):  # the velocity change stiffnesses K make (c = 1)
        t = np.where(is_w, mass[J] * (K[IW] + K[J]), mb * K[IW])
        dv = np.zeros((n, 3))
        np.add.at(dv, IW, -dt * t[:, None] * GW)
        return dv

    def error(K):  # (mean of max(rho* - rho0, 0) / rho0 over the water, largest (rho* - rho0) / rho0)
        u = vs + push(K)
        u[bound] = v[bound]
        e = (rho + dt * rate(u) - rho0)[water] / rho0
        return np.maximum(e, 0).mean(), e.max()

    def A(K):  # dt^2 D rho/Dt of the correction K makes: rho* - rho0 falls by this
        u = push(K)
        u[ph != 1] = 0
        return -dt * rate(u)

    tol = a.tolerance
    rows = []
    # 1. Jacobi (dfsph.py)
    ks = np.zeros(n)
    for it in range(a.max_iterations):
        u = vs + push(ks)
        u[bound] = v[bound]
        e = np.maximum(rho + dt * rate(u) - rho0, 0.0)
        e[ph != 1] = 0
        if it >= 1 and e[water].sum() / rho0 / len(water) <= tol:
            break
        ks += e * alpha / dt**2
    rows.append(("Jacobi (dfsph.py)", it, it, ks))
    # 2. PCG on the equality system
    e0 = rho + dt * rate(vs) - rho0
    e0[ph != 1] = 0
    act = ((e0 > 0) | (rho >= 0.97 * rho0)) & (alpha > 0) & (ph == 1)
    K = np.zeros(n)
    r = np.where(act, e0, 0.0)
    z = r * alpha / dt**2
    p = z.copy()
    rz = (mass * r * z).sum()
    for it in range(a.max_iterations):
        if it >= 1 and error(K)[0] <= tol:
            break
        Ap = np.where(act, A(p), 0.0)
        st = rz / (mass * p * Ap).sum()
        K, r = K + st * p, r - st * Ap
        z = r * alpha / dt**2
        rz2 = (mass * r * z).sum()
        p = z + rz2 / rz * p
        rz = rz2
    rows.append((f"PCG, equality ({int((K < 0).sum())} of {int(act.sum())} negative, clamped)", it, it,
                 np.maximum(K, 0)))
    # 3. MPRGP, Jacobi-scaled: y = s^-1 K
    wm = (ph == 1) & (alpha > 0)
    s = 1 / np.sqrt(np.where(wm, mass * dt**2 / np.where(alpha > 0, alpha, 1), 1.0))

    def a_hat(y):
        return np.where(wm, s * mass * A(np.where(wm, s * y, 0.0)), 0.0)

    b_hat = np.where(wm, s * mass * e0, 0.0)
    y = np.zeros(n)
    g = a_hat(y) - b_hat
    products = 1

    def free(y):
        return wm & (y > 0)

    def phi(y, g):
        return np.where(free(y), g, 0.0)

    p = phi(y, g)
    for it in range(a.max_iterations):
        if it >= 1 and error(np.where(wm, s * y, 0))[0] <= tol:
            break
        f, beta = phi(y, g), np.where(wm & ~free(y), np.minimum(g, 0.0), 0.0)
        f_red = np.where(free(y), np.minimum(y / a.abar, f), 0.0)
        if (beta**2).sum() <= (f_red * f).sum():
            Ap = a_hat(p)
            products += 1
            pap = (p * Ap).sum()
            st = (g * p).sum() / pap
            pos = (p > 0) & wm
            st_free = (y[pos] / p[pos]).min() if pos.any() else np.inf
            if st <= st_free:  # a conjugate gradient step
                y, g = y - st * p, g - st * Ap
                f2 = phi(y, g)
                p = f2 - (f2 * Ap).sum() / pap * p
            else:  # expansion: to the bound, then a projected gradient step
                y, g = y - st_free * p, g - st_free * Ap
                y = np.where(wm, np.maximum(y - a.abar * phi(y, g), 0.0), 0.0)
                g = a_hat(y) - b_hat
                products += 1
                p = phi(y, g)
        else:  # proportioning: release the bound where the gradient pulls away from it
            Ad = a_hat(beta)
            products += 1
            y, g = y - (g * beta).sum() / (beta * Ad).sum() * beta, g - (g * beta).sum() / (beta * Ad).sum() * Ad
            p = phi(y, g)
    rows.append(("MPRGP, K >= 0", it, products, np.where(wm, s * y, 0)))
    print(f"{a.scene}: {len(water)} water, {len(bound)} boundary, dt {dt * 1e3:.3f} ms, tolerance {tol:g}")
    print("| solver | iterations | matrix-vector products | mean error | largest (rho* - rho0) / rho0 | sum K |")
    print("|---|---|---|---|---|---|")
    for name, it, prod, k in rows:
        mean, top = error(k)
        print(f"| {name} | {it} | {prod} | {mean:.2e} | {top:.2e} | {k.sum():.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
