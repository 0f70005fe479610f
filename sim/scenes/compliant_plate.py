"""The compliant plate both contact scenes press on (000's sheet, ``sim.scenes.polishing``, and
any robot's ``sim.scenes.surface``): a box on a slide joint along its normal whose spring
(``jnt_stiffness``) is the material model, gravity-compensated so that the plate force is
``k x`` exactly, touched only by the tool through one explicit ``<pair>`` (elliptic cone,
``solreffriction``: mujoco-notes, the pyramidal cone loses a sliding contact)."""

from __future__ import annotations

import mujoco

from sim.model import ArmSpec


def add_compliant_plate(base, arm: ArmSpec, config, name: str) -> None:
    """Body, slide joint ``{name}_slide``, geom ``name`` and the pair ``tip_{name}`` under
    ``base`` (an ``MjsBody``), from ``config``'s ``size`` (x, y, thickness, m), ``stiffness``,
    ``damping``, ``density``, ``friction``, ``solref``, ``solimp``, ``solreffriction``."""
    c = config
    lx, ly, h = c.size
    # the plate's centre hangs half a thickness below the base: qpos = 0 is the unloaded top
    plate = base.add_body(name=name, pos=[0, 0, -h / 2], gravcomp=1.0)  # F = k x exactly
    joint = plate.add_joint(name=f"{name}_slide", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
    joint.stiffness[0], joint.damping[0] = c.stiffness, c.damping
    plate.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[lx / 2, ly / 2, h / 2],
        density=c.density,
        contype=0,  # only the explicit pair below touches the plate
        conaffinity=0,
        rgba=[0.75, 0.85, 0.95, 0.6],
    )
    mu = c.friction
    arm.spec.add_pair(
        name=f"tip_{name}",
        geomname1=arm.tip_geom,
        geomname2=name,
        condim=3,
        friction=[mu, mu, 0.005, 0.0001, 0.0001],
        solref=list(c.solref),
        solimp=list(c.solimp),
        solreffriction=list(c.solreffriction),
    )
