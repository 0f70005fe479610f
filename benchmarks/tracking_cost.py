"""Per-call cost of 003's SAA, PCA and RRS in Python (003 appendix: 0.03, 0.6, 0.95 us compiled).

Inputs are the states of a real closed-loop run (the spray cell on MuJoCo, pinv, 003's values):
the run's controller is driven for ``--ticks`` robot periods, and at each tick every algorithm
is called on copies of its own state, timed with ``perf_counter_ns``. Also timed: one tick's
kinematics (the link points, Jacobians and RR constraints at ``q``), the rows of eq. (5) from the
controller's stack of velocity-form tasks (``stc.tasks``; once per algorithm period) and the
resolver's solve of eq. (5). Wall-clock figures are never part of a run log (logs stay
byte-identical across runs); they live here.

    PYTHONPATH=. python benchmarks/tracking_cost.py [--ticks 400] [--repeat 20] [--backend daqp]
"""

from __future__ import annotations

import argparse
import copy
import time

import numpy as np

from sim.plant import Plant, PlantConfig
from sim.scenes.spray import SprayScene
from solvers import make_resolver
from stc.papers.p003_tracking.constraints import tick_kinematics
from stc.papers.p003_tracking.controller import Tracking, TrackingParams, null_space_basis


def _time(repeat: int, fn, *args) -> float:
    """Median of ``repeat`` calls ``fn(*args)``, us."""
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter_ns()
        fn(*args)
        out.append(time.perf_counter_ns() - t0)
    return float(np.median(out)) / 1e3


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=400)
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--backend", default="daqp", help="QP backend of the cascade row")
    args = ap.parse_args(argv)
    plant = Plant(SprayScene(), PlantConfig(Ts=0.005, timestep=0.0005, servo="velocity"))
    c = Tracking(plant.robot, TrackingParams(), make_resolver("pinv"), 0.005)
    cascade = make_resolver("cascade", backend=args.backend)
    m = plant.reset(c.initial_q)
    c.reset(m)
    rows: dict[str, list[float]] = {k: [] for k in ("SAA", "PCA", "RRS", "kinematics")}
    rows["rows (stack)"] = []
    rows.update({"solve pinv": [], f"solve cascade:{args.backend}": [], "controller tick": []})
    for _ in range(args.ticks):
        kin = tick_kinematics(plant.robot, m.q, c.p)
        B = null_space_basis(kin.J)
        pd_d, qd_d = c.info.get("pd_d", np.zeros(3)), c.qd_d
        saa, pca, rrs = (copy.deepcopy(a) for a in (c.saa, c.pca, c.rrs))
        r = args.repeat
        rows["SAA"].append(_time(r, saa.step, pd_d, qd_d))
        p_ref = c.info.get("p_ref", c.p_star)
        rows["PCA"].append(_time(r, pca.step, p_ref, c.p_star, c.p_star_dot))
        rows["RRS"].append(_time(r, rrs.step, kin.sigma_rr, kin.grad_rr, m.qd[: c.n], B))
        rows["kinematics"].append(_time(r, tick_kinematics, plant.robot, m.q, c.p))
        c._set_reference(c.p_star, c.p_star_dot)
        b = c.rrs.f.copy()
        rows["rows (stack)"].append(_time(r, c._hierarchy, m, kin, B, b))
        h = c._hierarchy(m, kin, B, b)
        rows["solve pinv"].append(_time(r, c.resolver.solve, h))
        rows[f"solve cascade:{args.backend}"].append(_time(r, cascade.solve, h))
        t0 = time.perf_counter_ns()
        cmd = c.step(m)  # the real tick: 10 algorithm periods
        rows["controller tick"].append((time.perf_counter_ns() - t0) / 1e3)
        plant.apply(cmd)
        plant.step()
        m = plant.read()
    print(f"{'per call':28s} {'median_us':>10s} {'p99_us':>10s}   (003, compiled C-MEX)")
    paper = {"SAA": "0.03 us", "PCA": "0.6 us", "RRS": "0.95 us"}
    for name, us in rows.items():
        us = np.asarray(us)
        note = paper.get(name, "")
        print(f"{name:28s} {np.median(us):10.2f} {np.percentile(us, 99):10.2f}   {note}")


if __name__ == "__main__":
    main()
