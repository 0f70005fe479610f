"""000's moving sheet on joints: a base body driven along its scripted path (section 8.3).

A mocap base moves the sheet by teleporting it between steps: MuJoCo sees no velocity of the
surface, so contact friction acts as if the sheet stood still while it slides under the tool.
Here the base hangs from the world on three slides (world x, y, z) and a hinge about the tilt
axis, and the scene writes the path's position and velocity into those joints before every
physics step (``qpos``, ``qvel``): the contact sees the surface's velocity. A large armature and
gravity compensation keep the base on its path within a step, whatever the sheet pushes.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

_ARMATURE = 1e4  # kg (kg m^2): the sheet's reactions (< 100 N) move it < 1e-8 m in a step


class JointedBase:
    """The base's joints and the path ``center + amplitude sin(2 pi f t)``, tilt about an axis."""

    def __init__(self, config):
        self.config = config
        self._axis = np.asarray(config.tilt_axis, float) / np.linalg.norm(config.tilt_axis)

    def build(self, spec: mujoco.MjSpec) -> mujoco.MjsBody:
        c = self.config
        base = spec.worldbody.add_body(name="plate_base", pos=list(c.center), gravcomp=1.0)
        base.mass, base.inertia, base.explicitinertial = 1.0, [1e-3] * 3, True
        axes = (*np.eye(3), self._axis)
        kinds = [mujoco.mjtJoint.mjJNT_SLIDE] * 3 + [mujoco.mjtJoint.mjJNT_HINGE]
        for i, (axis, kind) in enumerate(zip(axes, kinds, strict=True)):
            base.add_joint(name=f"plate_base{i}", type=kind, axis=list(axis), armature=_ARMATURE)
        return base

    def bind(self, model: mujoco.MjModel) -> None:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "plate_base0")
        self._q, self._v = model.jnt_qposadr[j], model.jnt_dofadr[j]  # the four follow

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions and velocities of the path at ``t``."""
        c = self.config
        wm, wt = 2.0 * math.pi * c.motion_hz, 2.0 * math.pi * c.tilt_hz
        amp = np.asarray(c.motion_amplitude, float)
        q = np.append(amp * math.sin(wm * t), c.tilt_amplitude * math.sin(wt * t))
        v = np.append(amp * wm * math.cos(wm * t), c.tilt_amplitude * wt * math.cos(wt * t))
        return q, v

    def drive(self, data: mujoco.MjData, t: float) -> None:
        data.qpos[self._q : self._q + 4], data.qvel[self._v : self._v + 4] = self.state(t)

    def writes(self, data: mujoco.MjData, times) -> list:
        """The per-substep writes of the "c" plant engine (sim.plant_engine)."""
        q, v = zip(*(self.state(t) for t in times), strict=True)
        return [
            (data.qpos, slice(self._q, self._q + 4), np.array(q)),
            (data.qvel, slice(self._v, self._v + 4), np.array(v)),
        ]
