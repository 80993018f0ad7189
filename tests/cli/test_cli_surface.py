"""The ``colony`` command's surface: --version, help on everything, validate of sweep files,
``run --set``, what ``terrain --png`` says."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

import colony
from colony.cli import build_parser, main
from tests.cli.test_run_command import SMALL

ROOT = Path(__file__).resolve().parents[2]


def parsers(parser: argparse.ArgumentParser, path: str = "colony"):
    """Every (command path, parser) of the tree, the top one first."""
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            for name, sub in action.choices.items():
                assert helps.get(name), f"{path} {name}: no help"
                yield from parsers(sub, f"{path} {name}")


def test_every_subcommand_and_option_has_help_text():
    missing = []
    seen = 0
    for path, parser in parsers(build_parser()):
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction | argparse._SubParsersAction):
                continue
            seen += 1
            if not action.help or action.help == argparse.SUPPRESS:
                missing.append(f"{path} {'/'.join(action.option_strings) or action.dest}")
    assert seen > 20
    assert missing == []


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"colony {colony.__version__}"


def test_validate_understands_sweep_files(tmp_path, capsys):
    sweep = ROOT / "scenarios" / "sweeps" / "tiny.toml"
    assert main(["validate", str(sweep)]) == 0
    out = capsys.readouterr()
    assert f"{sweep}: ok" in out.out
    assert "8 runs" in out.out
    bad = tmp_path / "bad.toml"
    bad.write_text(
        sweep.read_text()
        .replace("../quickstart.toml", str(ROOT / "scenarios" / "quickstart.toml"))
        .replace("colony.foragers = [1, 2]", "colony.foragerz = [1, 2]")
    )
    assert main(["validate", str(bad), str(sweep)]) == 2
    out = capsys.readouterr()
    assert "sweep.grid.colony.foragerz: unknown key" in out.err
    assert f"{bad}: invalid" in out.err and f"{sweep}: ok" in out.out
    # A run that check_scenario refuses (the nest inside an obstacle), as colony sweep would.
    nested = tmp_path / "nest.toml"
    nested.write_text(
        sweep.read_text()
        .replace("../quickstart.toml", str(ROOT / "scenarios" / "quickstart.toml"))
        .replace("view_radius = 20.0", "view_radius = 20.0\nnest = [-5.0, 5.0]")
    )
    assert main(["validate", str(nested)]) == 2
    assert "colony.nest" in capsys.readouterr().err


@pytest.fixture
def small(tmp_path) -> Path:
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    return path


def test_run_set_overrides_any_field_by_its_dotted_name(tmp_path, small, capsys):
    out = tmp_path / "out"
    args = ["run", str(small), "--out", str(out), "--steps", "3"]
    sets = ["--set", "colony.foragers=2", "--set", "food.patches=1", "--set", "terrain.circles=9"]
    sets += ["--set", "colony.strategy=omniscient", "--set", "food.positions=[[50.0, 60.0]]"]
    assert main([*args, *sets]) == 0, capsys.readouterr().err
    settings = json.loads((out / "summary.json").read_text())["settings"]
    assert settings["colony"]["foragers"] == 2
    assert settings["colony"]["strategy"] == "omniscient"
    assert settings["food"]["patches"] == 1
    assert settings["food"]["positions"] == [[50.0, 60.0]]
    assert settings["terrain"]["circles"] == 9
    assert settings["colony"]["speed"] == 3.0  # the rest is the scenario's


@pytest.mark.parametrize(
    ("setting", "field"),
    [
        ("colony.foragerz=2", "colony.foragerz"),
        ("colony=2", "colony"),
        ("colony.foragers=abc", "colony.foragers"),
        ("colony.foragers=0", "colony.foragers"),
        ("terrain.width=-1", "terrain.width"),
        ("colony.foragers", "--set colony.foragers"),
        ("=3", "--set"),
    ],
)
def test_run_set_bad_names_and_values_exit_2_naming_the_field(
    tmp_path, small, capsys, setting, field
):
    out = tmp_path / "out"
    assert main(["run", str(small), "--out", str(out), "--set", setting]) == 2
    err = capsys.readouterr().err
    assert f"error: {field}" in err or f"error: --set {field}:" in err, err
    assert not out.exists()


def test_terrain_png_says_what_it_wrote(tmp_path, small, capsys):
    png = tmp_path / "t.png"
    assert main(["terrain", str(small), "--png", str(png)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert any(str(png) in line and "wrote" in line for line in lines), lines
