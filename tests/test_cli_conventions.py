"""The small conventions of a command-line tool, each with the real tool: shell completion
(shtab, in bash), the help text of an interrupted run, the Dask dashboard of `harness
campaign` (bokeh), and pymavlink's mavgraph.py on a run's tlog (the guide's matplotlib note).
`python -m harness`: tests/test_packaging.py."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import urllib.request
from pathlib import Path

import matplotlib
import pytest
from packaging.version import Version

from harness.cli import build_parser
from harness.core.paths import REPO_ROOT

ENV = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}


def _harness(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness", *args], capture_output=True,
                          text=True, timeout=timeout, env=ENV)


@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_bash_completes_commands_options_and_choices(tmp_path: Path) -> None:
    """docs/guide/install.md: the script `harness --print-completion bash` writes, sourced in bash,
    completes sub-commands, their options and an option's choices."""
    script = _harness("--print-completion", "bash")
    assert script.returncode == 0, script.stderr
    (tmp_path / "harness.bash").write_text(script.stdout)
    driver = """
source "$1"
complete_words() {  # what bash does on TAB: the words so far (the last one being typed)
  local label=$1; shift
  COMP_WORDS=("$@"); COMP_CWORD=$(($# - 1)); COMP_LINE="$*"; COMP_POINT=${#COMP_LINE}
  COMPREPLY=()
  _shtab_harness harness "${COMP_WORDS[COMP_CWORD]}" "${COMP_WORDS[COMP_CWORD - 1]}"
  echo "$label: ${COMPREPLY[*]}"
}
complete_words verb harness ru
complete_words option harness run --tel
complete_words choice harness run --transport ""
"""
    out = subprocess.run(["bash", "-c", driver, "bash", str(tmp_path / "harness.bash")],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    got = dict(line.split(": ", 1) for line in out.stdout.splitlines())
    assert got["verb"] == "run"
    assert "--telemetry" in got["option"].split()
    assert sorted(got["choice"].split()) == ["in_process", "udp"]


def test_run_help_says_what_an_interrupted_run_writes() -> None:
    """docs/guide/exit-codes.md: a suite cut short writes results.json for the cards it flew in
    full; the help text says the same (it used to say no reports were written)."""
    run = build_parser()._subparsers._group_actions[0].choices["run"]
    text = " ".join(run.format_help().split())
    assert "no reports are written" not in text
    assert ("the reports (results.json) are written for the cards flown in full before the "
            "signal, none if there were none") in text


def test_campaign_prints_a_dashboard_that_answers() -> None:
    """The embedded cluster's dashboard: bokeh is installed with the package, the dashboard
    listens on loopback and its status page is Dask's (not 'Dask needs bokeh')."""
    from harness.campaigns.cluster import close_client, dashboard_link, make_client

    client = make_client(1)
    try:
        link = dashboard_link(client)
        assert link.startswith("http://127.0.0.1:") and link.endswith("/status")
        with urllib.request.urlopen(link, timeout=60) as page:
            body = page.read().decode()
        assert page.status == 200 and "Dask" in body and "bokeh" in body.lower()
        assert "needs bokeh" not in body
        # the workers' statistical profiler is off (it held the flying thread's GIL)
        assert not any(client.run(lambda dask_worker: "profile" in
                                  dask_worker.periodic_callbacks).values())
    finally:
        close_client(client)


def test_a_cluster_without_its_dashboard_does_not_import_bokeh() -> None:
    """`harness campaign` without --dashboard: no dashboard, and bokeh stays unimported."""
    code = ("import sys; from harness.campaigns.cluster import close_client, make_client; "
            "c = make_client(1, dashboard=False); print('bokeh' in sys.modules); "
            "import urllib.request as u; from harness.campaigns.cluster import dashboard_link;"
            " l = dashboard_link(c); print(l.startswith('http://127.0.0.1:')); "
            "print(u.urlopen(l.replace('/status', '/health'), timeout=60).read().decode()); "
            "close_client(c)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=REPO_ROOT).stdout.split()
    assert out == ["False", "True", "ok"]  # its HTTP server still on loopback only


def test_flying_a_card_imports_no_analysis_or_plotting_library() -> None:
    """A batch `harness run` (its command module, the suite, the runner) and the ground
    import neither python-control (with SciPy's signal and stats, about 1 s) nor SciPy's
    optimizer nor pyplot: they load where they are used (the identification, the trim, the
    plot), so a bad option is rejected and a ground starts without them."""
    code = ("import sys; import harness.commands.run, harness.commands.link, "
            "harness.ground.process, harness.flight.runner; "
            "print(sorted(m for m in ('control', 'scipy.signal', 'scipy.stats', "
            "'scipy.optimize', 'matplotlib.pyplot') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=REPO_ROOT).stdout.strip()
    assert out == "[]"


def _attitude_tlog(path: Path) -> Path:
    """A tlog as a run writes it (harness.link.tlog), of ATTITUDE at 10 Hz for 2 s."""
    from pymavlink.dialects.v20 import common

    from harness.link.tlog import TlogWriter

    mav = common.MAVLink(None, srcSystem=1, srcComponent=1)
    tlog = TlogWriter(path)
    for i in range(20):
        msg = common.MAVLink_attitude_message(i * 100, 0.01 * i, 0.0, 0.0, 0.0, 0.0, 0.0)
        tlog.record_packet(msg.pack(mav), i * 100_000)
    tlog.close()
    return path


def _mavgraph_uses_plot_date() -> bool:
    import importlib.util

    source = Path(importlib.util.find_spec("pymavlink").origin).parent / "tools" / "mavgraph.py"
    return "plot_date" in source.read_text()


def test_mavgraph_on_a_tlog_does_what_the_guide_says(tmp_path: Path) -> None:
    """docs/guide/ground-stations.md's note: mavgraph.py stops on plot_date where matplotlib
    >= 3.11 meets a pymavlink that calls it, and draws otherwise; the note stays exactly while
    pymavlink's mavgraph.py calls plot_date (a fixed release turns this red until the note
    goes)."""
    png = tmp_path / "roll.png"
    res = subprocess.run([sys.executable, "-m", "pymavlink.tools.mavgraph", "--output", str(png),
                          str(_attitude_tlog(tmp_path / "link.tlog")), "ATTITUDE.roll"],
                         capture_output=True, text=True, timeout=120,
                         env={**ENV, "MPLBACKEND": "Agg"})
    if Version(matplotlib.__version__) >= Version("3.11") and _mavgraph_uses_plot_date():
        assert res.returncode != 0 and not png.exists()
        assert "AttributeError: 'Axes' object has no attribute 'plot_date'" in res.stderr
    else:
        assert res.returncode == 0 and png.is_file(), res.stderr[-300:]
    page = " ".join((REPO_ROOT / "docs" / "guide" / "ground-stations.md").read_text().split())
    assert ("`mavgraph.py` (up to 2.4.50, the newest release) calls `Axes.plot_date`"
            in page) == _mavgraph_uses_plot_date()


def test_mavlogdump_exports_a_tlog_as_csv(tmp_path: Path) -> None:
    """The guide's way around mavgraph.py: the fields as CSV, for any plotting tool."""
    res = subprocess.run([sys.executable, "-m", "pymavlink.tools.mavlogdump", "--format", "csv",
                          "--types", "ATTITUDE", str(_attitude_tlog(tmp_path / "link.tlog"))],
                         capture_output=True, text=True, timeout=120, env=ENV)
    assert res.returncode == 0, res.stderr[-300:]
    header, *rows = res.stdout.strip().splitlines()
    assert "ATTITUDE.roll" in header.split(",") and len(rows) == 20


def test_each_verb_is_listed_with_the_module_that_registers_it():
    """`harness VERB` imports only VERB's module (cli.VERB_MODULE): the lists must be what
    the modules register, or a verb would be missing from its own command line."""
    import argparse

    from harness.cli import COMMAND_MODULES, VERB_MODULE

    for module, verbs in COMMAND_MODULES.items():
        parser = build_parser((module,))
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        assert tuple(sub.choices) == verbs, module
    full = build_parser()
    sub = next(a for a in full._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) == set(VERB_MODULE)


def test_harness_ground_imports_only_its_own_command():
    """The runner starts a `harness ground` for every run: `harness VERB` builds the command
    line of VERB's module only, so the ground imports none of the other commands (JSBSim,
    pandas, Dask) before its banner."""
    code = ("import sys\nfrom harness.cli import main\n"
            "try:\n    main(['ground', '--help'])\nexcept SystemExit:\n    pass\n"
            "print(sorted(m for m in sys.modules if m.startswith('harness.commands.')))\n"
            "print('jsbsim' in sys.modules, 'pandas' in sys.modules, 'dask' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=ENV, timeout=120, check=True).stdout.splitlines()
    assert out[-2] == "['harness.commands.link']"
    assert out[-1] == "False False False"
