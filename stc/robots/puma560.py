"""Unimation PUMA-560 (6R), the arm of paper 003: the Robotics Toolbox model.

Kinematics and dynamics: Robotics Toolbox for Python, ``models/DH/Puma560.py`` (standard DH,
SI units), as tabulated in the project's mujoco-notes.md. Its base frame is on the mounting
surface (d1 = 26.45 in = 0.67183 m). 003 used release 7.1 for MATLAB, whose frame has the origin
at shoulder height (d1 = 0): ``build(base_at_shoulder=True)`` gives that frame (base
``Tz(-d1)``, which commutes with ``Rz(q1)``, so the pose equals the d1 = 0 table), the frame of
003's path (eq. 40) and planes.

Tool of 003 (section 7.3 ix; docs/reproduction_003.md, set-up): the tracked point lies on
the last joint axis 0.45 m beyond the wrist centre (nozzle 0.2 m, stand-off 0.25 m); the last
DH frame is at the wrist centre (d6 = 0), so the tool is ``Tz(0.45)``.
"""

from __future__ import annotations

import math

import numpy as np

from stc.robot import DHRow, LinkDynamics, Robot

pi = math.pi
D1 = 0.67183  # m, mounting surface to shoulder axis
NOZZLE = 0.2  # m, wrist centre to spray-gun nozzle (003: tool length 144 mm)
STANDOFF = 0.25  # m, 003's d_S

DH = (
    DHRow(0.0, D1, 0.0, pi / 2),
    DHRow(0.0, 0.0, 0.4318, 0.0),
    DHRow(0.0, 0.15005, 0.0203, -pi / 2),
    DHRow(0.0, 0.4318, 0.0, pi / 2),
    DHRow(0.0, 0.0, 0.0, -pi / 2),
    DHRow(0.0, 0.0, 0.0, 0.0),
)

# Link data (mass kg, COM in link frame m, inertia diag about COM kg m^2). Two inertias are
# changed so that MuJoCo accepts them, keeping the value about the joint axis:
# link 1 (0, 0.35, 0) is singular: Ixx and Izz raised to 0.175 (mujoco-notes.md says Ixx only,
# but (0.175, 0.35, 0) still fails MuJoCo 4.0.1's A + B >= C check; with Izz = 0.175 too it is a
# flat disc); link 3 (0.066, 0.086, 0.0125) breaks the triangle inequality: Ixx -> 0.0735.
# Link 1 keeps the toolbox's mass 0 (no effect: its COM is on the joint-1 axis); MuJoCo needs a
# tiny positive mass for that body.
_LINKS = (
    (0.0, (0.0, 0.0, 0.0), (0.175, 0.35, 0.175)),
    (17.4, (-0.3638, 0.006, 0.2275), (0.13, 0.524, 0.539)),
    (4.8, (-0.0203, -0.0141, 0.070), (0.0735, 0.086, 0.0125)),
    (0.82, (0.0, 0.019, 0.0), (1.8e-3, 1.3e-3, 1.8e-3)),
    (0.34, (0.0, 0.0, 0.0), (0.3e-3, 0.4e-3, 0.3e-3)),
    (0.09, (0.0, 0.0, 0.032), (0.15e-3, 0.15e-3, 0.04e-3)),
)
# Motor side: rotor inertia Jm, gear ratio G, viscous friction B; link side Jm G^2 and B G^2.
JM = (200e-6, 200e-6, 200e-6, 33e-6, 33e-6, 33e-6)
GEAR = (-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686)
B_MOTOR = (1.48e-3, 0.817e-3, 1.38e-3, 71.2e-6, 82.6e-6, 36.7e-6)

# Joint limits: the Robotics Toolbox model's Wang & Chen (1991) ranges (active in earlier
# toolbox releases, kept as the commented qlim in the current one, whose active qlim of
# +-110 / +-135 deg for joints 2 / 3 exclude 003's q(0) with q3 = -3.821 rad). 003's q_mid
# (0, pi/2, -pi/2, pi/6, 0) is the middle of these ranges.
_deg = pi / 180
LOWER = np.array([-160, -45, -225, -110, -100, -266]) * _deg
UPPER = np.array([160, 225, 45, 170, 100, 266]) * _deg
# No velocity limits are published with the model (ARTE lists 1 rad/s as "not available").
# Placeholders, not data: 3 rad/s, above 003's commanded-speed bound of 1 rad/s, which its
# initial transient exceeds on purpose (003 section 7.4) and a plant must not clip.
VELOCITY = np.full(6, 3.0)

# Toolbox postures; qn has q3 = pi, outside [-225, 45] deg (its equivalent -pi is inside).
QZ = np.zeros(6)
QR = np.array([0.0, pi / 2, -pi / 2, 0.0, 0.0, 0.0])  # = 003's q_mid (+ q6 = 0)
QS = np.array([0.0, 0.0, -pi / 2, 0.0, 0.0, 0.0])
QN = np.array([0.0, pi / 4, pi, 0.0, pi / 4, 0.0])
Q0_003 = np.array([-0.316, 1.368, -3.821, -0.401, 0.923, 0.0])  # 003 section 7.3 xiii, q6 = 0


def build(base_at_shoulder: bool = False, tool_length: float = NOZZLE + STANDOFF) -> Robot:
    """The PUMA-560 of the Robotics Toolbox with 003's tracked point as tool.

    Args:
        base_at_shoulder: put the base frame at shoulder height (003's frame).
        tool_length: wrist centre to the tool point along the last joint axis, m.
    """
    base, tool = np.eye(4), np.eye(4)
    base[2, 3] = -D1 if base_at_shoulder else 0.0
    tool[2, 3] = tool_length
    dynamics = tuple(
        LinkDynamics(m, com, inertia, armature=jm * g * g, damping=b * g * g)
        for (m, com, inertia), jm, g, b in zip(_LINKS, JM, GEAR, B_MOTOR, strict=True)
    )
    return Robot(
        name="puma560",
        dh=DH,
        lower=LOWER,
        upper=UPPER,
        velocity=VELOCITY,
        q_home=QR,
        tool=tool,
        base=base,
        dynamics=dynamics,
        postures={"qz": QZ, "qr": QR, "qs": QS, "qn": QN, "q0_003": Q0_003},
    )
