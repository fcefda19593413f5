"""The documentation: README as the front page, the tutorial's commands as printed, and the
generated references (CLI, card and campaign files) against the parser and the schemas.

The tutorial test takes docs/tutorial.md as its source: every ```bash block is run, in order,
exactly as the page prints it, in an empty folder beside the repository's test_cards/, and every
```{code-block} with a `:caption:` naming a file is written to that file first, as the page
tells the reader to."""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from harness.cli import build_parser
from harness.core.paths import REPO_ROOT

DOCS = REPO_ROOT / "docs"
README = REPO_ROOT / "README.md"
TUTORIAL = DOCS / "tutorial.md"
sys.path.insert(0, str(DOCS / "_ext"))
from schema_tables import _is_tagged_union, object_rows, schema_objects  # noqa: E402

SCHEMAS = [REPO_ROOT / "test_cards" / "card.schema.json",
           REPO_ROOT / "campaign_files" / "campaign.schema.json"]
FENCE = re.compile(r"^```(\S*)[^\n]*\n(.*?)^```$", re.M | re.S)


def _pages() -> list[Path]:
    """Every page of the site (docs/**/*.md), the front page excepted."""
    return sorted(p for p in DOCS.rglob("*.md") if p != DOCS / "index.md"
                  and not p.relative_to(DOCS).parts[0].startswith(("_", ".")))


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(sub.choices)


# --- README ------------------------------------------------------------------------------

def test_readme_is_a_short_front_page_that_starts_with_the_two_commands():
    lines = README.read_text().splitlines()
    assert len(lines) <= 160
    assert lines[:4] == [
        "```bash",
        "python3 -m pip install -e '.[test]' -e examples/airstar_example_law"
        " && harness run test_cards/airstar",
        "python3 -m pytest -q -n 2",
        "```"]


def test_readme_links_every_page_of_the_site():
    linked = set(re.findall(r"\]\((docs/[^)#\s]+\.md)", README.read_text()))
    missing = {str(p.relative_to(REPO_ROOT)) for p in _pages()} - linked
    assert not missing, f"README links no {sorted(missing)}"
    assert all((REPO_ROOT / link).is_file() for link in linked), linked


def test_readme_holds_no_timings_or_issue_numbers():
    """Figures that change live on the results pages, each with its machine and date."""
    text = README.read_text()
    assert not re.findall(r"\b\d+(?:\.\d+)? ?(?:ms|s|min)\b", text)
    assert not re.findall(r"#\d|\bissue \d", text)


def test_ci_runs_the_test_command_readme_gives_and_builds_the_site():
    ci = (REPO_ROOT / ".ci" / "run").read_text().splitlines()
    test_command = README.read_text().splitlines()[2]
    assert test_command in ci
    build = "python3 -m sphinx -W --keep-going -b html docs build/docs"
    assert build in ci and ci.index(build) < ci.index(test_command)


# --- the tutorial, as the page gives it --------------------------------------------------

def _tutorial_steps() -> list[tuple[str, str]]:
    """("file", "PATH\\nTEXT") for each captioned code block, ("bash", TEXT) for each bash
    block, in the page's order."""
    steps = []
    for lang, body in FENCE.findall(TUTORIAL.read_text()):
        if lang == "bash":
            steps.append(("bash", body))
        elif lang == "{code-block}":
            caption = re.search(r"^:caption: (\S+)\n", body, re.M)
            if caption:
                text = body.split("\n\n", 1)[1]
                steps.append(("file", f"{caption.group(1)}\n{text}"))
    return steps


def test_every_harness_command_of_the_tutorial_parses():
    """The fast check of the test below: each `harness ...` line of the page's bash
    blocks is a command the parser accepts, and each block is valid bash."""
    steps = _tutorial_steps()
    assert [k for k, _ in steps].count("file") == 1
    commands = [line for kind, body in steps if kind == "bash"
                for line in body.splitlines() if line.startswith("harness ")]
    verbs = {shlex.split(c)[1] for c in commands}
    assert {"run", "validate", "golden-update", "check"} <= verbs
    parser = build_parser()
    for command in commands:
        parser.parse_args(shlex.split(command)[1:])  # exits 2 on an unknown verb or option
    for kind, body in steps:
        if kind == "bash":
            assert subprocess.run(["bash", "-n", "-c", body]).returncode == 0, body


