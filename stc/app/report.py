"""`stc report RUN_DIR`: one self-contained HTML page of a `stc run` folder.

The page holds what the folder holds, read back and nothing recomputed: the manifest (status,
versions, wall time), the config the run was made with (``config.json``), the metrics of the
main run and of each ``[compare] closed_loop`` run side by side, the replay agreement of every
backend (``replay.json``) against the tolerance, and every PNG of the folder. Images are
embedded as base64 ``data:`` URIs and the CSS is inline: the file can be mailed or archived
alone and opens with no network.
"""

from __future__ import annotations

import base64
import html
import json
import math
from pathlib import Path

from stc.atomic import write_text_atomic
from stc.errors import ConfigError

REPORT_NAME = "report.html"

CSS = """
body{font:15px/1.45 system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;color:#1d2330;
margin:0;background:#f4f5f7}
main{max-width:1180px;margin:0 auto;padding:24px 28px 60px;background:#fff}
h1{font-size:24px;margin:0 0 4px}h2{font-size:19px;margin:30px 0 10px;border-bottom:2px solid
#e1e4ea;padding-bottom:4px}.sub{color:#5a6272;margin:0 0 14px}
table{border-collapse:collapse;font-size:13.5px;margin:4px 0 8px}
th,td{border:1px solid #d8dce3;padding:3px 10px;text-align:left;vertical-align:top}
th{background:#eef1f5}td.num{text-align:right;font-variant-numeric:tabular-nums;
font-family:ui-monospace,Menlo,Consolas,monospace}
tr:nth-child(even) td{background:#fafbfc}
pre{background:#f6f8fa;border:1px solid #e1e4ea;padding:10px 14px;font-size:12.5px;
overflow:auto}
.badge{display:inline-block;padding:1px 9px;border-radius:10px;font-weight:600;color:#fff}
.ok{background:#2e8540}.bad{background:#c62828}.na{background:#8a909c}
.grid{display:grid;grid-template-columns:repeat(auto-fill,minmax(520px,1fr));gap:14px}
figure{margin:0;border:1px solid #e1e4ea;padding:6px;background:#fff}
figure img{width:100%;height:auto;max-height:440px;object-fit:contain;display:block}
figcaption{font-size:13px;color:#5a6272}
.note{color:#7a4b00;background:#fff6e0;border:1px solid #f0d9a0;padding:6px 10px}
"""


def _read_json(path: Path):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):  # absent, torn or not JSON: shown as absent
        return None


def _e(value) -> str:
    return html.escape(str(value), quote=True)


def _fmt(value) -> str:
    if isinstance(value, bool) or value is None:
        return "-" if value is None else str(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.6g}" if math.isfinite(value) else str(value)
    return str(value)


def _number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def run_labels(metrics: dict, manifest: dict, config: dict | None) -> list[str]:
    """The main run's label, then each closed-loop comparison's (as the metrics keys name them)."""
    main = manifest.get("resolver") or metrics.get("resolver") or "main"
    others: list[str] = []
    for key in metrics:
        if "/" in key and not key.startswith("replay"):
            label = key.rsplit("/", 1)[0]
            if label not in others:
                others.append(label)
    if config is not None:  # the config's order, where it names them
        order = config.get("compare", {}).get("closed_loop", [])
        others.sort(key=lambda lab: order.index(lab) if lab in order else len(order))
    return [main, *others]


def metrics_rows(metrics: dict, labels: list[str]) -> list[tuple[str, list]]:
    """Rows ``(name, value per label)``: the main run's numeric metrics, as ``stc run`` prints
    them (``metrics_table``), plus ``aborted`` when a run has a reason."""
    main = {k: v for k, v in metrics.items() if "/" not in k and not k.startswith("replay")}
    names = [k for k, v in main.items() if _number(v) or v is None]
    prefixes = [""] + [f"{lab}/" for lab in labels[1:]]
    rows = [(n, [metrics.get(p + n) for p in prefixes]) for n in names]
    aborted = [metrics.get(p + "aborted") or "" for p in prefixes]
    if any(aborted):
        rows.append(("aborted", aborted))
    return rows


def replay_rows(replay: dict | None, metrics: dict) -> list[tuple[str, float | None, int | None]]:
    """``(backend, max_rel, failures)`` of every replay backend."""
    results = (replay or {}).get("results") or {
        k: v for k, v in metrics.items() if k.startswith("replay_")
    }
    backends = (replay or {}).get("backends") or [
        k.split(":", 1)[1] for k in results if k.startswith("replay_max_rel:")
    ]
    return [
        (b, results.get(f"replay_max_rel:{b}"), results.get(f"replay_failures:{b}"))
        for b in backends
    ]


def _toml_value(value) -> str:
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "nan"  # a non-finite float, written as null by the strict JSON of config.json
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + "}"
    return repr(value)


