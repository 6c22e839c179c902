"""PANOC for min f(u) subject to lo ≤ u ≤ hi, compiled with numba (Stella et al. 2017, OpEn).

One iteration at the iterate u with step γ:

* forward-backward step  ū = Π(u − γ∇f(u)),  fixed-point residual r = u − ū,
  R_γ(u) = r/γ (stop when ‖R_γ‖∞ ≤ tol);
* γ backtracks (L ← 2L, γ ← γ/2, σ ← 2σ, L-BFGS memory cleared) while the quadratic upper
  bound fails: f(ū) > f(u) − ∇f(u)ᵀr + (L/2)‖r‖² + 1e-6·|f(u)|;
* L-BFGS direction on the residual, d = −H r, with pairs s = u − u₋, y = r − r₋ accepted
  only when yᵀs ≥ 1e-8·‖r‖·‖s‖² (cautious BFGS);
* line search on the forward-backward envelope
  φ_γ(u) = f(u) − ∇f(u)ᵀr + ‖r‖²/(2γ): u⁺ = (1 − τ)ū + τ(u + d), τ = 1, ½, … accepted when
  φ_γ(u⁺) ≤ φ_γ(u) − σ‖r‖², σ = (1 − γL)/(4γ); if no τ ≥ 2⁻¹⁰ is accepted, u⁺ = ū (τ = 0,
  always a descent step when L is a valid local Lipschitz constant).
Details: docs/planner.md, "Code notes".
"""

from __future__ import annotations

import math

from numba import njit

from ppc_ros.planning.clock import monotonic

# Status codes (the Python layer maps them to strings).
CONVERGED = 0
MAX_ITERATIONS = 1
TIME_LIMIT = 2
NOT_FINITE = 3

# Rows of the (N_VEC, n) scratch array the solver uses.
N_VEC = 11
# Entries of the info output array.
INFO_STATUS, INFO_ITERATIONS, INFO_RESIDUAL, INFO_COST, INFO_GAMMA, INFO_DAMPING = 0, 1, 2, 3, 4, 5
N_INFO = 6

# Reassociation lets numba vectorise the dot products and norms (L-BFGS two-loop recursion,
# residual norms); no flag that assumes finite values (the solver checks for NaN/inf), and no
# 'contract': fused multiply-adds across inlined callees made the numbers depend on whether
# the callees were compiled in the process or loaded from the cache (docs/planner.md).
_FASTMATH = {'reassoc'}

_GAMMA_L = 0.95
_MAX_BACKTRACK = 40
_MAX_LINE_SEARCH = 10
# Levenberg–Marquardt damping μ of a Newton-type direction (relative to L): start, bounds,
# factor after a full step (τ = 1 accepted) and after a shortened or rejected one
DAMPING_START = 1e-3
_DAMPING_MIN = 1e-12
_DAMPING_MAX = 1e3
_DAMPING_DOWN = 1.0 / 3.0
_DAMPING_UP = 4.0


@njit(cache=True, fastmath=_FASTMATH)
def lbfgs_direction(r, d, mem_s, mem_y, mem_rho, mem_alpha, count, newest):
    """d = −H r by the two-loop recursion over the ``count`` stored pairs."""
    m = mem_s.shape[0]
    n = r.shape[0]
    for i in range(n):
        d[i] = r[i]
    if count > 0:
        j = newest
        for _ in range(count):
            a = 0.0
            for i in range(n):
                a += mem_s[j, i] * d[i]
            a *= mem_rho[j]
            mem_alpha[j] = a
            for i in range(n):
                d[i] -= a * mem_y[j, i]
            j = (j - 1) % m
        sy = 1.0 / mem_rho[newest]
        yy = 0.0
        for i in range(n):
            yy += mem_y[newest, i] * mem_y[newest, i]
        h0 = sy / yy
        for i in range(n):
            d[i] *= h0
        j = (newest - count + 1) % m
        for _ in range(count):
            b = 0.0
            for i in range(n):
                b += mem_y[j, i] * d[i]
            b *= mem_rho[j]
            for i in range(n):
                d[i] += mem_s[j, i] * (mem_alpha[j] - b)
            j = (j + 1) % m
    for i in range(n):
        d[i] = -d[i]

