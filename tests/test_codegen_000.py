"""The compiled 000 tick (stc.codegen) against the Python tick: the same answers tick by tick,
the fallback wherever the certificate fails, the compile cache and its errors.

Real CasADi, real gcc; each library is compiled once per module into a temporary cache.
"""

import numpy as np
import pytest

from solvers import make_resolver
from stc import rank
from stc.app.bench.codegen import bench_compiled_tick
from stc.codegen import solve_000
from stc.codegen.compiled_tick import CompiledTick000
from stc.codegen.layout import state_from_controller, state_to_controller
from stc.errors import CompileError, ConfigError, RunAborted, StcError
from stc.gains import GainParams
from stc.measurement import Measurement
from stc.papers.p000_polishing.controller import SurfaceTreatment, SurfaceTreatmentParams
from stc.robots import get_robot

TS = 0.02
ROBOT = get_robot("sawyer", tool_length=0.032)
W = [0.01, 0.02, 0.02]  # examples/configs/polishing_sawyer.toml
CASES = {
    "m5": ({"gains": GainParams(law="m5", W=W, u_plus=0.84, mu=0.02, relax=2, per_row=True)}),
    "m5_scalar": {"gains": GainParams(law="m5", W=W, mu=0.02, relax=1, per_row=False)},
    "fsg": {"gains": GainParams(law="fsg", W=W, u_plus=0.84)},
    "m5_fixed_point": {"gains": GainParams(law="m5", W=W, relax=3), "fixed_point": True},
}
# found by sampling: Level 1 well conditioned (s3/s1 = 0.24), Level 2 below rtol (0.0035), so
# the pinv takes ranks (3, 2, 2)
Q_LEVEL2_LOST = np.array([-0.643, -2.396, 1.514, 0.875, 1.344, -2.483, -1.388])


def controller(**params) -> SurfaceTreatment:
    return SurfaceTreatment(ROBOT, SurfaceTreatmentParams(**params), make_resolver("pinv"), TS)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("codegen")


@pytest.fixture(scope="module")
def compiled(cache):
    return {name: CompiledTick000(controller(**p), cache_dir=cache) for name, p in CASES.items()}


def measurement(k, q, qd, wrench):
    return Measurement(t=TS * k, q=q, qd=qd, wrench=np.asarray(wrench, dtype=float))


def wrench_at(k, rng):
    if k in (40, 41, 42):  # exactly on the surface: phi = 0 at ticks 41 and 42
        return [0.0, 0.0, -15.0, 0.0, 0.0, 0.0]
    fz = -15.0 + 2.0 * np.sin(0.3 * k) + rng.normal(0, 0.5)
    return [*rng.normal(0, 1, 2), fz, *rng.normal(0, 0.1, 3)]


def rel(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(a), 1e-300))


def assert_same_tick(py, ct, cmd_py, cmd_ct):
    assert cmd_ct.mode == cmd_py.mode == "velocity"
    assert rel(cmd_py.value, cmd_ct.value) <= 1e-9
    a, b = py.info, ct.info
    assert set(b) - {"compiled"} == set(a)
    assert rel(a["gain"], b["gain"]) <= 1e-9
    for key in ("phi", "sigma", "pose_ref", "band"):
        assert rel(a[key], b[key]) <= 1e-9, key
    dpose = np.asarray(a["pose"]) - b["pose"]
    dpose[3:] = (dpose[3:] + np.pi) % (2 * np.pi) - np.pi  # roll near +-pi: compare angles
    assert np.linalg.norm(dpose) <= 1e-9
    assert np.allclose(a["residuals"], b["residuals"], rtol=1e-9, atol=1e-12)
    assert a["ranks"] == b["ranks"] and a["status"] == b["status"]


@pytest.mark.parametrize("case", list(CASES))
def test_compiled_tick_equals_the_python_tick_over_a_closed_loop(compiled, case):
    """150 ticks (the circle starts at 2 s) of a kinematic loop driven by the Python commands,
    with exactly-zero phi at ticks 41-42: every tick compiled, equal to <= 1e-9."""
    ct, py = compiled[case], controller(**CASES[case])
    rng = np.random.default_rng(7)
    q, qd = ROBOT.q_home.copy(), np.zeros(ROBOT.n)
    m = measurement(0, q, qd, wrench_at(0, rng))
    py.reset(m)
    ct.reset(m)
    gains, zero_phi = [], 0
    for k in range(150):
        a, b = py.step(m), ct.step(m)
        assert ct.info["compiled"], f"tick {k} fell back"
        assert_same_tick(py, ct, a, b)
        gains.append(py.info["gain"].copy())
        zero_phi += int(np.all(py.info["phi"] == 0.0))
        q = q + TS * a.value
        qd = a.value + rng.normal(0, 1e-3, ROBOT.n)
        m = measurement(k + 1, q, qd, wrench_at(k + 1, rng))
    assert ct.fallbacks == 0
    assert zero_phi == 2  # the eq. (17) edge case was exercised
    if CASES[case]["gains"].law == "m5":
        assert np.ptp(np.array(gains), axis=0).max() > 0  # the law adapted