def config_toml(config: dict, prefix: str = "") -> str:
    """The config as TOML-like text, a table per section (for reading, not for parsing)."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in config.items() if not isinstance(v, dict)]
    for k, v in config.items():
        if isinstance(v, dict):
            body = config_toml(v, f"{prefix}{k}.")
            lines += ["", f"[{prefix}{k}]"] + ([body] if body else [])
    return "\n".join(lines).strip("\n")


def _table(head: list[str], rows: list[list[str]], numeric_from: int = 1) -> str:
    out = ["<table><thead><tr>", *(f"<th>{_e(h)}</th>" for h in head), "</tr></thead><tbody>"]
    for row in rows:
        cells = (
            f'<td class="num">{c}</td>' if i >= numeric_from else f"<td>{c}</td>"
            for i, c in enumerate(row)
        )
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</tbody></table>")
    return "".join(out)


def _badge(ok: bool | None, yes: str = "pass", no: str = "FAIL") -> str:
    if ok is None:
        return '<span class="badge na">n/a</span>'
    return f'<span class="badge {"ok" if ok else "bad"}">{yes if ok else no}</span>'


def _png_uri(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def plot_files(run_dir: Path, manifest: dict) -> list[Path]:
    """Every PNG of the folder: the manifest's plots in their order, then any other."""
    pngs = {p.name: p for p in sorted(run_dir.glob("*.png")) if p.is_file()}
    named = [pngs.pop(n) for n in manifest.get("plots", []) if n in pngs]
    return named + list(pngs.values())


def build_report(run_dir: Path, tolerance: float | None = None) -> str:
    """The HTML text of the report of ``run_dir``."""
    run_dir = Path(run_dir)
    manifest = _read_json(run_dir / "manifest.json")
    if not isinstance(manifest, dict):
        raise ConfigError("RUN_DIR", f"{str(run_dir)!r} holds no readable manifest.json")
    metrics = _read_json(run_dir / "metrics.json") or manifest.get("metrics") or {}
    config = _read_json(run_dir / "config.json")
    replay = _read_json(run_dir / "replay.json")
    tol_from = "--tolerance"
    if tolerance is None:
        tolerance = ((config or {}).get("equiv") or {}).get("tolerance", 1e-9)
        tol_from = "equiv.tolerance" if config else "default equiv.tolerance"
    status = str(manifest.get("status", "unknown"))
    labels = run_labels(metrics, manifest, config)
    title = f"{manifest.get('scenario', '?')} / {manifest.get('resolver', '?')}"

    parts = [
        '<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">',
        f"<title>stc report: {_e(title)}</title><style>{CSS}</style></head><body><main>",
        f"<h1>stc run: {_e(title)} {_badge(status == 'finished', 'finished', status)}</h1>",
        f'<p class="sub">{_e(run_dir.resolve())}</p>',
        "<h2>Run</h2>",
    ]
    info = {k: v for k, v in manifest.items() if k not in ("metrics", "plots")}
    if _number(info.get("wall_s")):
        info["wall_s"] = f"{info['wall_s']:.2f} s"
    if metrics.get("reused_runs"):
        info["reused_runs"] = ", ".join(metrics["reused_runs"])
    parts.append(_table(["field", "value"], [[_e(k), _e(v)] for k, v in info.items()], 9))

    parts.append(f"<h2>Metrics ({len(labels)} run{'s' if len(labels) > 1 else ''})</h2>")
    rows = [[_e(n), *(_e(_fmt(v)) for v in vals)] for n, vals in metrics_rows(metrics, labels)]
    parts.append(_table(["metric", *labels], rows) if rows else "<p>no metrics recorded</p>")

    parts.append("<h2>Replay agreement</h2>")
    reps = replay_rows(replay, metrics)
    if reps:
        worst = (replay or {}).get("results", metrics).get("replay_max_rel")
        parts.append(
            f"<p>Every recorded tick of the main run ({_e(labels[0])}) re-solved by each "
            f"backend; max relative disagreement against tolerance {tolerance:.0e} "
            f"({_e(tol_from)}). Worst: {_e(_fmt(worst))}.</p>"
        )
        table = []
        for b, rel, fails in reps:
            ok = None if rel is None else (fails == 0 and rel <= tolerance)
            table.append([_e(b), _e(_fmt(rel)), _e(_fmt(fails)), _badge(ok)])
        parts.append(_table(["backend", "max_rel", "failures", f"≤ {tolerance:.0e}"], table))
    else:
        parts.append("<p>no replay backend in this run (<code>[compare] replay</code>)</p>")

    parts.append("<h2>Plots</h2>")
    pngs = plot_files(run_dir, manifest)
    figures = [
        f'<figure><img alt="{_e(p.name)}" src="{_png_uri(p)}"><figcaption>{_e(p.name)}'
        "</figcaption></figure>"
        for p in pngs
    ]
    parts.append(f'<div class="grid">{"".join(figures)}</div>' if figures else "<p>no plots</p>")

    parts.append("<h2>Config</h2>")
    if isinstance(config, dict):
        parts.append(
            "<p>From <code>config.json</code>: the config as run, <code>--set</code> applied; "
            "the stc tables with every default, the plant, safety, scene and controller tables "
            "as given (their defaults live beside their code).</p>"
            f"<pre>{_e(config_toml(config))}</pre>"
        )
    else:
        parts.append(
            '<p class="note">This folder holds no <code>config.json</code> (a run made before '
            f"<code>stc run</code> wrote one); its config hash is "
            f"<code>{_e(manifest.get('config_hash', '?'))}</code>.</p>"
        )
    parts.append("</main></body></html>\n")
    return "\n".join(parts)


def write_report(run_dir: Path, out: Path | None = None, tolerance: float | None = None) -> Path:
    """Write the report of ``run_dir`` to ``out`` (default ``run_dir/report.html``), atomically."""
    path = Path(out) if out is not None else Path(run_dir) / REPORT_NAME
    return write_text_atomic(path, build_report(Path(run_dir), tolerance))
