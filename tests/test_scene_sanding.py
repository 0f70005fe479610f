"""The sanding cell of 002: depth clouds, occlusion, relocation, operator weight, exact d and n."""

import math

import mujoco
import numpy as np
import pytest

from sim.plant import Plant, PlantConfig
from sim.scenes.operator import Guide, Push, Release, Weight
from sim.scenes.panel import CurvedPanel
from sim.scenes.sanding import PanelMove, SandingConfig, SandingScene
from stc.config import build_dataclass
from stc.errors import ConfigError
from stc.measurement import Command
from stc.rotations import rpy_to_matrix

NOISE = 1e-3  # m, the default depth noise


def interior_errors(scene, frame, pose):
    """Distance to the outer face of the panel points well inside its footprint.

    Points on the panel's sides and end caps are real hits but not on the outer face; a 1 cm
    margin (10 noise sigmas) keeps them out.
    """
    pos, quat = pose[:3], pose[3:]
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, quat)
    local = (frame.points[scene.on_panel(frame)] - pos) @ R.reshape(3, 3)
    panel, margin = scene.panel, 0.01
    ax, ay, az = local[:, 0], local[:, 1], local[:, 2] + panel.radius
    inside = (np.abs(np.arctan2(ax, az)) < panel.half_angle - margin / panel.radius) & (
        np.abs(ay) < panel.length / 2 - margin
    )
    assert inside.sum() > 200
    return np.array([panel.nearest(p)[0] for p in local[inside]])


def test_clouds_lie_on_the_panel_to_the_noise_level():
    scene = SandingScene()
    plant = Plant(scene)
    pose = plant.read().extras["panel_pose"]
    errs = np.concatenate(
        [interior_errors(scene, f, pose) for f in scene.scan(plant.model, plant.data)]
    )
    rms = float(np.sqrt(np.mean(errs**2)))
    # noise is along the ray, so its normal part is sigma |cos(incidence)|: measured 0.80 sigma
    assert 0.5 * NOISE < rms < NOISE, rms
    assert np.abs(errs).max() < 5 * NOISE
    for cam in scene.cameras:  # a MuJoCo camera renders the same view as the rays
        i = mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_CAMERA, cam.name)
        np.testing.assert_allclose(plant.data.cam_xmat[i].reshape(3, 3), cam.R, atol=1e-9)
        np.testing.assert_allclose(scene.camera_poses()[cam.name][:3, 3], plant.data.cam_xpos[i])

    exact = SandingScene(SandingConfig(depth_noise_std=0.0))
    plant = Plant(exact)
    errs = np.concatenate(
        [interior_errors(exact, f, pose) for f in exact.scan(plant.model, plant.data)]
    )
    # without noise the hits are on the mesh chords: inside the true arc by at most the sagitta
    # (2.3 um), give or take MuJoCo's float32 mesh vertices (~3e-8 m)
    tol = 1e-7
    assert errs.max() < tol and errs.min() > -exact.panel.sagitta - tol, (errs.min(), errs.max())


def test_the_arm_occludes_part_of_the_panel():
    scene = SandingScene(SandingConfig(depth_noise_std=0.0))
    plant = Plant(scene)

    def counts():
        frames = scene.scan(plant.model, plant.data)
        return [(int(scene.on_panel(f).sum()), int((~scene.on_panel(f)).sum())) for f in frames]

    over = counts()  # at home the tool is over the panel
    away = plant.robot.q_home.copy()
    away[0] = 2.0  # A1 swung ~115 deg: the arm is beside the robot, off the panel
    plant.reset(away)
    clear = counts()
    back = [c.name for c in scene.cameras].index("back")
    assert over[back][1] > 50  # robot points in the view behind the shoulder (measured 161)
    assert clear[back][0] - over[back][0] > 40  # measured 82 panel rays hidden by the arm
    for (p_over, _), (p_clear, _) in zip(over, clear, strict=True):
        assert p_over <= p_clear