# ~50 s on the 2-core development VM (three flights of 12-17 s cards): under the ~60 s that
# would make it a slow test, so CI runs it; test_every_harness_command_of_the_tutorial_parses
# is its fast check
def test_the_tutorial_runs_as_printed(tmp_path):
    (tmp_path / "test_cards").symlink_to(REPO_ROOT / "test_cards")
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT),
               PATH=os.pathsep.join([str(Path(sys.executable).parent), os.environ["PATH"]]))
    for kind, body in _tutorial_steps():
        if kind == "file":
            name, text = body.split("\n", 1)
            (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
            (tmp_path / name).write_text(text)
            continue
        out = subprocess.run(["bash", "-euo", "pipefail", "-c", body], cwd=tmp_path, env=env,
                             capture_output=True, text=True, timeout=900)
        assert out.returncode == 0, f"{body}\n{out.stdout[-2000:]}\n{out.stderr[-2000:]}"
    results = json.loads((tmp_path / "my_results" / "results.json").read_text())
    assert "tutorial-roll-doublet" in json.dumps(results)
    junit = (tmp_path / "my_results" / "junit.xml").read_text()
    assert 'failures="0"' in junit and "tutorial-roll-doublet: " in junit
    assert (tmp_path / "my_cards" / "golden.json").is_file()


# --- the generated references ------------------------------------------------------------

def test_the_cli_reference_generates_every_sub_command_from_the_parser():
    page = (DOCS / "reference" / "cli.md").read_text()
    directives = re.findall(r"^```\{argparse\}\n(.*?)^```$", page, re.M | re.S)
    paths = []
    for body in directives:
        assert ":module: harness.cli\n" in body and ":func: build_parser\n" in body, body
        path = re.search(r"^:path: (\S+)$", body, re.M)
        paths.append(path.group(1) if path else None)
    assert paths.count(None) == 1  # the top level, without its sub-commands
    assert sorted(p for p in paths if p) == sorted(_subcommands())


def _schema_fields(schema: dict) -> set[tuple[str, str]]:
    """(object, field) for every `properties` entry anywhere in the schema, but for the tag of
    a tagged union (each branch's definition lists it as its own field)."""
    found = set()

    def walk(node, name):
        if isinstance(node, dict):
            if not _is_tagged_union(node):
                for field in node.get("properties", {}):
                    found.add((name, field))
            for key, value in node.items():
                if key in ("if", "then", "else"):  # conditions on fields listed elsewhere
                    continue
                walk(value, key if key not in ("properties", "items", "anyOf", "allOf")
                     else name)
        elif isinstance(node, list):
            for value in node:
                walk(value, name)

    walk({k: v for k, v in schema.items() if k != "$defs"}, schema.get("title", "top level"))
    for name, definition in schema.get("$defs", {}).items():
        walk(definition, name)
    return found


@pytest.mark.parametrize("path", SCHEMAS, ids=lambda p: p.name)
def test_the_schema_tables_cover_every_field(path):
    schema = json.loads(path.read_text())
    shown = {(name, row[0]) for name, obj in schema_objects(schema) for row in object_rows(obj)}
    assert _schema_fields(schema) <= shown
    page = (DOCS / "reference" / "cards.md").read_text()
    assert f"```{{schema-tables}} {path.relative_to(REPO_ROOT)}\n```" in page


def test_the_site_builds_and_its_references_list_every_option_and_field(tmp_path):
    """`sphinx-build -W` as .ci/run runs it (warnings as errors: a broken link or a missing
    page fails), then the built pages: every sub-command's every option on the CLI page, every
    card and campaign field on the card page, every page linked from the README built."""
    pytest.importorskip("sphinx", reason="the docs extra: pip install -e '.[docs]'")
    out = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b",
                          "html", str(DOCS), str(tmp_path)], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    for page in _pages():
        assert (tmp_path / page.relative_to(DOCS)).with_suffix(".html").is_file(), page
    cli = (tmp_path / "reference" / "cli.html").read_text()
    for verb, sub in _subcommands().items():
        assert f"harness {verb}" in cli, verb
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction):
                continue  # sphinx-argparse leaves out -h/--help
            for option in action.option_strings:
                assert option in cli, f"harness {verb} {option}"
    cards = (tmp_path / "reference" / "cards.html").read_text()
    for path in SCHEMAS:
        assert f'id="{path.stem.replace(".", "-")}-' in cards, path
        for name, field in _schema_fields(json.loads(path.read_text())):
            assert f"<code class=\"docutils literal notranslate\"><span class=\"pre\">{field}" \
                   f"</span></code>" in cards, (name, field)