def test_certificate_is_conservative_on_random_postures(compiled):
    """Where the compiled answer is given, the pinv took ranks (3, 3, 1) and agrees."""
    ct, py = compiled["m5"], controller(**CASES["m5"])
    rng = np.random.default_rng(11)
    given = 0
    for _ in range(400):
        m = measurement(0, ROBOT.random_configuration(rng), rng.normal(0, 0.1, ROBOT.n),
                        [0.0, 0.0, -14.0, *rng.normal(0, 0.2, 3)])  # fmt: skip
        py.reset(m)
        ct.reset(m)
        try:
            a = py.step(m)
        except RunAborted:
            with pytest.raises(RunAborted):
                ct.step(m)
            continue
        b = ct.step(m)
        if ct.last_valid:
            given += 1
            assert py.info["ranks"] == [3, 3, 1]
            assert_same_tick(py, ct, a, b)
        else:  # the Python tick answered: the very same command
            assert np.array_equal(a.value, b.value) and not ct.info["compiled"]
    assert given >= 360  # the certificate is not needlessly strict


def test_level_1_rank_loss_falls_back_to_the_controllers_abort(compiled):
    ct = compiled["m5"]
    ct.reset(measurement(0, ROBOT.q_home, np.zeros(ROBOT.n), [0, 0, -15.0, 0, 0, 0]))
    with pytest.raises(RunAborted, match="Level 1 lost row rank"):
        ct.step(measurement(1, np.zeros(ROBOT.n), np.zeros(ROBOT.n), [0, 0, -15.0, 0, 0, 0]))
    assert not ct.last_valid and ct.fallbacks == 1


@pytest.mark.parametrize("case", ["m5", "m5_scalar", "fsg"])
def test_level_2_rank_loss_gives_the_python_answer_and_the_state_hands_back(compiled, case):
    """Home -> a posture where Level 2 loses a direction -> home: the middle ticks are the
    Python tick's (ranks (3, 2, 2)), the ticks after it compiled again, all equal."""
    ct, py = compiled[case], controller(**CASES[case])
    rng = np.random.default_rng(5)
    home = ROBOT.q_home
    qs = [home + rng.normal(0, 0.01, ROBOT.n) for _ in range(10)]
    qs += [Q_LEVEL2_LOST + rng.normal(0, 1e-4, ROBOT.n) for _ in range(3)]
    qs += [home + rng.normal(0, 0.01, ROBOT.n) for _ in range(10)]
    ms = [measurement(k, q, rng.normal(0, 0.01, ROBOT.n), wrench_at(k, rng)) for k, q in
          enumerate(qs)]  # fmt: skip
    py.reset(ms[0])
    ct.reset(ms[0])
    for k, m in enumerate(ms):
        a, b = py.step(m), ct.step(m)
        lost = 10 <= k < 13
        assert ct.info["compiled"] is not lost
        assert py.info["ranks"] == ([3, 2, 2] if lost else [3, 3, 1])
        assert_same_tick(py, ct, a, b)
    assert ct.fallbacks == 3


def test_the_state_round_trips_through_the_controller(compiled):
    """After 5 ticks the M5 ring buffer (3 rows) has wrapped: the flat state written into a
    fresh controller and read back is the same, and both controllers then tick alike."""
    layout = compiled["m5"].layout
    rng = np.random.default_rng(2)
    ms = [measurement(k, ROBOT.q_home + rng.normal(0, 0.01, ROBOT.n), rng.normal(0, 0.01, 7),
                      wrench_at(k, rng)) for k in range(7)]  # fmt: skip
    a, b = controller(**CASES["m5"]), controller(**CASES["m5"])
    a.reset(ms[0])
    b.reset(ms[0])
    for m in ms[:5]:
        a.step(m)
    x, y = np.zeros(layout.size), np.zeros(layout.size)
    state_from_controller(layout, a, x)
    state_to_controller(layout, x, b)
    state_from_controller(layout, b, y)
    assert np.array_equal(x, y) and x[layout.slices()["count"]][0] == 5
    for m in ms[5:]:
        assert np.array_equal(a.step(m).value, b.step(m).value)
        assert np.array_equal(a.info["gain"], b.info["gain"])


