"""`stc render RUN_DIR`: an MP4 of a run, replayed from its tick log.

The scene's MuJoCo model is rebuilt from the run's ``config.json`` exactly as ``stc run`` builds
it (:func:`stc.app.build.build_closed_loop`); each frame takes the logged tick at its time
(sample and hold: a tick log has one state per control period): the joint angles ``q`` and the
scene states the log carries (the polishing plate's base pose and slide, the sanding panel's
pose, the grinding wheel's slide), then ``mj_forward`` and an offscreen ``mujoco.Renderer``.
Frames go to ffmpeg through imageio (H.264, yuv420p: plays in browsers and players).

No physics is stepped: the video shows what was logged, not a new simulation.

Offscreen rendering needs an OpenGL backend. Without a display, ``MUJOCO_GL=egl`` is set before
MuJoCo is first imported (an explicit ``MUJOCO_GL`` is kept); a backend that cannot be loaded
is a :class:`~stc.errors.RenderUnavailable`.
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import numpy as np

from stc.errors import ConfigError, RenderUnavailable, require_extra


def gl_mujoco():
    """``mujoco``, imported with an offscreen GL backend chosen; RenderUnavailable if none loads.

    With no ``MUJOCO_GL`` and no display, EGL is chosen (MuJoCo reads the variable once, when it
    is first imported: a process that imported it already keeps its backend).
    """
    headless = not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if "mujoco" not in sys.modules and headless:
        os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        import mujoco
    except Exception as exc:  # noqa: BLE001 - MuJoCo's GL loaders raise Attribute/Runtime errors
        raise RenderUnavailable(_gl_message(exc)) from exc
    return mujoco


def _gl_message(exc: BaseException) -> str:
    gl = os.environ.get("MUJOCO_GL", "")
    return (
        f"no OpenGL backend for offscreen rendering (MUJOCO_GL={gl!r}): "
        f"{type(exc).__name__}: {exc}; on a machine without a display use MUJOCO_GL=egl "
        "(libEGL and a GPU or Mesa driver) or MUJOCO_GL=osmesa (libOSMesa)"
    )


def _writer_modules():
    require_extra("imageio_ffmpeg", "render", "stc render")  # the plugin imageio needs for MP4
    return require_extra("imageio.v2", "render", "stc render")


def run_config(run_dir: Path):
    """The run's Config, from ``config.json`` (written by ``stc run``)."""
    from stc.config import load_config

    path = Path(run_dir) / "config.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConfigError(
            "RUN_DIR",
            f"{str(path)!r} is missing or unreadable ({exc}); a run folder made by `stc run` "
            "before it wrote config.json: rerun it to render it",
        ) from exc
    return load_config(data)


def _check_hash(run_dir: Path, cfg) -> None:
    """Say so when config.json does not hash to the manifest's config_hash (another stc
    version, or a non-finite value that strict JSON wrote as null): the scene may differ."""
    from stc.app.run_folder import config_hash

    try:
        key = json.loads((run_dir / "manifest.json").read_text(encoding="utf-8"))["config_hash"]
    except (OSError, ValueError, KeyError, TypeError):
        return
    if key != config_hash(cfg):
        print(
            f"stc: warning: {run_dir / 'config.json'} hashes to {config_hash(cfg)}, the manifest "
            f"says {key}: the run was made by another stc version or config",
            file=sys.stderr,
        )


