"""(d) of `stc bench`: the peers, as callables timed beside the resolvers (interleaved).

One ``pink.solve_ik`` and one ``mink.solve_ik`` step on the same 7-DOF arm (a frame task and a
posture task, daqp underneath), and the same cascade through ``qpsolvers.solve_problem``. A peer
that is not installed is reported, not timed (``pip install -e ".[bench]"``).
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from solvers import make_resolver
from stc.app.bench.cases import sawyer_hierarchies


def _say(text: str) -> None:
    sys.stderr.write(text + "\n")


def ik_peers(robot, frames=("tool",), note: str = "") -> list[tuple[dict, Callable[[int], object]]]:
    """``[(meta, fn)]``: one ``pink.solve_ik`` and one ``mink.solve_ik`` step on ``robot``,
    a frame task per name of ``frames`` (targets: their poses at home) and a posture task;
    mink reaches only the tool (the MuJoCo model's ``tip`` site), so other frames skip it."""
    peers = []
    try:
        import pink
        from pink.tasks import FrameTask, PostureTask

        cfg = pink.Configuration(robot.model, robot.data, robot.q_home.copy())
        tasks: list = []
        for name in frames:
            frame = FrameTask(name, position_cost=1.0, orientation_cost=0.5)
            frame.set_target(cfg.get_transform_frame_to_world(name))
            tasks.append(frame)
        posture = PostureTask(cost=1e-3)
        posture.set_target(robot.q_home)
        tasks.append(posture)
        peers.append(({"name": "pink.solve_ik" + note, "solver": "daqp", "n": robot.n},
                      lambda i: pink.solve_ik(cfg, tasks, 0.02, solver="daqp")))  # fmt: skip
    except ImportError:
        _say("  peer      pink not installed (pip install 'stc[bench]')")
    if any(f != "tool" for f in frames):
        _say(f"  peer      mink: only the tool frame is a site of the model, not {list(frames)}")
        return peers
    try:
        import mink

        from sim.model import arm_spec

        model = arm_spec(robot).compile()
        mcfg = mink.Configuration(model, robot.q_home.copy())
        mtasks: list = []
        for _ in frames:
            mframe = mink.FrameTask("tip", "site", position_cost=1.0, orientation_cost=0.5)
            mframe.set_target_from_configuration(mcfg)
            mtasks.append(mframe)
        mposture = mink.PostureTask(model, cost=1e-3)
        mposture.set_target(robot.q_home)
        mtasks.append(mposture)
        peers.append(({"name": "mink.solve_ik" + note, "solver": "daqp", "n": robot.n},
                      lambda i: mink.solve_ik(mcfg, mtasks, 0.02, solver="daqp")))  # fmt: skip
    except ImportError:
        _say("  peer      mink not installed (pip install 'stc[bench]')")
    return peers


def peer_callables(robot, count: int) -> list[tuple[dict, Callable[[int], object]]]:
    """``[(meta, fn)]``: each peer's description and a call of it taking the sample index."""
    peers = ik_peers(robot)
    hs = sawyer_hierarchies(count)
    r = make_resolver("cascade", backend="qpsolvers:daqp")
    peers.append(({"name": "cascade via qpsolvers.solve_problem", "solver": "daqp", "n": 7},
                  lambda i: r.solve(hs[i])))  # fmt: skip
    return peers