def test_relocating_the_panel_moves_the_cloud():
    target = PanelMove(0.0, 0.05, pos=(0.55, 0.05, 0.52), rpy=(0.05, -0.04, 0.3))
    scene = SandingScene(SandingConfig(panel_moves=(target,)))
    plant = Plant(scene, PlantConfig(Ts=0.02))
    before = plant.read().extras["panel_pose"]
    for _ in range(5):  # 0.1 s: the move is over
        plant.apply(Command("position", plant.robot.q_home))
        plant.step()
    after = plant.read().extras["panel_pose"]
    np.testing.assert_allclose(after[:3], target.pos, atol=1e-12)
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, after[3:])
    np.testing.assert_allclose(R.reshape(3, 3), rpy_to_matrix(target.rpy), atol=1e-12)
    frames = scene.scan(plant.model, plant.data)
    new = np.concatenate([interior_errors(scene, f, after) for f in frames])
    assert np.sqrt(np.mean(new**2)) < NOISE
    with pytest.raises(AssertionError):  # against the old pose the cloud is off by centimetres
        old = np.concatenate([interior_errors(scene, f, before) for f in frames])
        assert np.sqrt(np.mean(old**2)) < 10 * NOISE


def tool_force_world(plant):
    """The tared F/T force, rotated from the tool frame to the world."""
    R = plant.data.site_xmat[plant._ft_site].reshape(3, 3)
    return R @ plant.read().wrench[:3]


def test_weight_on_the_tool_reads_minus_m_g_then_release():
    config = SandingConfig(weights=(Weight(t_start=0.2),), releases=(Release(t=0.5),))
    plant = Plant(SandingScene(config), PlantConfig(Ts=0.01))
    log = {}
    for _ in range(70):
        plant.apply(Command("position", plant.robot.q_home))
        plant.step()
        log[round(plant.t, 3)] = tool_force_world(plant)
    weight = -0.175 * 9.81  # -1.71675 N, 002 section 5.3
    for t in (0.05, 0.1, 0.19):
        np.testing.assert_allclose(log[t], 0.0, atol=1e-12)
    for t in (0.3, 0.4, 0.49):  # a static hold: the servo stands the 36 urad sag
        np.testing.assert_allclose(log[t], [0.0, 0.0, weight], atol=1e-3)
    np.testing.assert_allclose(log[0.7], 0.0, atol=1e-3)
    np.testing.assert_allclose(plant.read().extras["operator_force_world"], 0.0)


def test_push_and_guide_wrenches():
    push = Push(0.0, 0.3, force=(1.0, -2.0, 0.5))
    guide = Guide(0.3, 1.0, direction=(0.0, 3.0, 0.0), speed=1.0, max_force=4.0)
    config = SandingConfig(pushes=(push,), guides=(guide,))
    plant = Plant(SandingScene(config), PlantConfig(Ts=0.01))
    seen = {}
    for _ in range(60):
        plant.apply(Command("position", plant.robot.q_home))
        plant.step()
        seen[round(plant.t, 3)] = plant.read().extras["operator_force_world"]
    np.testing.assert_allclose(seen[0.2], push.force)
    # the hand runs ahead along +y at 1 m/s: 300 N/m spring, capped at 4 N; the x part is the
    # arm springing back after the push (tens of um)
    assert 0.0 < seen[0.31][1] < 4.0 and abs(seen[0.31][0]) < 0.05
    assert abs(np.linalg.norm(seen[0.5]) - 4.0) < 1e-12 and seen[0.5][1] > 3.99


def test_true_distance_and_normal_at_hand_checked_poses():
    probe = Plant(SandingScene())
    tip = probe.data.site_xpos[mujoco.mj_name2id(probe.model, mujoco.mjtObj.mjOBJ_SITE, "tip")]
    tip = tip.copy()  # (0.445, 0, 0.73): the tool points down at home
    R, L = CurvedPanel().radius, CurvedPanel().length
    beta, h = 0.15, 0.04  # a pitched panel, the tip on its radius at -beta from the centre
    axis = tip - (R + h) * np.array([0, 0, 1.0])
    cases = [  # (panel pos, rpy, d, n)
        (tip - [0, 0, 0.1], (0, 0, 0), 0.1, (0, 0, -1)),
        (axis + R * rpy_to_matrix((0, beta, 0))[:, 2], (0, beta, 0), h, (0, 0, -1)),
        (tip + [0, L / 2 + 0.03, 0], (0, 0, 0), 0.03, (0, 1, 0)),  # beyond the end edge
        (tip + [0, 0, 0.005], (0, 0, 0), -0.005, (0, 0, -1)),  # 5 mm into the panel
    ]
    for pos, rpy, d, n in cases:
        plant = Plant(SandingScene(SandingConfig(panel_pos=tuple(pos), panel_rpy=rpy)))
        ex = plant.read().extras
        assert abs(ex["d_true"][0] - d) < 1e-12, (pos, ex["d_true"])
        np.testing.assert_allclose(ex["n_true"], n, atol=1e-12)
        if d > 0 and n[2] == -1:  # MuJoCo agrees (a convex mesh; the tip sphere touches at tip)
            m = plant.model
            g1 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "tip")
            g2 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "panel")
            dist = mujoco.mj_geomDistance(m, plant.data, g1, g2, 1.0, None)
            assert abs(dist - d) < 1e-5, (dist, d)


