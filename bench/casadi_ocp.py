"""The planner's OCP (SPEC §3) in CasADi + IPOPT, single and multiple shooting (bench/test extra).

Same problem as ``ppc_ros.planning.ocp_kernels``: Euler reference robot, cost
Σ_{k<N} ℓ(s_k; Q, Q̄) + a_kᵀRa_k + ℓ(s_N; Q_N, Q̄_N) with the heading term
q_θ·2(1 − cos(θ − θ_g))·σ²/(σ² + d²) (σ = heading_weight_radius, d the distance to the
goal); hard constraints |a| ≤ a_max (bounds), |v_k| ≤ v_max, |ω_k| ≤ ω_max,
‖p_k − o_h(t_k)‖ ≥ r_robot + r_h + clearance_margin + τ·s(ċ) (+ s(ċ)²/(2 a_v,max) at k = N;
s = Huber-smoothed max(0, ·) of the closing speed ċ, as in the kernel; constant-velocity
prediction; τ = clearance_closing_time) and the workspace, k = 1..N (no braking
relaxation: from a start IPOPT cannot leave, it reports infeasible).
Single shooting: decision a only, states are expressions. Multiple shooting: decision
(s_0..s_N, a) with the dynamics as equality constraints. IPOPT's ``constr_viol_tol`` is the
planner's ``constraint_tolerance``. CasADi is not a product dependency.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ppc_ros.planning import PlannerSettings
from ppc_ros.planning.ocp_kernels import CLOSING_SMOOTHING

_FAR = 1e3  # padding obstacles sit here with radius 0 (constraint inactive)


@dataclass
class IpoptResult:
    """Outcome of one IPOPT solve (the fields the benchmark compares)."""

    accelerations: np.ndarray
    states: np.ndarray
    status: str
    iterations: int
    cost: float
    solve_time_s: float
    success: bool


class IpoptPlanner:
    """CasADi/IPOPT NMPC with the planner's interface; ``multiple_shooting`` picks the form."""

    def __init__(self, settings: PlannerSettings, max_obstacles: int = 8,
                 multiple_shooting: bool = True, tol: float = 1e-6,
                 max_iter: int = 1000) -> None:
        self.settings = s = settings
        self.n = n = s.horizon
        self.m = max_obstacles
        self.ms = multiple_shooting
        dt = s.dt
        p = ca.SX.sym('p', 8 + 5 * max_obstacles)
        x0 = p[0:5]
        goal = p[5:8]
        a = ca.SX.sym('a', 2 * n)
        if multiple_shooting:
            z = ca.SX.sym('z', 5 * (n + 1))
            states = [z[5 * k:5 * k + 5] for k in range(n + 1)]
            w = ca.vertcat(z, a)
        else:
            states = [x0]
            w = a
        g = []
        lbg = []
        ubg = []
        if multiple_shooting:
            g.append(states[0] - x0)
            lbg += [0.0] * 5
            ubg += [0.0] * 5
        for k in range(n):
            sk = states[k]
            nxt = ca.vertcat(sk[0] + dt * sk[3] * ca.cos(sk[2]), sk[1] + dt * sk[3] * ca.sin(sk[2]),
                             sk[2] + dt * sk[4], sk[3] + dt * a[2 * k], sk[4] + dt * a[2 * k + 1])
            if multiple_shooting:
                g.append(states[k + 1] - nxt)
                lbg += [0.0] * 5
                ubg += [0.0] * 5
            else:
                states.append(nxt)

        sig2 = s.heading_weight_radius ** 2

        def ell(sk, q, qv):
            d2 = (sk[0] - goal[0]) ** 2 + (sk[1] - goal[1]) ** 2
            fade = sig2 / (sig2 + d2) if sig2 > 0.0 else 1.0
            return (q[0] * (sk[0] - goal[0]) ** 2 + q[1] * (sk[1] - goal[1]) ** 2
                    + fade * 2.0 * q[2] * (1.0 - ca.cos(sk[2] - goal[2]))
                    + qv[0] * sk[3] ** 2 + qv[1] * sk[4] ** 2)

        eps = CLOSING_SMOOTHING

        def smooth_max0(c):  # Huber-smoothed max(0, c), as the kernel
            return ca.if_else(c <= 0.0, 0.0,
                              ca.if_else(c < eps, c * c / (2.0 * eps), c - 0.5 * eps))

        cost = 0
        for k in range(n):
            cost += ell(states[k], s.q_pose, s.q_velocity)
            cost += s.r_accel[0] * a[2 * k] ** 2 + s.r_accel[1] * a[2 * k + 1] ** 2
        cost += ell(states[n], s.q_terminal_pose, s.q_terminal_velocity)
        rr = s.robot_radius
        margin = s.clearance_margin
        tau = s.clearance_closing_time
        for k in range(1, n + 1):
            sk = states[k]
            g += [sk[3], sk[4]]
            lbg += [-s.v_max, -s.omega_max]
            ubg += [s.v_max, s.omega_max]
            t = k * dt
            for h in range(max_obstacles):
                o = p[8 + 5 * h: 13 + 5 * h]
                ox = o[0] + o[2] * t
                oy = o[1] + o[3] * t
                dist = ca.sqrt((sk[0] - ox) ** 2 + (sk[1] - oy) ** 2 + 1e-12)
                closing = -((sk[0] - ox) * (sk[3] * ca.cos(sk[2]) - o[2])
                            + (sk[1] - oy) * (sk[3] * ca.sin(sk[2]) - o[3])) / dist
                sm = smooth_max0(closing)
                terminal = sm * sm / (2.0 * s.a_v_max) if k == n and tau > 0.0 else 0.0
                g.append(dist - (rr + margin + o[4] + tau * sm + terminal))
                lbg.append(0.0)
                ubg.append(ca.inf)
            if s.workspace is not None:
                xmin, xmax, ymin, ymax = s.workspace
                g += [sk[0], sk[1]]
                lbg += [xmin + rr, ymin + rr]
                ubg += [xmax - rr, ymax - rr]
        nlp = {'x': w, 'p': p, 'f': cost, 'g': ca.vertcat(*g)}
        opts = {'ipopt.print_level': 0, 'print_time': 0, 'ipopt.sb': 'yes',
                'ipopt.tol': tol, 'ipopt.constr_viol_tol': s.constraint_tolerance,
                'ipopt.max_iter': max_iter, 'ipopt.max_wall_time': 5.0}
        self._solver = ca.nlpsol('ipopt', 'ipopt', nlp, opts)
        self._lbg = np.array(lbg)
        self._ubg = np.array(ubg)
        amax = np.tile([s.a_v_max, s.a_omega_max], n)
        if multiple_shooting:
            self._lbx = np.concatenate([np.full(5 * (n + 1), -np.inf), -amax])
            self._ubx = np.concatenate([np.full(5 * (n + 1), np.inf), amax])
        else:
            self._lbx = -amax
            self._ubx = amax
        self._rollout = ca.Function('rollout', [p, w], [ca.horzcat(*states).T]) \
            if not multiple_shooting else None
        self.reset()

    def reset(self) -> None:
        """Drop the warm start."""
        self._w = None
        self._lam_g = None

    def _states_of(self, w: np.ndarray, p: np.ndarray) -> np.ndarray:
        if self.ms:
            return w[:5 * (self.n + 1)].reshape(self.n + 1, 5)
        return np.array(self._rollout(p, w))

    def plan(self, t: float, pose, velocity, goal, obstacles) -> IpoptResult:
        """Solve from (pose, velocity) towards goal; obstacles (M, 5) with M ≤ max_obstacles."""
        n = self.n
        obs = np.zeros((self.m, 5))
        obs[:, 0:2] = _FAR
        if obstacles is not None and len(obstacles):
            o = np.asarray(obstacles, dtype=float)[:, :5]
            if o.shape[0] > self.m:
                raise ValueError(f'at most {self.m} obstacles, got {o.shape[0]}')
            obs[:o.shape[0]] = o
        x0 = np.concatenate([np.asarray(pose, float), np.asarray(velocity, float)])
        p = np.concatenate([x0, np.asarray(goal, float), obs.ravel()])
        if self._w is None:
            a0 = np.zeros(2 * n)
            if self.ms:
                z0 = np.tile(x0, n + 1)
                w0 = np.concatenate([z0, a0])
            else:
                w0 = a0
        else:
            w0 = self._shifted(self._w, x0)
        args = dict(x0=w0, p=p, lbx=self._lbx, ubx=self._ubx, lbg=self._lbg, ubg=self._ubg)
        t0 = time.perf_counter()
        sol = self._solver(**args)
        elapsed = time.perf_counter() - t0
        stats = self._solver.stats()
        w = np.array(sol['x']).ravel()
        self._w = w
        acc = (w[5 * (n + 1):] if self.ms else w).reshape(n, 2)
        return IpoptResult(accelerations=acc.copy(), states=self._states_of(w, p),
                           status=str(stats['return_status']),
                           iterations=int(stats['iter_count']), cost=float(sol['f']),
                           solve_time_s=elapsed, success=bool(stats['success']))

    def _shifted(self, w: np.ndarray, x0: np.ndarray) -> np.ndarray:
        n = self.n
        if self.ms:
            z = w[:5 * (n + 1)].reshape(n + 1, 5)
            a = w[5 * (n + 1):].reshape(n, 2)
            z = np.vstack([z[1:], z[-1:]])
            z[0] = x0
            a = np.vstack([a[1:], a[-1:]])
            return np.concatenate([z.ravel(), a.ravel()])
        a = w.reshape(n, 2)
        return np.vstack([a[1:], a[-1:]]).ravel()
