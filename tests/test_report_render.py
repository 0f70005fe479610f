"""`stc report` (one self-contained HTML page) and `stc render` (an MP4 from the tick log)."""

import base64
import ctypes.util
import json
import os
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest

from stc.app.cli import main

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "examples" / "configs" / "polishing_sawyer.toml"
DURATION = 0.5


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A short real polishing run: main pinv, closed-loop cascade:daqp, two replay backends;
    the circle starts at once so that the arm moves."""
    out = tmp_path_factory.mktemp("report") / "run"
    sets = [
        f"scenario.duration_s={DURATION}",
        'compare.replay=["daqp", "quadprog"]',
        "controller.circle_start_s=0.0",
        "controller.period=2.0",
    ]
    args = ["run", str(CONFIG), "--out", str(out)]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 0
    return out


class Page(HTMLParser):
    """What the report refers to: every attribute, the table headers, the images, the text."""

    def __init__(self):
        super().__init__()
        self.attrs: list[tuple[str, str, str]] = []
        self.headers: list[str] = []
        self.images: list[str] = []
        self.text: list[str] = []
        self._th = False
        self.style = ""
        self._in_style = False

    def handle_starttag(self, tag, attrs):
        for name, value in attrs:
            self.attrs.append((tag, name, value or ""))
        if tag == "img":
            self.images.append(dict(attrs)["src"])
        self._th = tag == "th"
        self._in_style = tag == "style"

    def handle_endtag(self, tag):
        self._th = self._in_style = False

    def handle_data(self, data):
        if self._th:
            self.headers.append(data)
        if self._in_style:
            self.style += data
        self.text.append(data)


def parse(path: Path) -> Page:
    page = Page()
    page.feed(path.read_text(encoding="utf-8"))
    return page


def test_report_is_one_self_contained_page_of_the_run(run_dir, capsys):
    assert main(["report", str(run_dir)]) == 0
    path = run_dir / "report.html"
    assert str(path) in capsys.readouterr().out
    page = parse(path)
    # every PNG of the folder is embedded, byte for byte
    pngs = sorted(run_dir.glob("*.png"))
    assert len(pngs) >= 4
    embedded = {base64.b64decode(src.split(",", 1)[1]) for src in page.images}
    for png in pngs:
        assert png.read_bytes() in embedded, png.name
    # the metrics table has a column per run, main first
    assert page.headers[page.headers.index("metric") + 1 :][:2] == ["pinv", "cascade:daqp"]
    # nothing outside the file: every reference is a data: URI or an anchor
    refs = [(t, n, v) for t, n, v in page.attrs if n in ("src", "href", "srcset", "poster")]
    assert refs and all(v.startswith(("data:", "#")) for _, _, v in refs), refs
    assert not [a for a in page.attrs if a[0] in ("link", "script", "iframe", "object")]
    assert "url(" not in page.style and "@import" not in page.style
    text = " ".join("".join(page.text).split())
    # the replay per backend against the tolerance, the manifest, the config
    for backend in ("daqp", "quadprog"):
        assert backend in page.headers or backend in text
    assert text.count("pass") >= 2 and "FAIL" not in text
    assert "finished" in text and "wall_s" in text and "config_hash" in text
    assert "[scenario]" in text and 'name = "polishing"' in text


def test_report_of_an_old_folder_and_a_failed_replay(tmp_path):
    """A folder without config.json (made before stc run wrote one) still reports; a backend
    with failures is marked FAIL; --out writes elsewhere."""
    run = tmp_path / "old"
    run.mkdir()
    metrics = {
        "ticks": 3,
        "force_rmse_N": 1.5,
        "replay_max_rel:daqp": 1e-16,
        "replay_failures:daqp": 0,
        "replay_max_rel:osqp": 1e-4,
        "replay_failures:osqp": 0,
        "replay_max_rel:piqp": 0.0,
        "replay_failures:piqp": 2,
    }
    (run / "metrics.json").write_text(json.dumps(metrics))
    manifest = {"stc": "0.1.0", "resolver": "pinv", "status": "aborted", "config_hash": "abc"}
    (run / "manifest.json").write_text(json.dumps(manifest))
    out = tmp_path / "elsewhere" / "r.html"
    out.parent.mkdir()
    assert main(["report", str(run), "--out", str(out), "--tolerance", "1e-6"]) == 0
    assert not (run / "report.html").exists()
    text = " ".join("".join(parse(out).text).split())
    assert "no config.json" in text and "abc" in text and "aborted" in text
    assert text.count("FAIL") == 2 and text.count("pass") == 1  # osqp above 1e-6, piqp failed


def test_report_refuses_a_folder_that_is_no_run(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    assert "RUN_DIR" in capsys.readouterr().err
    assert main(["report", str(tmp_path), "--tolerance", "nan"]) == 2


def _stc(*args, env=None):
    return subprocess.run(
        [sys.executable, "-m", "stc.app.cli", *args],
        cwd=ROOT,
        env={**os.environ, **(env or {})},
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_render_writes_a_playable_mp4_of_the_run(run_dir):
    iio = pytest.importorskip("imageio.v3")
    pytest.importorskip("imageio_ffmpeg")
    fps = 20
    env = {"MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    size = ["--width", "320", "--height", "240"]
    r = _stc("render", str(run_dir), "--fps", str(fps), *size, env=env)
    if r.returncode == 2 and "no OpenGL backend" in r.stderr:
        pytest.skip(f"no offscreen GL here: {r.stderr.strip()}")
    assert r.returncode == 0, r.stderr
    path = run_dir / "pinv.mp4"
    assert str(path) in r.stdout
    frames = iio.imread(path)  # (frames, height, width, 3)
    assert abs(len(frames) - DURATION * fps) <= 1
    assert frames.shape[1:] == (240, 320, 3)
    assert frames.std() > 5  # a picture, not a blank frame
    diffs = [abs(frames[k].astype(int) - frames[0]).mean() for k in range(1, len(frames))]
    assert max(diffs) > 0.5  # the arm moves along the circle: the frames differ
    assert not list(run_dir.glob(".*partial*"))
    # another run of the folder, by label, to another file
    other = run_dir / "daqp.mp4"
    r = _stc("render", str(run_dir), "--label", "cascade:daqp", "--fps", "10", "--out", str(other))
    assert r.returncode == 0, r.stderr
    assert len(iio.imread(other)) == round(DURATION * 10)


def test_render_without_gl_is_a_typed_error(run_dir):
    if ctypes.util.find_library("OSMesa"):
        pytest.skip("OSMesa is installed here: it would render")
    env = {"MUJOCO_GL": "osmesa"}  # a backend that cannot load: MuJoCo fails on import
    r = _stc("render", str(run_dir), env=env)
    assert r.returncode == 2, r.stderr
    assert "stc: error: no OpenGL backend" in r.stderr and "Traceback" not in r.stderr
    code = (
        "from stc.app.render import gl_mujoco\n"
        "from stc.errors import RenderUnavailable, StcError\n"
        "try:\n    gl_mujoco()\n"
        "except RenderUnavailable as e:\n    print(isinstance(e, StcError | RuntimeError))\n"
    )
    r = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        env={**os.environ, **env},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.stdout.strip() == "True", r.stderr


def test_render_refuses_bad_sizes_and_labels(run_dir, capsys):
    assert main(["render", str(run_dir), "--width", "641"]) == 2
    assert "--width" in capsys.readouterr().err
    assert main(["render", str(run_dir), "--fps", "0"]) == 2
    assert main(["render", str(run_dir), "--label", "cascade:nosuch"]) == 2
    assert "cascade:nosuch" in capsys.readouterr().err


def test_render_poses_the_rebuilt_model_as_the_run_logged_it(run_dir):
    """No GL needed: the model rebuilt from config.json, posed from each tick, puts the tool tip
    where the run logged it and the plate's loaded top where the scene logged it."""
    import mujoco
    import numpy as np

    from sim.record import read_log
    from stc.app.build import build_closed_loop
    from stc.app.render import frame_ticks, run_config, scene_setter

    cfg = run_config(run_dir)
    plant = build_closed_loop(cfg, cfg.resolver)[0]
    model, data = plant.model, mujoco.MjData(plant.model)
    setter = scene_setter(mujoco, model)
    obj = mujoco.mjtObj
    tip = mujoco.mj_name2id(model, obj.mjOBJ_SITE, "tip")
    plate = mujoco.mj_name2id(model, obj.mjOBJ_BODY, "plate")
    half = model.geom_size[mujoco.mj_name2id(model, obj.mjOBJ_GEOM, "plate"), 2]
    _, records = read_log(run_dir / "pinv.runlog.jsonl")
    for r in records:
        data.qpos[: plant.n] = r["q"]
        setter(data, r)
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(data.site_xpos[tip], r["pose"][:3], atol=1e-12)
        top = data.xpos[plate] + half * data.xmat[plate].reshape(3, 3)[:, 2]
        np.testing.assert_allclose(top, r["x_plate_pos"], atol=1e-12)
    # frames sample and hold the ticks: 25 ticks of 20 ms at 30 fps
    times = np.array([r["t"] for r in records])
    ticks = frame_ticks(times, 0.02, 30.0)
    assert len(ticks) == 15 and ticks[0] == 0 and ticks[-1] == 23
    assert np.all(times[ticks] <= np.arange(15) / 30 + 1e-9)
