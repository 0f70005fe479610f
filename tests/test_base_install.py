"""The base install: the hierarchy, the robots and the pinv resolver load without the extras.

`pip install stc` installs numpy, scipy, Pinocchio and numba only; MuJoCo (`[sim]`), Dask
(`[sweep]`), the QP solvers (`[qp]`), CasADi (`[codegen]`) and small_gicp (`[vision]`) are
extras. Each check runs in a fresh interpreter, since this test session has imported them all.
"""

import json
import subprocess
import sys

import pytest

EXTRAS = ("mujoco", "dask", "distributed", "casadi", "small_gicp", "matplotlib", "osqp", "daqp",
          "proxsuite", "piqp", "quadprog", "qpsolvers", "clarabel", "pink", "mink")  # fmt: skip

PROBE = """
import json, sys
import numpy as np
import stc.hierarchy, stc.robot, solvers.pinv
from stc.hierarchy import Hierarchy, Level, Task
from stc.robots import get_robot
from solvers import make_resolver
robot = get_robot("sawyer")
J = robot.jacobian(np.full(robot.n, 0.3))[:3]  # a regular posture
h = Hierarchy([Level([Task(J, np.ones(3))]), Level([Task(np.eye(robot.n), np.zeros(robot.n))])])
sol = make_resolver("pinv").solve(h)
print(json.dumps({"loaded": sorted(m for m in sys.modules if m.split(".")[0] in %r),
                  "found": sol.found, "res": float(sol.level_residuals[0])}))
"""


def test_hierarchy_robots_and_pinv_load_none_of_the_extras():
    out = subprocess.run(
        [sys.executable, "-c", PROBE % (EXTRAS,)], capture_output=True, text=True, check=True
    )
    data = json.loads(out.stdout.strip().splitlines()[-1])
    assert data["loaded"] == [], f"the base packages imported {data['loaded']}"
    assert data["found"] and data["res"] < 1e-9


@pytest.mark.parametrize("extra, module", [("sim", "mujoco"), ("sweep", "dask"), ("qp", "daqp")])
def test_each_extra_is_declared_in_pyproject(extra, module):
    import tomllib
    from pathlib import Path

    project = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())["project"]
    base = " ".join(project["dependencies"])
    assert module not in base
    assert any(module in d for d in project["optional-dependencies"][extra])
    assert "stc[" in project["optional-dependencies"]["all"][0]
