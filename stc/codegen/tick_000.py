"""One whole tick of the 000 controller as a CasADi SX graph, its state included.

``build_tick_000`` mirrors ``SurfaceTreatment.step`` (stc/papers/p000_polishing/controller.py) line
for line: sigma and phi, the switching-gain law, the three levels, the pinv answer and the
integration into the velocity command. Everything the controller keeps between ticks is a flat
state vector (:mod:`stc.codegen.layout`), so the graph is a pure function::

    (t, q, qd, wrench, ref, state) -> (cmd, qdd, state_next, phi, gain, valid, info)

``ref = [t0, start(6), center(2), a0]`` is fixed at ``reset`` (the controller's ``start`` and
``t0``, the circle centre and start angle); the pose reference of the tick is computed in the
graph from ``t``, exactly as ``SurfaceTreatment.reference``. ``info = [sigma(3), pose(6),
pose_ref(6), residuals(3)]``. ``valid`` is the certificate of :mod:`stc.codegen.solve_000`: where
it is 0 the outputs are meaningless and the caller must run the Python tick instead.

The parameters (gains, Ts, rtol, the robot) are constants of the graph: a new set of parameters
is a new C source, hence a new entry of the compile cache.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from stc.codegen.layout import TickLayout
from stc.codegen.solve_000 import solve_000, task_space_factors
from stc.errors import ConfigError

SUPPORTED_LAWS = ("m5", "fsg")
IN_NAMES = ("t", "q", "qd", "wrench", "ref", "state")
OUT_NAMES = ("cmd", "qdd", "state_next", "phi", "gain", "valid", "info")
REF_SIZE = 10
INFO_SIZE = 18
H_ROWS = (2, 3, 4)  # 000 eq. (26), as in surface_treatment.H_ROWS


@dataclass(frozen=True)
class Tick000Graph:
    """The CasADi function of one tick and the layout of its state vector."""

    function: ca.Function
    layout: TickLayout
    rtol: float


def check_supported(params) -> None:
    """Raise ``ConfigError`` for a gain law the graph does not implement."""
    law = params.gains.law
    if law not in SUPPORTED_LAWS:
        raise ConfigError(
            "controller.gains.law",
            f"the compiled 000 tick supports {SUPPORTED_LAWS}, got {law!r}",
        )


def _wrap(a: ca.SX) -> ca.SX:
    """``(a + pi) % (2 pi) - pi`` with numpy's floored remainder (C's fmod truncates)."""
    two_pi = 2.0 * np.pi
    m = ca.fmod(a + np.pi, two_pi)
    return ca.if_else(m < 0, m + two_pi, m) - np.pi


def _backward(x: ca.SX, prev: ca.SX, first: ca.SX, Ts: float) -> ca.SX:
    """``(x - prev) / Ts``, 0 at the first sample (000 pseudo-code lines 4-7)."""
    return ca.if_else(first, ca.SX.zeros(x.shape), (x - prev) / Ts)


def _gain(gp, Ts: float, phi: ca.SX, st: dict, layout: TickLayout) -> tuple[ca.SX | ca.DM, dict]:
    """The switching gain ``g`` of ``SwitchingGain.update`` and the law's new state."""
    W = ca.DM(np.asarray(gp.W, dtype=float))
    if gp.law == "fsg":  # 000 eq. (10): fixed u+, g = Wbar u+
        return ca.DM(np.asarray(gp.W, dtype=float) * gp.u_plus), {}
    w = layout.window  # M5, 000 eq. (17) relaxed over `relax` samples; per row: line 11
    old = ca.reshape(st["signs"], 3, w)  # column j = sample j, oldest first
    window = ca.horzcat(old[:, 1:], ca.sign(phi))
    crossed = [ca.logic_and(ca.mmax(window[i, :]) > 0, ca.mmin(window[i, :]) < 0) for i in range(3)]
    # sign(phi(k)) sign(phi(k-1)) of eq. (17): 0 on the surface (or a padded sample) leaves u+
    on_surface = [window[i, w - 1] * window[i, w - 2] == 0 for i in range(3)]
    step = [
        ca.if_else(c, -1.0, ca.if_else(z, 0.0, 1.0))
        for c, z in zip(crossed, on_surface, strict=True)
    ]
    if not gp.per_row:  # one u+: down if every row crossed, up if any row needs more
        all_crossed = ca.logic_and(ca.logic_and(crossed[0], crossed[1]), crossed[2])
        step = [ca.if_else(all_crossed, -1.0, ca.mmax(ca.vertcat(*step)))]
    adapted = ca.fabs(st["adapted"] + (Ts * gp.mu) * ca.vertcat(*step))
    g = adapted * gp.u_plus if gp.per_row else adapted * W
    new = {
        "adapted": adapted,
        "signs": ca.reshape(window, 3 * w, 1),
        "count": st["count"] + 1,
    }
    return g, new


