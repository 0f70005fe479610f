"""URDF and MJCF models for ``stc.robot.Robot``: file loading, the serial chain to a tip, limits.

``Robot.from_urdf`` / ``Robot.from_mjcf`` / ``Robot.from_pinocchio`` use these; they turn a
Pinocchio model into the serial chain that carries the tip frame:

* joints off that chain (the Panda's fingers, for example) are **locked** at their neutral
  value (0 for revolute and prismatic joints) with ``pin.buildReducedModel``; their links
  become fixed frames of the chain, still reachable by name;
* continuous joints (Pinocchio's unbounded revolute, two coordinates cos/sin) become ordinary
  revolute joints of one angle with limits ``(-inf, inf)``;
* any other joint kind on the chain (spherical, free-flyer, planar, helical, mimic...) raises.

Limits (``model_limits``), per joint, as read by Pinocchio from the file:

* position: ``lower < upper`` finite: kept. Unlimited (a continuous URDF joint, an MJCF joint
  without ``range``): ``-inf`` / ``inf``. ``lower == upper`` (a URDF ``<limit>`` without
  ``lower``/``upper`` reads as 0, 0) or ``lower > upper``: ``RobotModelError`` naming the
  joint and the file (a joint that cannot move should be ``fixed``);
* velocity and effort: ``> 0`` finite: kept. ``inf`` (none given: a continuous URDF joint
  without ``<limit>``, every MJCF joint's velocity, an MJCF joint without
  ``actuatorfrcrange``): ``inf``, never 0. ``0`` (the placeholder of exporters that write
  ``velocity="0"``): read as none, ``inf``, and said in ``Robot.limit_notes``. Negative or NaN:
  ``RobotModelError``. A URDF ``<limit>`` without ``velocity`` or ``effort``, or a revolute or
  prismatic joint without ``<limit>``, is rejected by urdfdom itself: ``RobotModelError``
  naming the joint.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from stc.errors import RobotModelError
from stc.rotations import is_rigid

_REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
_PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")
_UNBOUNDED = {
    "JointModelRUBX": pin.JointModelRX,
    "JointModelRUBY": pin.JointModelRY,
    "JointModelRUBZ": pin.JointModelRZ,
}


@dataclass(frozen=True)
class Chain:
    """A serial chain: ``model`` (joints ``1..n`` in chain order), the index of the tip frame
    and the world -> model root transform folded into the model's root placements."""

    model: pin.Model
    tip: int
    base: np.ndarray


def load_model(path: str | os.PathLike, kind: str) -> pin.Model:
    """Pinocchio model of a URDF (``kind="urdf"``) or MJCF (``"mjcf"``) file; the native
    ``ValueError`` becomes ``RobotModelError`` naming the file (and, for URDF, the joints
    whose ``<limit>`` urdfdom rejects)."""
    p = Path(path)
    if not p.is_file():
        raise RobotModelError(f"robot file {str(path)!r} not found")
    build = pin.buildModelFromUrdf if kind == "urdf" else pin.buildModelFromMJCF
    try:
        model = build(str(p))
    except (ValueError, RuntimeError) as exc:
        detail = _urdf_limit_problems(p) if kind == "urdf" else ""
        message = f"{str(path)!r} is not a valid {kind.upper()} file: {exc}{detail}"
        raise RobotModelError(message) from exc
    if kind == "mjcf" and isinstance(model, tuple):  # some overloads also return constraints
        model = model[0]
    return model


