"""Progress of long jobs: a bar on a terminal, plain lines in a captured log (no carriage
returns), and `stc --version`."""

import io

from stc.app.cli import main
from stc.app.progress import Progress


def test_a_captured_log_gets_plain_lines_and_no_carriage_return():
    out = io.StringIO()
    bar = Progress("equiv", stream=out)
    assert not bar.terminal  # a StringIO is no terminal
    for k in range(1, 201):
        bar(k, 200)
    text = out.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    assert 10 <= len(lines) <= 12  # every tenth of the job, and the end
    assert lines[-1] == "equiv: 200/200 (100 %)"


def test_a_terminal_gets_a_bar_redrawn_in_place():
    out = io.StringIO()
    bar = Progress("pinv", stream=out, terminal=True)
    for k in range(1, 51):
        bar(k, 50, "2 failed")
    assert bar.finished
    text = out.getvalue()
    assert "pinv" in text and "50/50" in text and "2 failed" in text


def test_a_job_that_ends_early_closes_its_bar():
    out = io.StringIO()
    bar = Progress("run", stream=out, terminal=True)
    bar(3, 100)
    bar.close()
    bar(4, 100)  # nothing after close
    assert bar.finished


def test_version(capsys):
    from stc import __version__

    try:
        main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert capsys.readouterr().out.strip() == f"stc {__version__}"
