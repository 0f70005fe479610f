"""The spray cell of 003: the flower path and its derivatives, the PUMA start, the planes."""

import math

import mujoco
import numpy as np
import pytest

from sim.plant import Plant, PlantConfig
from sim.scenes.spray import FLOWER_X, SprayConfig, SprayScene, flower_path
from stc.config import build_dataclass
from stc.errors import ConfigError
from stc.robots import get_robot
from stc.robots.puma560 import Q0_003

H = 1e-5  # central differences: truncation ~H^2 |p'''|, round-off ~1e-16 / H


def test_flower_path_hand_checked_points():
    p, pd, _ = flower_path(0.0)
    np.testing.assert_allclose(p, [0.7818, -0.1501, 0.0266])  # sin(0) = 0: the centre
    # at lambda = pi/8 the first petal tip: 0.255 along cos(0), sin(0)
    np.testing.assert_allclose(flower_path(math.pi / 8)[0], [0.7818, -0.1501 + 0.255, 0.0266])
    lam = np.linspace(0, 2 * math.pi, 1001)
    pts = flower_path(lam)[0]
    assert pts.shape == (1001, 3)
    np.testing.assert_allclose(pts[:, 0], FLOWER_X)  # the path lies in the canvas plane
    centre = np.linalg.norm(pts[:, 1:] - [-0.1501, 0.0266], axis=1)
    assert centre.max() <= 0.255 + 1e-12
    assert np.linalg.norm(pd) == pytest.approx(4 * 0.255)  # leaves the centre at 4 a lam_dot


def test_flower_path_derivatives_match_finite_differences():
    lam = np.linspace(0.0, 2 * math.pi, 257)
    p, pd, pdd = flower_path(lam)
    pp, pdp, _ = flower_path(lam + H)
    pm, pdm, _ = flower_path(lam - H)
    err_d = np.abs(pd - (pp - pm) / (2 * H)).max()
    err_dd = np.abs(pdd - (pdp - pdm) / (2 * H)).max()
    assert err_d < 1e-8 and err_dd < 1e-7, (err_d, err_dd)  # measured 3.5e-10, 1.7e-9

    # a varying rate (003's SAA): lambda(t) = 0.3 + 0.7 t + 0.2 t^2, derivatives in time
    def lam_of(t):
        return 0.3 + 0.7 * t + 0.2 * t * t

    t = np.linspace(0.0, 3.0, 61)
    p, pd, pdd = flower_path(lam_of(t), 0.7 + 0.4 * t, 0.4)
    fd_d = (flower_path(lam_of(t + H))[0] - flower_path(lam_of(t - H))[0]) / (2 * H)
    fd_dd = (
        flower_path(lam_of(t + H))[0] - 2 * p + flower_path(lam_of(t - H))[0]
    ) / H**2  # second difference: round-off ~1e-16 / H^2 (measured 8.5e-6)
    assert np.abs(pd - fd_d).max() < 1e-8
    assert np.abs(pdd - fd_dd).max() < 1e-4


def test_puma_starts_at_the_reference_minus_the_initial_error():
    """003 section 7.3 xiii: q(0) puts the tracked point at p_ref(0) - e(0), in both models."""
    start = flower_path(0.0)[0] - [0.05, 0.1, -0.05]
    robot = get_robot("puma560", **SprayScene.robot_options)
    assert np.abs(robot.position(Q0_003) - start).max() < 0.5e-3  # measured 0.31 mm
    plant = Plant(SprayScene(), PlantConfig(Ts=0.005, servo="velocity"))
    ex = plant.reset(Q0_003).extras
    np.testing.assert_allclose(ex["p_true"], robot.position(Q0_003), atol=1e-9)
    assert ex["canvas_distance_true"][0] == pytest.approx(FLOWER_X - ex["p_true"][0])
    assert ex["beta_true"][0] < 0.5  # inside 003's orientation cone (measured 0.8 mrad)


def test_canvas_and_planes_are_where_003_puts_them():
    scene = SprayScene()
    plant = Plant(scene)
    m, d = plant.model, plant.data
    expected = {  # name: (axis, coordinate, gradient of sigma)
        "canvas": (0, 0.7818, (-1, 0, 0)),
        "plane_a": (1, 0.07, (0, 1, 0)),
        "plane_b": (1, -0.37, (0, -1, 0)),
        "plane_c": (2, 0.177, (0, 0, 1)),
        "plane_d": (2, -0.123, (0, 0, -1)),
        "plane_e": (1, 0.01, (0, 1, 0)),
        "plane_f": (1, -0.26, (0, -1, 0)),
    }
    for name, (axis, value, normal) in expected.items():
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
        assert g >= 0, name
        assert m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE
        assert m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0  # visual only
        assert d.geom_xpos[g][axis] == pytest.approx(value, abs=1e-12)
        np.testing.assert_allclose(d.geom_xmat[g].reshape(3, 3)[:, 2], normal, atol=1e-12)
    # the nozzle is 0.25 m short of the tracked point, on the gun axis (003 section 7.3 ix)
    nozzle = d.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "nozzle")]
    tip = d.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")]
    assert np.linalg.norm(tip - nozzle) == pytest.approx(0.25, abs=1e-12)
    assert len(plant.arm.actuators) == 6  # the 6th joint is kept; 003 drives five
    assert m.nu == (12 if plant.config.engine == "c" else 6)  # "c": a coupling actuator per joint


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"y_b": 0.1}, "scene.y_b"),
        ({"z_d": 0.2}, "scene.z_d"),
        ({"y_e": math.inf}, "scene.y_e"),
        ({"canvas_half_size": (0.4, -1.0)}, "scene.canvas_half_size"),
        ({"path_markers": -1}, "scene.path_markers"),
    ],
)
def test_bad_config_names_the_key(kwargs, key):
    with pytest.raises(ConfigError, match=key):
        SprayScene(SprayConfig(**kwargs))


def test_config_builds_from_a_config_table():
    config = build_dataclass(SprayConfig, {"y_a": 0.05, "canvas_half_size": [0.5, 0.5]}, "scene")
    assert SprayScene(config).planes()["plane_a"][0][1] == 0.05
    with pytest.raises(ConfigError, match="scene.y_g"):
        build_dataclass(SprayConfig, {"y_g": 0.0}, "scene")
