"""Every command of the CLI against the classes of fault: bad output paths, a full disk, damaged
inputs, an interrupted run, an ``OSError`` in the middle of the work.

Wanted of each: the exit code of the README's table, one ``error:`` line without a traceback that
names the path and the reason, and no file left that looks complete but is not. The command list
is read from the CLI itself, so a command added later fails :func:`test_every_command_has_fault_cases`
until it has cases here.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import typer.main

from uavtrack.cli import app

from .harness import (
    assert_no_partial_files,
    assert_one_line_error,
    invoke,
    invoke_with_file_size_limit,
)

SWISS = "flightlogs/px4_fixedwing_swisslog1/SwissLog1.mat"

# The cheapest complete invocation of each command; ``{out}`` is its output folder, ``{log}`` a real
# flight log and ``{campaign}`` a finished mini campaign folder.
COMMANDS: dict[str, list[str]] = {
    "compare": ["compare", "--plant", "design", "--quiet", "--out", "{out}"],
    "design": ["design", "lq-tracker", "--out", "{out}"],
    "tune": ["tune", "simple-lq", "--budget", "2", "--quiet", "--out", "{out}"],
    "quadrotor": ["quadrotor", "open-loop", "--plant", "linear", "--quiet", "--out", "{out}"],
    "estimate": ["estimate", "{log}", "--no-figures", "--quiet", "--out", "{out}"],
    "fly": ["fly", "--no-figures", "--quiet", "--out", "{out}"],
    "robustness run": ["robustness", "run", "--levels", "0", "--limit-corners", "16", "--workers", "1",
                       "--quiet", "--out", "{out}"],
    "robustness report": ["robustness", "report", "{out}", "--no-figures"],
    "robustness replay": ["robustness", "replay", "{out}", "--corner", "0,1"],
    "robustness export": ["robustness", "export", "{out}"],
    "export": ["export", "ff", "--out", "{out}"],
    "identify": ["identify", "{log}", "--segment", "0:30", "--no-figures", "--out", "{out}"],
}
"""Commands whose ``{out}`` is the folder they write into (or, for report / replay / export, read)."""

NO_OUT: dict[str, list[str]] = {
    "models list": ["models", "list"],
    "models show": ["models", "show", "{file}"],
}
"""Commands without an output folder (they only print); ``{file}`` is a model file of the user's."""

FULL_DISK: dict[str, tuple[list[str], int, int]] = {
    "compare": (COMMANDS["compare"], 20_000, 2),
    "design": (COMMANDS["design"], 600, 2),
    "tune": (COMMANDS["tune"], 600, 2),
    "quadrotor": (COMMANDS["quadrotor"], 20_000, 2),
    "estimate": (COMMANDS["estimate"], 100_000, 2),
    "robustness run": (COMMANDS["robustness run"], 2_000, 74),
    "export": (COMMANDS["export"], 1_000, 2),
}
"""Commands run with a file-size limit (EFBIG, like a full disk): the limit in bytes and the exit code."""

NOT_WRITING = {"robustness report": "reads DIR; its writes are covered by the campaign tests",
               "robustness replay": "reads DIR; its writes are covered by the campaign tests",
               "robustness export": "reads DIR; its CSV target is covered below",
               "fly": "a whole flight per case; its disk-full case is in tests/experiments/test_fly_faults.py",
               "identify": "needs a log with surface channels; its disk-full case is in "
                           "tests/experiments/test_identify_command.py",
               "models list": "prints the packaged models; writes no file",
               "models show": "prints one model; writes no file"}
"""Commands left out of :data:`FULL_DISK`, with the reason."""


def _cli_commands() -> set[str]:
    group = typer.main.get_command(app)
    names = set()
    for name, command in group.commands.items():  # type: ignore[attr-defined]
        sub = getattr(command, "commands", None)
        names |= {f"{name} {s}" for s in sub} if sub else {name}
    return names


def test_every_command_has_fault_cases():
    commands = _cli_commands()
    assert commands == set(COMMANDS) | set(NO_OUT), "give every CLI command its cases in COMMANDS or NO_OUT"
    assert commands == set(FULL_DISK) | set(NOT_WRITING), "give every command a disk-full case or a reason"


