"""The outputs of the main jobs do not change under a refactor (normalised digests, ``outputs.json``).

Each command of :mod:`tests.golden.commands` runs as a user runs it; the digests of its files
(:mod:`tests.golden.digests`: timings, dates, revisions, paths and the campaign hash masked,
everything else byte for byte, TOML by its parsed content) and its exit code must equal the
fixture. A change of an output on purpose regenerates the fixture (``python
tests/golden/make_fixture.py``) in a commit of its own that says why.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from .commands import COMMANDS, run
from .digests import folder_digests

FIXTURE = json.loads((Path(__file__).resolve().parent / "outputs.json").read_text())


def test_fixture_covers_every_golden_command() -> None:
    assert set(FIXTURE) == set(COMMANDS)


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_outputs_equal_the_fixture(name: str, tmp_path: Path, data_dir: Path) -> None:
    code, out = run(name, tmp_path, data_dir)
    digests = folder_digests(out, {str(out): "<out>", str(data_dir): "<data>"})
    expected = FIXTURE[name]
    missing = sorted(set(expected["files"]) - set(digests))
    extra = sorted(set(digests) - set(expected["files"]))
    changed = sorted(path for path in set(digests) & set(expected["files"]) if digests[path] != expected["files"][path])
    assert (code, missing, extra, changed) == (expected["exit_code"], [], [], []), (
        f"{name}: exit {code} (fixture {expected['exit_code']}); missing {missing}, new {extra}, changed {changed}")