def scene_setter(mujoco, model):
    """``set(data, record)``: the logged scene states a scene's model can take, put in ``data``.

    Which states: the polishing plate (mocap base pose from ``x_plate_pos``/``x_plate_quat``,
    its slide from the unloaded height and deflection), the sanding panel (``x_panel_pose``,
    a mocap body), the grinding wheel's slide (profile height minus deflection).
    """
    obj = mujoco.mjtObj
    steps = []
    plate_base = mujoco.mj_name2id(model, obj.mjOBJ_BODY, "plate_base")
    plate_slide = mujoco.mj_name2id(model, obj.mjOBJ_JOINT, "plate_slide")
    if plate_base >= 0 and plate_slide >= 0:
        mocap, adr = model.body_mocapid[plate_base], model.jnt_qposadr[plate_slide]

        def plate(data, r):
            if "x_plate_pos" not in r:
                return
            q = r["x_unloaded_height"][0] - r["x_plate_deflection"][0]
            top, normal = np.asarray(r["x_plate_pos"]), np.asarray(r["x_plate_normal"])
            data.mocap_pos[mocap] = top - q * normal  # extras log the loaded top's centre
            data.mocap_quat[mocap] = r["x_plate_quat"]
            data.qpos[adr] = q

        steps.append(plate)
    panel = mujoco.mj_name2id(model, obj.mjOBJ_BODY, "panel")
    if panel >= 0 and model.body_mocapid[panel] >= 0:
        pmocap = model.body_mocapid[panel]

        def panel_pose(data, r):
            if "x_panel_pose" in r:
                data.mocap_pos[pmocap] = r["x_panel_pose"][:3]
                data.mocap_quat[pmocap] = r["x_panel_pose"][3:]

        steps.append(panel_pose)
    wheel = mujoco.mj_name2id(model, obj.mjOBJ_JOINT, "wheel_slide")
    if wheel >= 0:
        wadr = model.jnt_qposadr[wheel]

        def wheel_slide(data, r):
            if "x_profile_height" in r and "x_wheel_deflection" in r:
                data.qpos[wadr] = r["x_profile_height"][0] - r["x_wheel_deflection"][0]

        steps.append(wheel_slide)

    def apply(data, record: dict) -> None:
        for step in steps:
            step(data, record)

    return apply


def frame_ticks(times: np.ndarray, Ts: float, fps: float) -> np.ndarray:
    """The index of the tick shown in each frame: frame ``k`` at ``k / fps`` shows the last
    tick logged at or before it; the video lasts the run (ticks x Ts)."""
    frames = max(1, round(len(times) * Ts * fps))
    t = np.arange(frames) / fps
    return np.clip(np.searchsorted(times, t + 1e-9, side="right") - 1, 0, len(times) - 1)


def _bounds(mujoco, model, data) -> tuple[np.ndarray, np.ndarray]:
    """Corners of a world box around every geom but the planes (infinite), from each geom's
    own bounding box (``geom_aabb``: centre and half sizes in the geom frame)."""
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    corners = []
    for g in np.flatnonzero(model.geom_type != mujoco.mjtGeom.mjGEOM_PLANE):
        c, h = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        R = data.geom_xmat[g].reshape(3, 3)
        corners.append(data.geom_xpos[g] + (c + signs * h) @ R.T)
    pts = np.concatenate(corners) if corners else np.zeros((1, 3))
    return pts.min(axis=0), pts.max(axis=0)


def _camera(mujoco, model, data, name: str | None):
    """A model camera by name, or a free camera framing every geom at the first frame."""
    if name is not None:
        cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
        if cam < 0:
            names = [model.camera(i).name for i in range(model.ncam)]
            raise ConfigError("--camera", f"no camera {name!r} in the model; it has {names}")
        return cam
    cam = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(model, cam)
    lo, hi = _bounds(mujoco, model, data)
    cam.lookat[:] = 0.5 * (lo + hi)
    half = 0.5 * float(np.linalg.norm(hi - lo))  # the radius of a sphere around it all
    cam.distance = 1.05 * half / math.sin(math.radians(model.vis.global_.fovy) / 2)
    cam.azimuth, cam.elevation = 140.0, -22.0
    return cam


def _floor(mujoco, scene, z: float, centre) -> None:
    """A grey floor under the lowest geom, in the rendered scene only (the model is not
    changed: nothing a run simulated is added to it)."""
    if scene.ngeom >= scene.maxgeom:
        return
    mujoco.mjv_initGeom(
        scene.geoms[scene.ngeom],
        mujoco.mjtGeom.mjGEOM_PLANE,
        np.array([3.0, 3.0, 0.1]),
        np.array([centre[0], centre[1], z]),
        np.eye(3).ravel(),
        np.array([0.58, 0.6, 0.64, 1.0], dtype=np.float32),
    )
    scene.ngeom += 1


