"""The documents' numbers are the model's: docs/make_numbers.py, compared.

Every result the README, docs/*.md, deploy/README.md and assets/cycles/README.md state
sits in a generated fragment (``<!-- numbers: NAME -->``); this test computes every
fragment from the model in this process and compares it with the committed text, naming
each stale number (run ``python docs/make_numbers.py`` and commit). It also checks that
the comparison catches a changed number, and that the two set-up commands are still the
README's first two ``bash`` blocks (``.ci/run`` reads the second as the test command).
"""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _load():
    spec = importlib.util.spec_from_file_location("make_numbers", REPO / "docs" / "make_numbers.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("make_numbers", module)
    spec.loader.exec_module(module)
    return module


make_numbers = _load()


@pytest.fixture(scope="module")
def results():
    """One set of model answers for every test here (about 15 s to compute)."""
    return make_numbers.Results()


@pytest.mark.slow  # all the documents' numbers from the model: 22 s on a loaded two-core machine
def test_every_generated_number_matches_the_model(results):
    stale, problems = make_numbers.run(check=True, results=results)
    assert not problems, "\n".join(problems)
    assert not stale, ("stale numbers (python docs/make_numbers.py, then commit):\n"
                       + "\n".join(map(str, stale)))


@pytest.mark.slow  # all the documents' numbers from the model: 22 s on a loaded two-core machine
def test_the_check_names_a_changed_number(results, tmp_path):
    # the README's defaults table with E's gain changed from what the model gives
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    block = re.search(r"<!-- numbers: defaults-table -->\n(.*?)<!-- /numbers -->", readme,
                      re.S)
    row = re.search(r"^\| E \|.*\| ([+\-]\d+\.\d) % \|$", block[1], re.M)
    assert row, "no row E with a gain in the README's defaults table"
    true = row[1]
    wrong = f"{float(true) - 0.1:+.1f}"
    changed = readme.replace(row[0], row[0].replace(f"| {true} % |", f"| {wrong} % |"))
    (tmp_path / "README.md").write_text(changed, encoding="utf-8")
    for name in make_numbers.DOCUMENTS[1:]:  # the others as committed
        for path in REPO.glob(name):
            dest = tmp_path / path.relative_to(REPO)
            dest.parent.mkdir(parents=True, exist_ok=True)
            dest.write_text(path.read_text(encoding="utf-8"), encoding="utf-8")
    stale, problems = make_numbers.run(check=True, root=tmp_path, results=results)
    assert not problems
    assert [(s.path, s.name, s.written, s.generated) for s in stale] == [
        ("README.md", "defaults-table", wrong, true)]
    line = changed.splitlines()[stale[0].line - 1]
    assert line.startswith("| E |") and wrong in line, (stale[0], line)
    # and --check leaves the document as it was
    assert (tmp_path / "README.md").read_text(encoding="utf-8") == changed


@pytest.mark.slow  # all the documents' numbers from the model: 22 s on a loaded two-core machine
def test_an_unknown_or_missing_fragment_is_an_error(results, tmp_path):
    (tmp_path / "README.md").write_text("<!-- numbers: no-such-thing -->\nx\n<!-- /numbers -->\n",
                                        encoding="utf-8")
    _, problems = make_numbers.run(check=True, root=tmp_path, results=results)
    assert any("unknown fragment 'no-such-thing'" in p for p in problems)
    assert any("fragment 'defaults-table' is in no document" in p for p in problems)


def test_differences_are_reported_number_by_number():
    stale = make_numbers.differences("X.md", "f", "a 1.5 b\nc 2.0 % d\n", "a 1.5 b\nc 2.1 % d\n",
                                     10)
    assert [(s.line, s.written, s.generated) for s in stale] == [(11, "2.0", "2.1")]
    assert "X.md:11: [f]" in str(stale[0])


def test_the_set_up_commands_are_the_first_two_bash_blocks():
    lines = (REPO / "README.md").read_text(encoding="utf-8").splitlines()
    firsts = [lines[i + 1] for i, line in enumerate(lines[:-1]) if line == "```bash"][:2]
    assert firsts == [
        "python3 -m venv .venv && .venv/bin/pip install . && .venv/bin/recs serve",
        "python3 -m venv .venv && .venv/bin/pip install -e '.[test]' && "
        ".venv/bin/python -m pytest -n 2",
    ]
    # and the statement of what the tool is comes before them
    intro = "\n".join(lines[:lines.index("```bash")])
    assert "Harada & Fujimoto" in intro and "Python ≥ 3.11" in intro
