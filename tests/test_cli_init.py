"""``resetband init`` writes the shipped templates (the repository's examples, package data); the command line's
help is plain text and points at ``init``; ``tune`` reports its stages; value typos get a did-you-mean; messages
say ``--force``, not ``force=True``."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

from resetband import templates
from resetband.cli import main
from resetband.config import load_config
from resetband.tune import tune_config

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
CONFIGS = Path(str(templates.CONFIGS))


def test_the_templates_are_the_repository_examples_byte_for_byte() -> None:
    shipped = sorted(p.name for p in CONFIGS.iterdir())
    tomls = sorted(p.name for p in EXAMPLES.glob("*.toml"))
    assert templates.example_names() == [n.removesuffix(".toml") for n in tomls], (
        "every examples/*.toml is a template: copy it to python/resetband/configs/"
    )
    for name in shipped:
        assert (CONFIGS / name).read_bytes() == (EXAMPLES / name).read_bytes(), f"configs/{name} differs from examples/"


@pytest.mark.parametrize("example", templates.example_names())
def test_init_writes_the_commented_example_which_tune_reads(tmp_path: Path, capsys, example: str) -> None:
    target = tmp_path / "cfg" / "my_stage.toml"
    assert main(["init", "--example", example, str(target)]) == 0
    text = target.read_text()
    assert text.lstrip().startswith("#"), "the template is commented"
    assert tomllib.loads(text) == tomllib.loads((EXAMPLES / f"{example}.toml").read_text())
    assert "resetband tune my_stage.toml" in text or f"examples/{example}.toml" not in text
    cfg = load_config(target)  # every data file it names was copied beside it
    assert cfg.loop.fs > 0
    out = capsys.readouterr().out
    assert f"resetband tune {target}" in out


def test_init_copies_the_measured_data_the_frd_example_names(tmp_path: Path) -> None:
    written = templates.write_template(tmp_path / "stage.toml", "stage_frd")
    assert [p.name for p in written] == ["stage.toml", "stage_frf.csv"]
    assert (tmp_path / "stage_frf.csv").read_bytes() == (EXAMPLES / "stage_frf.csv").read_bytes()


def test_init_refuses_to_overwrite_without_force(tmp_path: Path, capsys) -> None:
    target = tmp_path / "a.toml"
    target.write_text("# mine\n")
    assert main(["init", str(target)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("resetband init: error:")
    assert "--force" in err
    assert target.read_text() == "# mine\n"
    assert main(["init", "--force", str(target)]) == 0
    assert "[plant]" in target.read_text()


def test_init_refuses_an_unknown_example_and_a_name_without_toml(tmp_path: Path, capsys) -> None:
    with pytest.raises(SystemExit):
        main(["init", "--example", "wafer", str(tmp_path / "a.toml")])
    assert "invalid choice: 'wafer'" in capsys.readouterr().err
    assert main(["init", str(tmp_path / "a.txt")]) == 2
    assert "must end in .toml" in capsys.readouterr().err


@pytest.mark.parametrize("command", [[], ["study"], ["init"], ["tune"]])
def test_help_is_plain_text(capsys, command: list[str]) -> None:
    with pytest.raises(SystemExit):
        main([*command, "--help"])
    out = capsys.readouterr().out
    assert not re.search(r"``|:func:|:class:|:mod:", out), out


def test_tune_help_points_at_init_not_at_a_repository_path(capsys) -> None:
    with pytest.raises(SystemExit):
        main(["tune", "--help"])
    out = capsys.readouterr().out
    assert "resetband init" in out
    assert "examples/" not in out


def test_a_misspelt_controller_type_gets_a_did_you_mean(tmp_path: Path, capsys) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text((EXAMPLES / "mass.toml").read_text().replace('type = "cglp_pid"', 'type = "cglp_pdi"'))
    assert main(["tune", str(cfg), "--out", str(tmp_path / "out")]) == 2
    assert "did you mean 'cglp_pid'?" in capsys.readouterr().err


def test_a_refused_folder_says_the_option_not_the_keyword(tmp_path: Path, capsys) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep\n")
    assert main(["tune", str(EXAMPLES / "mass.toml"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--force" in err
    assert "force=True" not in err


def test_tune_reports_each_stage_and_leaves_no_bar(tmp_path: Path, capsys) -> None:
    tune_config(EXAMPLES / "mass.toml", tmp_path / "out", quick=True, progress=True)
    err = capsys.readouterr().err
    lines = re.findall(r"resetband tune \[(\d+)/(\d+), [\d.]+ s\] (.+)", err)
    assert [int(i) for i, _, _ in lines] == list(range(1, 9))
    assert {int(n) for _, n, _ in lines} == {8}
    assert "the simulation-verified band" in lines[2][2]
    assert err.endswith("\r"), "tqdm clears the bar (leave=False): the last thing written is a carriage return"


def test_tune_without_progress_writes_nothing_on_stderr(tmp_path: Path, capsys) -> None:
    tune_config(EXAMPLES / "mass.toml", tmp_path / "out", quick=True, progress=False)
    assert capsys.readouterr().err == ""