def _urdf_limit_problems(path: Path) -> str:
    """What urdfdom only prints on stderr: the joints whose ``<limit>`` it rejects."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return ""
    problems = []
    for joint in root.iter("joint"):
        kind, name, limit = joint.get("type"), joint.get("name"), joint.find("limit")
        if kind in ("revolute", "prismatic") and limit is None:
            problems.append(f"joint {name!r} ({kind}) has no <limit>")
        elif limit is not None:
            missing = [a for a in ("velocity", "effort") if limit.get(a) is None]
            if missing:
                problems.append(f"<limit> of joint {name!r} has no {' or '.join(missing)}")
    return "; " + "; ".join(problems) if problems else ""


def _frame_index(model: pin.Model, frame: str, role: str, where: str) -> int:
    names = [f.name for f in model.frames]
    if frame not in names:
        raise RobotModelError(
            f"unknown {role} frame {frame!r}{where}; valid frames: {', '.join(names[1:])}"
        )
    return names.index(frame)


def serial_chain(model: pin.Model, tip: str, base=None, source=None) -> Chain:
    """The chain of ``model`` from its root (or the frame ``base``) to the frame ``tip``.

    ``base``: None (identity), a 4x4 world -> model root transform, or the name of a frame on
    the chain: the joints above it are locked too and that frame becomes the world frame.
    """
    where = f" in {str(source)!r}" if source is not None else f" of model {model.name!r}"
    if not isinstance(tip, str):
        raise RobotModelError(f"tip must be a frame name{where}, got {tip!r}")
    tip_joint = model.frames[_frame_index(model, tip, "tip", where)].parentJoint
    keep = [j for j in model.supports[tip_joint] if j != 0]
    base_name = base if isinstance(base, str) else None
    if base_name is not None:
        base_joint = model.frames[_frame_index(model, base_name, "base", where)].parentJoint
        above = [j for j in model.supports[base_joint] if j != 0]
        if not set(above) <= set(keep):
            raise RobotModelError(f"base frame {base_name!r} is not on the chain to {tip!r}{where}")
        keep = [j for j in keep if j not in above]
    lock = [j for j in range(1, model.njoints) if j not in keep]
    reduced = pin.buildReducedModel(model, lock, pin.neutral(model))
    if reduced.njoints == 1:
        raise RobotModelError(f"no joint between the base and the tip frame {tip!r}{where}")
    for j in range(1, reduced.njoints):
        kind = reduced.joints[j].shortname()
        if kind not in _REVOLUTE + _PRISMATIC + tuple(_UNBOUNDED):
            raise RobotModelError(
                f"joint {reduced.names[j]!r}{where} is a {kind}: only revolute, continuous and "
                "prismatic joints are supported on the chain"
            )
    if any(reduced.joints[j].shortname() in _UNBOUNDED for j in range(1, reduced.njoints)):
        reduced = _bounded_copy(reduced)
    if base_name is not None:
        data = reduced.createData()
        pin.framesForwardKinematics(reduced, data, pin.neutral(reduced))
        B = data.oMf[reduced.getFrameId(base_name)].inverse()
    else:
        T = np.eye(4) if base is None else np.asarray(base, dtype=float)
        if not is_rigid(T):
            raise RobotModelError(f"base{where}: expected a frame name or a rigid 4x4 transform")
        B = pin.SE3(T)
    for j in range(1, reduced.njoints):
        if reduced.parents[j] == 0:
            reduced.jointPlacements[j] = B * reduced.jointPlacements[j]
    for i in range(1, reduced.nframes):
        if reduced.frames[i].parentJoint == 0:
            frame = reduced.frames[i]
            frame.placement = B * frame.placement
            reduced.frames[i] = frame
    return Chain(reduced, reduced.getFrameId(tip), B.homogeneous)


def _bounded_copy(model: pin.Model) -> pin.Model:
    """``model`` with each continuous joint (2 coordinates) replaced by a revolute one (1)."""
    new = pin.Model()
    new.name = model.name
    lower, upper = [], []
    for j in range(1, model.njoints):
        jm = model.joints[j]
        kind = jm.shortname()
        joint = _UNBOUNDED[kind]() if kind in _UNBOUNDED else jm
        new.addJoint(model.parents[j], joint, model.jointPlacements[j], model.names[j])
        new.appendBodyToJoint(j, model.inertias[j], pin.SE3.Identity())
        unbounded = kind in _UNBOUNDED
        lower.append(-np.inf if unbounded else model.lowerPositionLimit[jm.idx_q])
        upper.append(np.inf if unbounded else model.upperPositionLimit[jm.idx_q])
    for frame in list(model.frames)[1:]:
        new.addFrame(pin.Frame(frame), False)  # same joint and frame indices
    new.lowerPositionLimit, new.upperPositionLimit = np.array(lower), np.array(upper)
    new.velocityLimit, new.effortLimit = model.velocityLimit.copy(), model.effortLimit.copy()
    new.armature, new.damping = model.armature.copy(), model.damping.copy()
    return new


def model_limits(model: pin.Model, source=None):
    """``(lower, upper, velocity, effort, notes)`` of a chain, by the rules of this module."""
    where = f" in {str(source)!r}" if source is not None else ""
    names = list(model.names[1:])
    lower = np.array(model.lowerPositionLimit, dtype=float)
    upper = np.array(model.upperPositionLimit, dtype=float)
    velocity = np.array(model.velocityLimit, dtype=float)
    effort = np.array(model.effortLimit, dtype=float)
    notes = []
    for i, name in enumerate(names):
        lo, hi = float(lower[i]), float(upper[i])
        if np.isnan(lo) or np.isnan(hi) or not lo < hi:
            hint = " (a <limit> without lower/upper reads as 0, 0)" if lo == hi == 0 else ""
            raise RobotModelError(
                f"joint {name!r}{where}: position range [{lo!r}, {hi!r}] is empty or inverted"
                f"{hint}; give lower < upper, or make the joint fixed"
            )
        for field, arr in (("velocity", velocity), ("effort", effort)):
            v = float(arr[i])
            if np.isnan(v) or v < 0:
                raise RobotModelError(f"joint {name!r}{where}: {field} limit is {v!r}")
            if v == 0:
                arr[i] = np.inf
                notes.append(f"{name}: {field} limit 0 read as none (inf)")
    return lower, upper, velocity, effort, tuple(notes)