def check_size(width: int, height: int, fps: float) -> None:
    for key, v in (("--width", width), ("--height", height)):
        if not (16 <= v <= 4096 and v % 2 == 0):  # H.264 in yuv420p needs even sides
            raise ConfigError(key, f"must be an even number of pixels in [16, 4096], got {v!r}")
    if not (math.isfinite(fps) and 1 <= fps <= 240):
        raise ConfigError("--fps", f"must be in [1, 240] frames per second, got {fps!r}")


def render_run(
    run_dir: Path,
    label: str | None = None,
    fps: float = 30.0,
    width: int = 640,
    height: int = 480,
    out: Path | None = None,
    camera: str | None = None,
    progress=None,
) -> dict:
    """Render the run ``label`` (default: the main run) of ``run_dir`` to an MP4; returns
    ``{"path", "frames", "fps", "seconds", "ticks"}``."""
    check_size(width, height, fps)
    mujoco = gl_mujoco()
    iio = _writer_modules()
    from sim.record import read_log
    from stc.app.build import build_closed_loop
    from stc.app.run_folder import label_file

    run_dir = Path(run_dir)
    cfg = run_config(run_dir)
    labels = [cfg.resolver.label, *cfg.compare.closed_loop]
    label = label or labels[0]
    log = run_dir / f"{label_file(label)}.runlog.jsonl"
    if label not in labels or not log.is_file():
        raise ConfigError(
            "--label", f"no tick log of {label!r} in {str(run_dir)!r}; its runs: {labels}"
        )
    _check_hash(run_dir, cfg)
    header, records = read_log(log)
    if not records:
        raise ConfigError("--label", f"{str(log)!r} holds no tick")
    plant = build_closed_loop(cfg, cfg.resolver)[0]  # the plant is the same for every resolver
    model, n = plant.model, plant.n
    model.vis.global_.offwidth = max(width, model.vis.global_.offwidth)
    model.vis.global_.offheight = max(height, model.vis.global_.offheight)
    head = model.vis.headlight  # brighter than MuJoCo's default on a model with no light
    head.ambient[:], head.diffuse[:] = (0.35, 0.35, 0.35), (0.75, 0.75, 0.75)
    data = mujoco.MjData(model)
    set_scene = scene_setter(mujoco, model)

    def pose(record: dict) -> None:
        data.qpos[:n] = record["q"]
        set_scene(data, record)
        data.time = record["t"]
        mujoco.mj_forward(model, data)

    pose(records[0])
    cam = _camera(mujoco, model, data, camera)
    lo, hi = _bounds(mujoco, model, data)
    floor_z, centre = float(lo[2]) - 0.005, 0.5 * (lo + hi)
    Ts = float(header.get("Ts", plant.config.Ts))
    ticks = frame_ticks(np.array([r["t"] for r in records]), Ts, fps)
    path = Path(out) if out is not None else run_dir / f"{label_file(label)}.mp4"
    partial = path.with_name(f".{path.stem}.partial.mp4")  # ffmpeg picks the format by suffix
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as exc:  # noqa: BLE001 - mujoco.FatalError, ImportError, ValueError...
        raise RenderUnavailable(_gl_message(exc)) from exc
    try:
        with (
            renderer,
            iio.get_writer(
                partial, fps=fps, codec="libx264", pixelformat="yuv420p", macro_block_size=2
            ) as writer,
        ):
            for k, i in enumerate(ticks):
                pose(records[i])
                renderer.update_scene(data, camera=cam)
                _floor(mujoco, renderer.scene, floor_z, centre)
                writer.append_data(renderer.render())
                if progress:
                    progress(k + 1, len(ticks))
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)
    frames, seconds = len(ticks), len(ticks) / fps
    return dict(path=str(path), frames=frames, fps=fps, seconds=seconds, ticks=len(records))