def _reference(params, t: ca.SX, ref: ca.SX) -> ca.SX:
    """``SurfaceTreatment.reference(t)``: the start pose, its x-y on the circle after a wait."""
    start = ref[1:7]
    if params.fixed_point:
        return start
    tau = ca.fmax(0.0, t - ref[0] - params.circle_start_s)
    a = ref[9] + 2.0 * math.pi * tau / params.period
    xy = ref[7:9] + params.radius * ca.vertcat(ca.cos(a), ca.sin(a))
    return ca.vertcat(xy, start[2:])


def build_tick_000(robot, params, Ts: float, rtol: float) -> Tick000Graph:
    """The graph of one tick of ``SurfaceTreatment(robot, params, pinv(rtol), Ts)``."""
    check_supported(params)
    if robot.n < 6:
        raise ConfigError("scenario.robot", f"the compiled 000 tick needs n >= 6, got {robot.n}")
    gp, n, Ts = params.gains, robot.n, float(Ts)
    layout = TickLayout(n, gp.law, bool(gp.per_row), gp.relax + 1 if gp.law == "m5" else 0)
    t, wrench, ref = ca.SX.sym("t"), ca.SX.sym("wrench", 6), ca.SX.sym("ref", REF_SIZE)
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    state = ca.SX.sym("state", layout.size)
    st = {k: state[s] for k, s in layout.slices().items()}
    first = st["first"] > 0.5
    Kc = np.asarray(params.Kc, dtype=float)
    Kc_dm = ca.DM(Kc)  # a numpy array times SX would make an object array

    sigma = ca.vertcat(wrench[2] - params.Fz_ref, wrench[3], wrench[4])  # 000 eq. (23)-(25)
    phi = sigma + Kc_dm * _backward(sigma, st["sigma_prev"], first, Ts)  # 000 eq. (22)
    g, gain_state = _gain(gp, Ts, phi, st, layout)

    sk = robot.symbolic()
    T, Jw, J, rpy = sk.fk(q), sk.jacobian(q), sk.analytic_jacobian(q), sk.rpy(q)
    R = T[:3, :3]
    Jn = ca.vertcat(ca.mtimes(R.T, Jw[:3, :]), ca.mtimes(R.T, Jw[3:, :]))  # tool frame
    A1 = ca.mtimes(ca.diag(ca.DM(-Kc)), Jn[list(H_ROWS), :])  # 000 eq. (27), sign: 000.md
    b1 = -g * ca.sign(phi)  # 000 eq. (27)
    J_prev = ca.reshape(st["J_prev"], n, 6).T  # stored row-major
    Jdot = _backward(J, J_prev, first, Ts)  # pseudo-code line 6
    pose = ca.vertcat(T[:3, 3], rpy)
    p_ref = _reference(params, t, ref)
    pd_ref = _backward(p_ref, st["pref_prev"], first, Ts)  # pseudo-code line 4
    pdd_ref = _backward(pd_ref, st["pdref_prev"], first, Ts)  # pseudo-code line 5
    e = p_ref - pose
    e = ca.vertcat(e[:3], _wrap(e[3:]))  # roll near +-pi at the Sawyer home
    pdd_c = pdd_ref + params.K_Tv * (pd_ref - ca.mtimes(J, qd)) + params.K_Tp * e  # 000 eq. (30)
    b2 = pdd_c - ca.mtimes(Jdot, qd)  # 000 eq. (29)
    b3 = -params.K3v * qd + params.K3p * (ca.DM(params.q0) - q)  # 000 eq. (31)

    K, Kp, Y = task_space_factors(R, rpy, Kc)
    x, valid = solve_000(A1, b1, J, b2, b3, K, Kp, Y, rtol)  # 000 eq. (6)-(7), closed form
    qd_cmd = st["qd_cmd"] + Ts * x  # pseudo-code line 23: AccelerationIntegrator.command
    q_cmd = st["q_cmd"] + Ts * qd_cmd

    new = {
        "sigma_prev": sigma,
        "J_prev": ca.reshape(J.T, 6 * n, 1),
        "pref_prev": p_ref,
        "pdref_prev": pd_ref,
        "qd_cmd": qd_cmd,
        "q_cmd": q_cmd,
        "first": ca.SX(0.0),
        **gain_state,
    }
    new_state = ca.vertcat(*[new[name] for name, k in layout.fields if k > 0])
    residuals = ca.vertcat(
        ca.norm_2(ca.mtimes(A1, x) - b1), ca.norm_2(ca.mtimes(J, x) - b2), ca.norm_2(x - b3)
    )
    info = ca.vertcat(sigma, pose, p_ref, residuals)
    outs = [qd_cmd, x, new_state, phi, ca.SX(g), ca.if_else(valid, 1.0, 0.0), info]
    outs = [ca.densify(o) for o in outs]  # flat buffers: no structural zeros in the outputs
    fn = ca.Function(
        "stc_tick_000", [t, q, qd, wrench, ref, state], outs, IN_NAMES, OUT_NAMES, {"cse": True}
    )
    return Tick000Graph(fn, layout, float(rtol))