def _args(name: str, out: Path, data_dir: Path | None = None) -> list[str]:
    log = str(data_dir / SWISS) if data_dir is not None else "missing.mat"
    return [part.format(out=out, log=log) for part in COMMANDS[name]]


@pytest.fixture(scope="module")
def logs(request) -> Path:
    return request.getfixturevalue("data_dir")


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_out_is_an_existing_file(name, tmp_path, data_dir):
    target = tmp_path / "taken"
    target.write_text("keep me\n")
    line = assert_one_line_error(invoke(_args(name, target, data_dir)), mentions=(str(target),))
    assert "not a folder" in line or "not a campaign folder" in line or "is a file" in line, line
    assert target.read_text() == "keep me\n"


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_out_lies_under_a_file(name, tmp_path, data_dir):
    blocker = tmp_path / "file"
    blocker.write_text("x\n")
    assert_one_line_error(invoke(_args(name, blocker / "sub" / "out", data_dir)), mentions=(str(blocker),))


@pytest.mark.parametrize("name", sorted(FULL_DISK))
def test_full_disk_leaves_no_partial_file(name, tmp_path, data_dir):
    args, limit, code = FULL_DISK[name]
    out = tmp_path / "out"
    log = str(data_dir / SWISS)
    outcome = invoke_with_file_size_limit([part.format(out=out, log=log) for part in args], limit, tmp_path)
    assert_one_line_error(outcome, code=code, mentions=("File too large",))
    assert_no_partial_files(out)


def test_export_csv_under_a_file(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x\n")
    outcome = invoke(["robustness", "export", str(tmp_path), "--csv", str(blocker / "corners.csv")])
    assert outcome.exit_code == 2 and "Traceback" not in outcome.stdout + outcome.stderr


def test_interrupted_command_exits_130(monkeypatch, tmp_path):
    import uavtrack.cli as cli

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "run_comparison", interrupted)
    outcome = invoke(["compare", "--plant", "design", "--quiet", "--out", str(tmp_path)])
    assert outcome.exit_code == 130 and outcome.error_lines == ["interrupted"]


def test_os_error_in_the_work_is_one_line(monkeypatch, tmp_path):
    import errno

    import uavtrack.cli as cli

    def disk_full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "comparison.csv"))

    monkeypatch.setattr(cli, "write_comparison", disk_full)
    outcome = invoke(["compare", "--plant", "design", "--quiet", "--out", str(tmp_path)])
    assert_one_line_error(outcome, mentions=("No space left on device", "comparison.csv"))


def test_messages_carry_user_text_without_emoji(tmp_path):
    blocker = tmp_path / ":smile:"
    blocker.write_text("x\n")
    line = assert_one_line_error(invoke(["design", "lq-tracker", "--out", str(blocker)]))
    assert ":smile:" in line and "\N{SMILING FACE WITH OPEN MOUTH AND SMILING EYES}" not in line


DAMAGED_TEXT = {
    "truncated": b"R_diag = [1, \n",
    "binary": bytes(range(128, 256)),
    "empty-table": b"[",
}
"""Damaged TOML files: cut in the middle of a value, not text at all, a broken table header."""

CONFIG_COMMANDS = {
    "design": ["design", "lq-tracker", "--config", "{file}", "--out", "{out}"],
    "tune": ["tune", "simple-lq", "--budget", "2", "--quiet", "--config", "{file}", "--out", "{out}"],
    "fly": ["fly", "--plan", "{file}", "--no-figures", "--quiet", "--out", "{out}"],
    "export": ["export", "ff", "--config", "{file}", "--out", "{out}"],
}
"""Commands that read a TOML file of the user's."""


@pytest.mark.parametrize("damage", sorted(DAMAGED_TEXT))
@pytest.mark.parametrize("name", sorted(CONFIG_COMMANDS))
def test_damaged_toml_input(name, damage, tmp_path):
    source = tmp_path / f"{damage}.toml"
    source.write_bytes(DAMAGED_TEXT[damage])
    out = tmp_path / "out"
    args = [part.format(file=source, out=out) for part in CONFIG_COMMANDS[name]]
    assert_one_line_error(invoke(args), mentions=(str(source),))
    if out.exists():
        assert_no_partial_files(out)