def test_the_certificate_uses_the_resolvers_noise_floor():
    import solvers.cascade_daqp_compiled
    import solvers.cascade_projector
    import solvers.pinv

    # one definition (stc.rank), imported: the same object everywhere, not an equal copy
    for module in (
        solve_000,
        solvers.pinv,
        solvers.cascade_projector,
        solvers.cascade_daqp_compiled,
    ):
        assert module.NOISE_FLOOR is rank.NOISE_FLOOR, module.__name__


def test_step_before_reset_is_an_error(cache):
    ct = CompiledTick000(controller(**CASES["m5"]), cache_dir=cache)
    with pytest.raises(StcError, match="before reset"):
        ct.step(measurement(0, ROBOT.q_home, np.zeros(ROBOT.n), [0, 0, -15.0, 0, 0, 0]))


def test_a_cached_library_is_loaded_without_a_compiler(compiled, cache, monkeypatch):
    lib = compiled["m5"].library
    mtime = lib.stat().st_mtime_ns
    monkeypatch.setenv("CC", "false")  # any compile would fail
    again = CompiledTick000(controller(**CASES["m5"]), cache_dir=cache)
    assert again.library == lib and lib.stat().st_mtime_ns == mtime


def test_compile_failure_is_a_typed_error(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "false")
    with pytest.raises(CompileError, match="false .*exit status 1") as err:
        CompiledTick000(controller(**CASES["fsg"]), cache_dir=tmp_path)
    assert isinstance(err.value, StcError)
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    with pytest.raises(CompileError, match="not found"):
        CompiledTick000(controller(**CASES["fsg"]), cache_dir=tmp_path)
    assert not list(tmp_path.glob("*.so"))  # nothing half-written left in the cache


def test_unsupported_law_and_resolver_are_config_errors(tmp_path):
    c = controller(gains=GainParams(law="m1", K_int=1.0, W=W))
    with pytest.raises(ConfigError, match="'m1'") as err:
        CompiledTick000(c, cache_dir=tmp_path)
    assert err.value.key == "controller.gains.law"
    c = SurfaceTreatment(ROBOT, SurfaceTreatmentParams(), make_resolver("pinv", damping=0.1), TS)
    with pytest.raises(ConfigError) as err:
        CompiledTick000(c, cache_dir=tmp_path)
    assert err.value.key == "resolver.damping"


def test_bench_reports_the_three_timings(cache):
    out = bench_compiled_tick(count=20, repeats=1, cache_dir=cache)
    for key in ("c_side", "python_call", "python_tick"):
        assert np.isfinite(out[key]["median_us"]) and out[key]["p99_us"] > 0
    assert out["fallback_fraction"] == 0.0


class _KeepCommands:
    """A run log that keeps only the commands, in order."""

    def __init__(self):
        self.commands = []

    def write(self, record):
        self.commands.append(record["cmd"])


def test_stc_run_option_compiled_tick_follows_the_pinv_closed_loop():
    """`[resolver] compiled_tick = true`: the C tick in the real loop gives the pinv run."""
    from sim.loop import run_loop
    from stc.app.experiment import build_closed_loop
    from stc.codegen.compiled_tick import CompiledTick000
    from stc.config import ResolverConfig, load_config

    cfg = load_config("examples/configs/polishing_sawyer.toml")
    cmds = {}
    for compiled in (False, True):
        rcfg = ResolverConfig(compiled_tick=compiled)
        plant, controller, _, safety = build_closed_loop(cfg, rcfg)
        assert isinstance(controller, CompiledTick000) == compiled
        keep = _KeepCommands()
        run_loop(plant, controller, 1.0, keep, safety=safety)
        cmds[compiled] = np.array(keep.commands)
    scale = np.abs(cmds[False]).max()
    assert np.abs(cmds[True] - cmds[False]).max() <= 1e-9 * max(scale, 1.0)


def test_compiled_tick_option_is_checked():
    from stc.app.experiment import build_closed_loop
    from stc.config import ResolverConfig, load_config

    with pytest.raises(ConfigError, match="resolver.compiled_tick"):
        ResolverConfig(method="cascade", backend="daqp", compiled_tick=True).validate()
    with pytest.raises(ConfigError, match="resolver.compiled_tick"):
        build_closed_loop(
            load_config("examples/configs/spray_puma560.toml"), ResolverConfig(compiled_tick=True)
        )