def test_the_tool_touches_the_panel_through_the_pair():
    probe = Plant(SandingScene())
    tip = probe.data.site_xpos[mujoco.mj_name2id(probe.model, mujoco.mjtObj.mjOBJ_SITE, "tip")]
    config = SandingConfig(panel_pos=tuple(tip + [0, 0, 0.002]))  # 2 mm interference
    plant = Plant(SandingScene(config), PlantConfig(ft_filter_hz=0.0))
    for _ in range(150):
        plant.apply(Command("position", plant.robot.q_home))
        plant.step()
    assert plant.data.ncon == 1  # the explicit pair only, no duplicate from contype
    true = plant.contact_wrench_true()
    assert np.linalg.norm(true[:3]) > 5.0  # measured 88 N against the stiff servo
    np.testing.assert_allclose(plant.read().wrench, true, atol=1e-6)
    assert -0.002 < plant.read().extras["d_true"][0] < 0.0  # pressed in, sign kept


@pytest.mark.parametrize(
    ("config", "key"),
    [
        (SandingConfig(panel=CurvedPanel(radius=-1.0)), "scene.panel.radius"),
        (SandingConfig(panel=CurvedPanel(width=2.0, radius=1.0)), "scene.panel.width"),
        (SandingConfig(weights=(Weight(0.1, mass=0.0),)), r"scene.weights\[0\].mass"),
        (SandingConfig(pushes=(Push(0.5, 0.2),)), r"scene.pushes\[0\].t_end"),
        (SandingConfig(pushes=(Weight(0.5),)), r"scene.pushes\[0\]"),
        (SandingConfig(releases=(Release(-1.0),)), r"scene.releases\[0\].t"),
        (
            SandingConfig(panel_moves=(PanelMove(1, 2, (0, 0, 0)), PanelMove(1.5, 3, (0, 0, 0)))),
            r"scene.panel_moves\[1\].t_start",
        ),
        (SandingConfig(depth_noise_std=math.nan), "scene.depth_noise_std"),
    ],
)
def test_bad_config_names_the_key(config, key):
    with pytest.raises(ConfigError, match=key):
        SandingScene(config)


def test_config_builds_from_a_config_table():
    """The shape a ``[scene]`` TOML table takes (lists for tuples, tables for dataclasses)."""
    table = {
        "panel": {"radius": 1.5},
        "panel_pos": [0.5, 0.0, 0.5],
        "panel_moves": [{"t_start": 3, "t_end": 5, "pos": [0.55, 0.1, 0.5], "rpy": [0, 0, 0.2]}],
        "cameras": [{"name": "top", "pos": [0.5, 0.0, 1.6], "target": [0.5, 0.0, 0.5]}],
        "weights": [{"t_start": 2.3}],
        "pushes": [{"t_start": 1, "t_end": 2, "force": [0, 0, -5]}],
    }
    scene = SandingScene(build_dataclass(SandingConfig, table, "scene"))
    assert scene.panel.radius == 1.5 and [c.name for c in scene.cameras] == ["top"]
    assert isinstance(scene.config.weights[0], Weight) and isinstance(scene.config.pushes[0], Push)
    plant = Plant(scene)
    assert len(scene.point_clouds(plant.model, plant.data)[0]) > 500
    with pytest.raises(ConfigError, match=r"scene.pushes\[0\].mass"):
        build_dataclass(SandingConfig, {"pushes": [{"t_start": 1, "t_end": 2, "mass": 1}]}, "scene")
