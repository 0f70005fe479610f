"""A task stack on the Panda built from ``stc.tasks`` alone, solved by pinv and by a cascade.

Joint limits (switching rows) over a pose task over the posture, in acceleration form: each tick
the stack's hierarchy is solved by the recursive pseudoinverse and by a cascade of QPs, the two
``qdd`` are compared, and the pinv's is integrated (explicit Euler, no dynamics)::

    python examples/stack_panda.py --steps 200 --backend daqp
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # stc, when run from anywhere

from solvers import available_backends, make_resolver  # noqa: E402
from stc import FrameTask, JointLimitTask, Measurement, PostureTask, Stack, get_robot  # noqa: E402


def main(argv=None) -> float:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200, help="control ticks (default 200)")
    ap.add_argument("--dt", type=float, default=0.002, help="period, s (default 0.002)")
    ap.add_argument("--backend", default=None, help="cascade QP backend (default: the first one)")
    args = ap.parse_args(argv)
    backends = available_backends()
    backend = args.backend or (backends[0] if backends else None)
    if backend is None:
        raise SystemExit("no QP backend installed (the [qp] extra)")

    robot = get_robot("panda")
    target = robot.frame_pose(robot.q_home, "tool").copy()
    target[:3, 3] += [0.10, -0.05, 0.05]  # 12 cm away from home
    stack = Stack(
        [
            [JointLimitTask(margin=0.3, gain=2.0, K=0.5)],
            [FrameTask("tool", kp=25.0, kd=10.0, target=target)],
            [PostureTask(kp=1.0, kd=2.0)],
        ]
    )
    pinv, cascade = make_resolver("pinv"), make_resolver("cascade", backend=backend)
    q, qd = robot.q_home.copy(), np.zeros(robot.n)
    worst = 0.0
    for k in range(args.steps):
        h = stack.hierarchy(robot, Measurement(k * args.dt, q, qd))
        x = pinv.solve(h).raise_for_status().x
        y = cascade.solve(h).raise_for_status().x
        worst = max(worst, float(np.abs(x - y).max()))
        qd = qd + args.dt * x
        q = q + args.dt * qd
    err = np.linalg.norm(target[:3, 3] - robot.frame_pose(q, "tool")[:3, 3])
    print(f"{args.steps} ticks: position error {err * 1e3:.2f} mm; ", end="")
    print(f"max |qdd_pinv - qdd_cascade({backend})| = {worst:.1e}")
    return worst


if __name__ == "__main__":
    main()