@pytest.mark.parametrize("name", sorted(CONFIG_COMMANDS))
def test_toml_input_that_is_a_folder(name, tmp_path):
    out = tmp_path / "out"
    args = [part.format(file=tmp_path, out=out) for part in CONFIG_COMMANDS[name]]
    assert_one_line_error(invoke(args), mentions=(str(tmp_path),))


@pytest.mark.parametrize("name", sorted(NO_OUT))
def test_printing_commands_write_nothing(name, tmp_path, monkeypatch):
    from uavtrack.models.aircraft_file import packaged_model_text

    source = tmp_path / "model.toml"
    source.write_text(packaged_model_text("MOD1"))
    monkeypatch.chdir(tmp_path)
    outcome = invoke([part.format(file=source) for part in NO_OUT[name]])
    assert outcome.exit_code == 0, outcome.stdout + outcome.stderr
    assert sorted(path.name for path in tmp_path.iterdir()) == ["model.toml"]


@pytest.mark.parametrize("name", sorted(NO_OUT))
def test_os_error_reading_a_model_is_one_line(name, monkeypatch, tmp_path):
    import errno

    import uavtrack.models.aircraft_file as aircraft_file

    def unreadable(*args, **kwargs):
        raise OSError(errno.EIO, "Input/output error", "ultrastick-nominal.toml")

    monkeypatch.setattr(aircraft_file, "packaged_model_text", unreadable)
    monkeypatch.setattr(aircraft_file, "_read_text", unreadable)
    args = [part.format(file=tmp_path / "model.toml") for part in NO_OUT[name]]
    assert_one_line_error(invoke(args), mentions=("Input/output error",))


@pytest.mark.parametrize("damage", sorted(DAMAGED_TEXT))
def test_damaged_model_file(damage, tmp_path):
    source = tmp_path / f"{damage}.toml"
    source.write_bytes(DAMAGED_TEXT[damage])
    assert_one_line_error(invoke(["models", "show", str(source)]), mentions=(str(source),))


def test_model_file_that_is_a_folder(tmp_path):
    assert_one_line_error(invoke(["models", "show", str(tmp_path)]), mentions=(str(tmp_path), "is a folder"))


def test_written_files_get_the_mode_of_a_new_file(tmp_path):
    import os

    assert invoke(["design", "lq-tracker", "--out", str(tmp_path)]).exit_code == 0
    mask = os.umask(0)
    os.umask(mask)
    assert (tmp_path / "lq-tracker.json").stat().st_mode & 0o777 == 0o666 & ~mask


def _model_without_table(folder: Path) -> Path:
    from uavtrack.models.aircraft_file import packaged_model_text

    path = folder / "plain.toml"
    path.write_text(packaged_model_text("NOMINAL").replace('name = "NOMINAL"', 'name = "PLAIN"'))
    return path


UNCERTAINTY_FAULTS = {
    "no-table": (["--model", "{plain}", "--uncertainty", "model"], ("--uncertainty model", "PLAIN", "[uncertainty]")),
    "no-model": (["--uncertainty", "model"], ("--uncertainty model", "--model")),
    "unknown-mode": (["--uncertainty", "identified"], ("--uncertainty", "identified", "thesis, model")),
    "thesis-on-a-file": (["--model", "{plain}"], ("--model", "NOMINAL", "--uncertainty model")),
    "mc-with-model": (["--model", "{table}", "--uncertainty", "model", "--mode", "mc"], ("--mode mc",)),
}
"""``robustness run --uncertainty``: arguments and what the one error line names."""


@pytest.mark.parametrize("case", sorted(UNCERTAINTY_FAULTS))
def test_robustness_uncertainty_errors_are_one_line(case, tmp_path):
    plain = _model_without_table(tmp_path)
    table = tmp_path / "table.toml"
    table.write_text(plain.read_text() + "\n[uncertainty.standard_errors]\nLp = 0.8\n")
    extra, mentions = UNCERTAINTY_FAULTS[case]
    out = tmp_path / "out"
    args = ["robustness", "run", "--levels", "0", "--samples", "2", "--workers", "1", "--quiet", "--out", str(out),
            *(part.format(plain=plain, table=table) for part in extra)]
    assert_one_line_error(invoke(args), mentions=mentions)
    assert not out.exists()  # refused before the folder is made: nothing that looks complete
