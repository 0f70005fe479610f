"""Everything one ``stc run`` builds, and the check that all of it can be built.

:func:`preflight` builds each run's objects and every replay backend before any run starts, so
that a bad plant, scene, controller, safety or ``[compare]`` value fails at once, before
anything in ``--out`` is renamed or written (not after a long main run).
"""

from __future__ import annotations

import contextlib

from sim.plant import Plant, PlantConfig
from sim.scenes import make_scene
from solvers import available_backends, make_resolver
from solvers.registry import capabilities, cascade_resolver, compiled_cascades
from solvers.replay import RecordingResolver
from stc.config import Config, ResolverConfig, build_dataclass, resolver_from_spec
from stc.controllers import controller_classes, controller_tables
from stc.errors import ConfigError, SolverNotFound
from stc.robots.config import RobotConfig, build_robot
from stc.safety import SafetyConfig, SafetyMonitor

#: the longest run accepted: the main run keeps every tick's hierarchy in memory for the replay
#: and its log takes ~5 KiB a tick (250 000 ticks: ~1.2 GiB of log; 83 min at Ts = 20 ms)
MAX_TICKS = 250_000


def run_ticks(cfg: Config, Ts: float) -> int:
    """Ticks of the run, checked: at least one and at most :data:`MAX_TICKS`."""
    ticks = round(cfg.scenario.duration_s / Ts)
    if not 1 <= ticks <= MAX_TICKS:
        raise ConfigError(
            "scenario.duration_s",
            f"{cfg.scenario.duration_s:g} s at Ts = {Ts:g} s is {ticks:g} ticks; a run needs "
            f"between 1 and {MAX_TICKS} ticks (memory for the replay, ~5 KiB of log a tick)",
        )
    return ticks


def preflight(cfg: Config) -> None:
    """Build every object the job needs (each run's plant, scene, controller, safety and
    resolver; every replay backend) so that a bad config fails before anything in ``--out``
    is renamed or written, not after the main run."""
    main = cfg.resolver
    plant = build_closed_loop(cfg, main)[0]
    run_ticks(cfg, plant.config.Ts)
    for i, spec in enumerate(cfg.compare.closed_loop):
        key = f"compare.closed_loop[{i}]"
        with _named(key):
            try:
                build_closed_loop(cfg, resolver_from_spec(spec, main.rtol))
            except ConfigError as exc:  # the run's resolver and the config disagree: name both
                if exc.key == key:
                    raise
                raise ConfigError(key, f"{spec!r} cannot run this config: {exc}") from exc
    for backend in replay_backends(cfg.compare.replay, main.form):
        with _named("compare.replay"):
            cascade_resolver(backend, rtol=main.rtol, form=main.form)


@contextlib.contextmanager
def _named(key: str):
    """A backend that cannot be found, reported as the config key that asked for it."""
    try:
        yield
    except SolverNotFound as exc:
        raise ConfigError(key, str(exc)) from exc


def build_closed_loop(cfg: Config, rcfg: ResolverConfig, record: bool = False):
    """``(plant, controller, resolver, safety)`` of one run, as ``stc run`` builds them.

    The resolver is wrapped in a :class:`RecordingResolver` (keeping every tick when
    ``record``, for the replay through the other backends).
    """
    scene = scene_and_robot(cfg)
    plant_cfg = build_dataclass(PlantConfig, {"seed": cfg.scenario.seed, **cfg.plant}, "plant")
    if "tool" not in cfg.plant and hasattr(scene, "tool"):  # the scene's tool, unless overridden
        plant_cfg.tool = scene.tool
    plant = Plant(scene, plant_cfg)
    inner = make_resolver(rcfg.method, **rcfg.resolver_options())
    resolver = RecordingResolver(inner, keep=record)
    cls, params_cls = controller_classes(cfg.scenario.controller)
    params = build_dataclass(params_cls, cfg.controller, "controller")
    tables = {t: getattr(cfg, t) for t in controller_tables(cfg.scenario.controller)}
    if cfg.stack and "stack" not in tables:
        raise ConfigError(
            "stack",
            f"only the 'stack' controller reads [stack], the run's is {cfg.scenario.controller!r}",
        )
    controller = cls(plant.robot, params, resolver, plant_cfg.Ts, **tables)
    if rcfg.compiled_tick:
        if getattr(params, "compiled", False):  # the whole tick, or its rows: one of them
            raise ConfigError(
                "controller.compiled",
                "resolver.compiled_tick compiles the whole tick already; set one of the two",
            )
        controller = _compiled(controller, cfg.scenario.controller)
    q0 = getattr(controller, "initial_q", None)  # a controller may start at its paper's q(0)
    if q0 is not None:
        plant.reset(q0)
    safety = SafetyMonitor(
        plant.robot, build_dataclass(SafetyConfig, cfg.safety, "safety"), plant_cfg.Ts
    )
    return plant, controller, resolver, safety


def scene_and_robot(cfg: Config):
    """The scene of ``[scenario] name`` around the arm of ``[robot]`` when there is one (built
    here, so that its errors name ``robot.*``; it replaces the scene's own robot)."""
    if not cfg.robot:
        return make_scene(cfg.scenario.name, cfg.scene)
    if "robot" in cfg.scene:
        raise ConfigError("scene.robot", "the robot is given by [robot]; remove scene.robot")
    robot = build_robot(build_dataclass(RobotConfig, cfg.robot, "robot"))
    scene = make_scene(cfg.scenario.name, cfg.scene, robot=robot.name)
    scene.robot = robot  # the plant uses a built robot as it is
    if hasattr(scene, "robot_options"):  # those were for the scene's own robot
        scene.robot_options = {}
    return scene


def _compiled(controller, name: str):
    """The C export of the controller's tick (stc.codegen): only 000 has one."""
    if name != "surface_treatment":
        raise ConfigError(
            "resolver.compiled_tick",
            f"only the surface_treatment controller (000) has a C export, got {name!r}",
        )
    from stc.codegen.compiled_tick import CompiledTick000

    return CompiledTick000(controller)


def replay_backends(spec: list[str], form: str = "reduced") -> list[str]:
    if spec != ["all"]:
        return list(spec)
    # every backend that declares the form (a compiled cascade poses the reduced form only)
    return [b for b in available_backends() + compiled_cascades() if form in capabilities(b).forms]