@njit(cache=True, fastmath=_FASTMATH)
def forward_backward(u, g, lo, hi, gamma, u_half, r):
    """ū = Π(u − γg), r = u − ū; returns (‖r‖², rᵀg, ‖r‖∞)."""
    rr = 0.0
    rg = 0.0
    rinf = 0.0
    for i in range(u.shape[0]):
        z = u[i] - gamma * g[i]
        if z < lo[i]:
            z = lo[i]
        elif z > hi[i]:
            z = hi[i]
        u_half[i] = z
        ri = u[i] - z
        r[i] = ri
        rr += ri * ri
        rg += ri * g[i]
        a = abs(ri)
        if a > rinf:
            rinf = a
    return rr, rg, rinf


@njit(cache=True)
def _no_direction(u, g, r, lo, hi, gamma, damping, data, work, d):
    """Placeholder of :func:`make_panoc`'s ``direction`` (never called)."""
    return None


def make_panoc(cost, cost_grad, cache: bool = True, direction=None):
    """Compile a box-constrained PANOC solver for the given numba cost functions.

    Returns ``panoc(u, lo, hi, data, work, vec, mem_s, mem_y, mem_rho, mem_alpha, tol,
    max_iterations, deadline, info) -> status`` where ``u`` (n,) is the initial guess and
    is overwritten with the solution, ``vec`` is (N_VEC, n) scratch, ``mem_s``/``mem_y`` are
    (m, n) L-BFGS memory (m ≥ 1; m = the memory length), ``mem_rho``/``mem_alpha`` (m,),
    ``deadline`` an absolute ``monotonic()`` time (s; ≤ 0: none) and ``info`` (N_INFO,)
    receives status, iterations, ‖R_γ‖∞, f(u), γ and the final damping μ.

    ``direction`` (optional, numba): ``direction(u, g, r, lo, hi, gamma, damping, data, work,
    d)`` writes a Newton-type direction into ``d`` instead of L-BFGS — a step towards the
    minimiser of a local model with Hessian approximation H + damping·I (Levenberg–Marquardt),
    the components the projection clips set to −r. The damping is μ·L, μ read from
    ``info[INFO_DAMPING]`` at the start (≤ 0: DAMPING_START), divided by 3 after a full step
    (τ = 1 accepted) and multiplied by 4 otherwise.
    """
    use_direction = direction is not None
    if direction is None:
        direction = _no_direction

    @njit(cache=cache, fastmath=_FASTMATH)
    def panoc(u, lo, hi, data, work, vec, mem_s, mem_y, mem_rho, mem_alpha, tol,
              max_iterations, deadline, info):
        n = u.shape[0]
        m = mem_s.shape[0]
        g = vec[0]
        u_half = vec[1]
        r = vec[2]
        u_prev = vec[3]
        r_prev = vec[4]
        d = vec[5]
        u_new = vec[6]
        g_new = vec[7]
        u_half_new = vec[8]
        r_new = vec[9]
        tmp = vec[10]

        for i in range(n):
            if u[i] < lo[i]:
                u[i] = lo[i]
            elif u[i] > hi[i]:
                u[i] = hi[i]
        f = cost_grad(u, data, work, g)
        info[INFO_ITERATIONS] = 0.0
        info[INFO_RESIDUAL] = math.inf
        info[INFO_COST] = f
        info[INFO_GAMMA] = 0.0
        if not math.isfinite(f):
            info[INFO_STATUS] = NOT_FINITE
            return NOT_FINITE
        gnorm2 = 0.0
        for i in range(n):
            gnorm2 += g[i] * g[i]
        if not math.isfinite(gnorm2):
            info[INFO_STATUS] = NOT_FINITE
            return NOT_FINITE

        # Lipschitz estimate by a finite difference of the gradient.
        dd = 0.0
        for i in range(n):
            h = max(1e-6 * abs(u[i]), 1e-6)
            tmp[i] = u[i] + h
            dd += h * h
        cost_grad(tmp, data, work, g_new)
        dg = 0.0
        for i in range(n):
            dg += (g_new[i] - g[i]) ** 2
        lip = math.sqrt(dg / dd)
        if not math.isfinite(lip) or lip < 1e-6:
            lip = 1e-6
        gamma = _GAMMA_L / lip
        sigma = (1.0 - _GAMMA_L) / (4.0 * gamma)

        count = 0
        newest = m - 1
        mu = info[INFO_DAMPING] if info[INFO_DAMPING] > 0.0 else DAMPING_START
        longest = 0.0
        t_last = 0.0
        status = MAX_ITERATIONS
        rinf = math.inf
        f_half = f
        it = 0
        while True:
            rr, rg, rinf = forward_backward(u, g, lo, hi, gamma, u_half, r)
            f_half = cost(u_half, data, work)
            nbt = 0
            while (f_half > f - rg + 0.5 * lip * rr + 1e-6 * abs(f)
                   and nbt < _MAX_BACKTRACK and rr > 0.0
                   and not (deadline > 0.0 and nbt > 0 and monotonic() >= deadline)):
                lip *= 2.0
                gamma *= 0.5
                sigma *= 2.0
                count = 0
                rr, rg, rinf = forward_backward(u, g, lo, hi, gamma, u_half, r)
                f_half = cost(u_half, data, work)
                nbt += 1
            if not math.isfinite(f_half):
                status = NOT_FINITE
                break
            if rinf / gamma <= tol:
                status = CONVERGED
                break
            if it >= max_iterations:
                status = MAX_ITERATIONS
                break
            if deadline > 0.0:
                # stop when another iteration as long as the longest so far would overrun
                now = monotonic()
                if it > 0:
                    longest = max(longest, now - t_last)
                t_last = now
                if now + longest >= deadline:
                    status = TIME_LIMIT
                    break
            it += 1
            fbe = f - rg + 0.5 * rr / gamma

            if use_direction:
                direction(u, g, r, lo, hi, gamma, mu * lip, data, work, d)
            else:
                if it > 1:
                    # L-BFGS memory update with the last step
                    ss = 0.0
                    sy = 0.0
                    j = (newest + 1) % m
                    for i in range(n):
                        si = u[i] - u_prev[i]
                        yi = r[i] - r_prev[i]
                        mem_s[j, i] = si
                        mem_y[j, i] = yi
                        ss += si * si
                        sy += si * yi
                    if ss > 0.0 and sy >= 1e-8 * math.sqrt(rr) * ss:
                        mem_rho[j] = 1.0 / sy
                        newest = j
                        if count < m:
                            count += 1
                lbfgs_direction(r, d, mem_s, mem_y, mem_rho, mem_alpha, count, newest)

            tau = 1.0
            accepted = False
            for _ in range(_MAX_LINE_SEARCH + 1):
                for i in range(n):
                    u_new[i] = (1.0 - tau) * u_half[i] + tau * (u[i] + d[i])
                f_new = cost_grad(u_new, data, work, g_new)
                if math.isfinite(f_new):
                    rr_n, rg_n, _ = forward_backward(u_new, g_new, lo, hi, gamma,
                                                     u_half_new, r_new)
                    fbe_new = f_new - rg_n + 0.5 * rr_n / gamma
                    if fbe_new <= fbe - sigma * rr:
                        accepted = True
                        break
                tau *= 0.5
            if use_direction:
                if accepted and tau == 1.0:
                    mu = max(mu * _DAMPING_DOWN, _DAMPING_MIN)
                else:
                    mu = min(mu * _DAMPING_UP, _DAMPING_MAX)
            if not accepted:
                for i in range(n):
                    u_new[i] = u_half[i]
                f_new = cost_grad(u_new, data, work, g_new)
            for i in range(n):
                u_prev[i] = u[i]
                r_prev[i] = r[i]
                u[i] = u_new[i]
                g[i] = g_new[i]
            f = f_new
            if not math.isfinite(f):
                status = NOT_FINITE
                break

        if status != NOT_FINITE:
            for i in range(n):
                u[i] = u_half[i]
            f = f_half
        info[INFO_STATUS] = status
        info[INFO_ITERATIONS] = it
        info[INFO_RESIDUAL] = rinf / gamma
        info[INFO_COST] = f
        info[INFO_GAMMA] = gamma
        info[INFO_DAMPING] = mu
        return status

    return panoc
