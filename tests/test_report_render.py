"""`stc report`: one self-contained HTML page of a run folder."""

import base64
import json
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
