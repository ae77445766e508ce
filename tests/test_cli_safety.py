"""The command line never leaks, hangs or clobbers: CSV paths stay inside the config's folder (or are given on the
command line), errors show at most the offending field, only regular files of bounded size are read, ``--out``
is checked before any computation and written through temporary files, hostile TOML and hostile names end in
one clean message, and every other failure is one line with exit status 2 (a traceback only with ``--debug``)."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from resetband import _files, config, config_sections, study, tune
from resetband.cli import main
from resetband.config import ConfigError, load_config

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
MASS_TOML = (EXAMPLES / "mass.toml").read_text()
SINE = 5e-3 * np.sin(2 * np.pi * 5 * np.arange(2000) / 1e4)


def with_csv(csv: str) -> str:
    """The mass config with a CSV reference instead of the sine."""
    text = MASS_TOML.replace("amplitude = 5e-3         # m\nfrequency_hz = 6.4", f'csv = "{csv}"')
    assert text != MASS_TOML
    return text


def write_config(folder: Path, text: str, name: str = "cfg.toml") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def one_line_error(capsys: pytest.CaptureFixture[str], command: str) -> str:
    err = capsys.readouterr().err
    assert err.startswith(f"resetband {command}: error: "), err
    assert len(err.strip().splitlines()) == 1, err
    return err


# --- CSV paths and what errors show --------------------------------------------------------------------------------
def test_csv_outside_the_config_folder_is_refused_and_never_read(tmp_path: Path) -> None:
    (tmp_path / "secret.csv").write_text("TOPSECRET\nhunter2-password,1\n")
    cfg = write_config(tmp_path / "cfg", with_csv("../secret.csv"))
    with pytest.raises(ConfigError, match=r"\[reference\] csv = \"../secret.csv\": must be a file inside") as info:
        load_config(cfg)
    assert "hunter2" not in str(info.value)
    assert "TOPSECRET" not in str(info.value)


@pytest.mark.parametrize("target", ["/etc/passwd", "../secret.csv"])
def test_a_symlink_out_of_the_config_folder_is_refused(tmp_path: Path, target: str) -> None:
    (tmp_path / "secret.csv").write_text("1.0\n2.0\n")
    folder = tmp_path / "cfg"
    cfg = write_config(folder, with_csv("link.csv"))
    (folder / "link.csv").symlink_to(target if target.startswith("/") else tmp_path / "secret.csv")
    with pytest.raises(ConfigError, match="must be a file inside the config file's folder"):
        load_config(cfg)


def test_a_csv_given_explicitly_may_lie_anywhere(tmp_path: Path) -> None:
    elsewhere = tmp_path / "data" / "ref.csv"
    elsewhere.parent.mkdir()
    elsewhere.write_text("\n".join(repr(float(v)) for v in SINE) + "\n")
    cfg = write_config(tmp_path / "cfg", with_csv("placeholder.csv"))
    np.testing.assert_array_equal(load_config(cfg, csv=elsewhere).reference.values, SINE)  # type: ignore[union-attr]
    no_reference = write_config(tmp_path / "cfg", MASS_TOML.split("[reference]")[0], "bare.toml")
    assert load_config(no_reference, csv=elsewhere).reference.values.size == SINE.size  # type: ignore[union-attr]


def test_tune_passes_its_csv_option_to_the_config_reader(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    seen: dict[str, object] = {}

    def fake(path: str, out: str, quick: bool = False, **kwargs: object) -> None:
        seen.update(kwargs)
        raise config.ConfigError("stop here")

    monkeypatch.setattr(tune, "tune_config", fake)
    assert main(["tune", "x.toml", "--csv", "/data/ref.csv", "--force"]) == 2
    assert seen == {"csv": "/data/ref.csv", "force": True}


def test_a_bad_csv_line_shows_at_most_16_characters_of_the_offending_field(tmp_path: Path) -> None:
    rows = ["1.0", "2.0", "1e-3,PRIVATEPRIVATEPRIVATE-tail-of-the-line"]
    (tmp_path / "ref.csv").write_text("\n".join(rows) + "\n")
    with pytest.raises(ConfigError) as info:
        load_config(write_config(tmp_path, with_csv("ref.csv")))
    message = str(info.value)
    assert "line 3 of ref.csv" in message
    assert "field 2 is 'PRIVATEPRIVATEPR...'" in message
    assert "tail-of-the-line" not in message
    assert "1e-3" not in message


def test_a_utf8_byte_order_mark_keeps_the_first_csv_sample(tmp_path: Path) -> None:
    (tmp_path / "ref.csv").write_text("\ufeff" + "\n".join(repr(float(v)) for v in SINE) + "\n", encoding="utf-8")
    cfg = load_config(write_config(tmp_path, with_csv("ref.csv")))
    np.testing.assert_array_equal(cfg.reference.values, SINE)  # type: ignore[union-attr]


def test_a_utf8_byte_order_mark_in_the_config_is_skipped(tmp_path: Path) -> None:
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + MASS_TOML.encode())
    assert load_config(path).name == "mass"


# --- devices, pipes, sizes ------------------------------------------------------------------------------------
@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom"])
def test_a_device_as_config_or_csv_is_refused_without_reading(tmp_path: Path, device: str) -> None:
    with pytest.raises(ConfigError, match=r"the config file is a device, not a regular file: refused"):
        load_config(device)
    cfg = write_config(tmp_path, with_csv("ref.csv"))
    with pytest.raises(ConfigError, match=rf"\[reference\] csv = .*{device} is a device, not a regular file"):
        load_config(cfg, csv=device)


def test_a_fifo_as_config_or_csv_is_refused_at_once(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "cfg.toml")
    os.mkfifo(tmp_path / "ref.csv")
    write_config(tmp_path, with_csv("ref.csv"), "csv.toml")
    code = (
        "import sys\nfrom resetband.config import ConfigError, load_config\n"
        "for path in sys.argv[1:]:\n"
        "    try:\n        load_config(path)\n    except ConfigError as exc:\n        print(exc)\n"
    )
    args = [sys.executable, "-c", code, str(tmp_path / "cfg.toml"), str(tmp_path / "csv.toml")]
    out = subprocess.run(args, capture_output=True, text=True, timeout=60).stdout.splitlines()  # a hang times out
    assert out[0].endswith("cfg.toml: the config file is a pipe (FIFO), not a regular file: refused")
    assert out[1].endswith("ref.csv is a pipe (FIFO), not a regular file: refused")


def test_a_file_over_the_size_limit_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(config, "CONFIG_MAX_BYTES", 1000)
    path = write_config(tmp_path, MASS_TOML)
    assert path.stat().st_size > 1000
    with pytest.raises(ConfigError, match=rf"is {path.stat().st_size} bytes, more than the limit of 1000 bytes"):
        load_config(path)


def test_read_regular_refuses_a_folder(tmp_path: Path) -> None:
    with pytest.raises(_files.RefusedFileError, match="is a folder"):
        _files.read_regular(tmp_path, 100)


# --- hostile TOML -----------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("x = " + "[" * 500 + "1" + "]" * 500 + "\n" + MASS_TOML, "nested too deeply"),
        ("x = " + "{a = " * 500 + "1" + "}" * 500 + "\n" + MASS_TOML, "nested too deeply"),
        (MASS_TOML.replace("gamma = 0.5", "gamma = " + "9" * 400), r"\[controller\] gamma = 9999.*: must be a finite"),
        (
            MASS_TOML.replace('mode = "round"', 'mode = "round"\nsaturation = [-1.0, ' + "9" * 400 + "]"),
            r"\[encoder\] saturation = .*: must be \[lo, hi\] with finite lo < hi",
        ),
        (
            MASS_TOML.replace("den = [1.0, 0.0, 0.0]", "den = [1.0, 0.0, " + "9" * 400 + "]"),
            r"\[plant\] den = .*: all entries must be finite numbers",
        ),
        (MASS_TOML.replace("fs = 10e3", "fs = " + "9" * 5000), "TOML syntax error: Exceeds the limit"),
        (MASS_TOML.replace("den = [1.0, 0.0, 0.0]", "den = [" + "1.0, " * 3000 + "1.0]"), r"plant has order 3000"),
    ],
    ids=[
        "arrays 500 deep",
        "tables 500 deep",
        "400-digit float key",
        "400-digit saturation",
        "400-digit array entry",
        "5000-digit integer",
        "plant order 3000",
    ],
)
def test_hostile_toml_is_one_config_error(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_config(write_config(tmp_path, text))


def test_a_2000_block_chain_is_refused_before_it_is_built(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def never(*blocks: object) -> None:
        raise AssertionError("the chain was built")

    monkeypatch.setattr(config_sections, "series", never)
    blocks = ", ".join(['{type = "fore", wr = 160.0}'] * 2000)
    text = MASS_TOML.split("[controller]")[0] + f'[controller]\ntype = "chain"\nblocks = [{blocks}]\n'
    text += "[sampling]" + MASS_TOML.split("[sampling]")[1]
    with pytest.raises(ConfigError, match=r"\[controller\] blocks: 2000 blocks; a chain takes at most 64"):
        load_config(write_config(tmp_path, text))
    few = ", ".join(['{type = "fore", wr = 160.0}'] * 17)
    with pytest.raises(ConfigError, match=r"order reaches 17 at controller.blocks\[16\].* at most 16"):
        load_config(write_config(tmp_path, text.replace(blocks, few)))


def test_a_nul_byte_in_a_path_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="must not contain a NUL byte"):
        load_config(str(tmp_path / "a\0b.toml"))
    with pytest.raises(ConfigError, match=r"\[reference\] csv = \"a\\u0000b.csv\": the path must not contain a NUL"):
        load_config(write_config(tmp_path, with_csv("a\\u0000b.csv")))


# --- the output folder -----------------------------------------------------------------------------------------
@pytest.fixture
def no_computation(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fails a test whose command starts computing (the output folder must be refused first)."""

    def computing(*args: object, **kwargs: object) -> None:
        raise AssertionError("the command computed before refusing its output folder")

    monkeypatch.setattr(study, "loop_section", computing)
    monkeypatch.setattr(tune.describing, "crossover", computing)


def test_a_non_empty_foreign_folder_is_refused_and_left_alone(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_computation: None
) -> None:
    (tmp_path / "report.md").write_text("my notes")
    for command in (["study"], ["tune", str(EXAMPLES / "mass.toml")]):
        assert main([*command, "--out", str(tmp_path)]) == 2
        err = one_line_error(capsys, command[0])
        assert "is not empty and holds no results.json of resetband" in err
        assert "--force" in err
    assert [p.name for p in tmp_path.iterdir()] == ["report.md"]
    assert (tmp_path / "report.md").read_text() == "my notes"


@pytest.mark.parametrize(
    ("marker", "accepted"),
    [
        ({"wall_time_s": 1.0, "loop": {}}, True),
        ({"loop": {}}, False),
        ([1, 2], False),
        ("not json", False),
    ],
)
def test_a_folder_resetband_wrote_may_be_refreshed(tmp_path: Path, marker: object, accepted: bool) -> None:
    text = marker if isinstance(marker, str) else json.dumps(marker)
    (tmp_path / "results.json").write_text(text)
    (tmp_path / "s_sigma.png").write_bytes(b"old")
    if accepted:
        assert _files.prepare_out(tmp_path) == tmp_path.resolve()
    else:
        with pytest.raises(Exception, match=r"holds no results\.json of resetband"):
            _files.prepare_out(tmp_path)
        assert _files.prepare_out(tmp_path, force=True) == tmp_path.resolve()


def test_a_symlinked_results_json_does_not_mark_a_resetband_folder(tmp_path: Path) -> None:
    (tmp_path / "real.json").write_text(json.dumps({"wall_time_s": 1.0}))
    (tmp_path / "results.json").symlink_to(tmp_path / "real.json")
    with pytest.raises(Exception, match=r"holds no results\.json of resetband"):
        _files.prepare_out(tmp_path)


@pytest.mark.parametrize(
    ("out", "message"),
    [
        ("file", "is a file, not a folder"),
        ("file/sub", "cannot create the folder"),
        ("/proc/resetband-out", "cannot create the folder /proc/resetband-out"),
        ("/proc", "is not empty"),
    ],
)
def test_an_unusable_out_is_one_line_and_exit_2_before_any_computation(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_computation: None, out: str, message: str
) -> None:
    (tmp_path / "file").write_text("x")
    target = out if out.startswith("/") else str(tmp_path / out)
    for command in (["study"], ["tune", str(EXAMPLES / "mass.toml")]):
        assert main([*command, "--out", target]) == 2
        assert message in one_line_error(capsys, command[0])
    assert (tmp_path / "file").read_text() == "x"


def test_a_read_only_out_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str], no_computation: None) -> None:
    """Root writes into any folder whatever its mode, so under root the folder is made immutable (chattr +i)."""
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    immutable = False
    try:
        if os.geteuid() == 0:
            immutable = subprocess.run(["chattr", "+i", str(folder)], capture_output=True).returncode == 0
            if not immutable:
                pytest.skip("running as root without chattr +i: no folder is read-only here")
        for out, message in ((folder, "cannot write into the folder"), (folder / "sub", "cannot create the folder")):
            assert main(["study", "--out", str(out)]) == 2
            assert message in one_line_error(capsys, "study")
        assert list(folder.iterdir()) == []
    finally:
        if immutable:
            subprocess.run(["chattr", "-i", str(folder)], check=True)
        folder.chmod(0o755)


def test_write_atomic_replaces_a_symlink_instead_of_writing_through_it(tmp_path: Path) -> None:
    target = tmp_path / "target.txt"
    target.write_text("precious")
    (tmp_path / "report.md").symlink_to(target)
    _files.write_atomic(tmp_path, "report.md", lambda f: f.write(b"new report"))
    assert target.read_text() == "precious"
    assert not (tmp_path / "report.md").is_symlink()
    assert (tmp_path / "report.md").read_text() == "new report"
    assert stat.S_IMODE((tmp_path / "report.md").stat().st_mode) == 0o666 & ~_umask()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.md", "target.txt"]  # no temporary file left


def test_write_atomic_leaves_the_old_file_when_writing_fails(tmp_path: Path) -> None:
    (tmp_path / "results.json").write_text("old")

    def fail(f: object) -> None:
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError, match="No space left"):
        _files.write_atomic(tmp_path, "results.json", fail)
    assert (tmp_path / "results.json").read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["results.json"]


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def test_tune_refreshes_its_folder_never_writes_through_symlinks_escapes_the_name_and_prints_the_real_path(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    hostile = 'name = "stage\\n# Injected heading <script>alert(1)</script> ![x](http://example.invalid/t.png)"'
    text = MASS_TOML.replace('name = "mass"', hostile)
    cfg = write_config(tmp_path / "cfg", text)
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.json").write_text(json.dumps({"wall_time_s": 1.0}))  # written by resetband before
    target = tmp_path / "precious.md"
    target.write_text("precious")
    (out / "report.md").symlink_to(target)
    monkeypatch.chdir(out)
    assert main(["tune", str(cfg), "--quick", "--out", ""]) == 0
    stdout = capsys.readouterr().out
    assert f"to {out.resolve()}/" in stdout
    assert f"see {out.resolve() / 'report.md'}" in stdout
    assert target.read_text() == "precious"
    assert not (out / "report.md").is_symlink()
    report = (out / "report.md").read_text()
    lines = report.splitlines()
    assert lines[0].startswith("# resetband tune: stage # Injected heading &lt;script&gt;")
    assert "<script>" not in report
    assert "![x](" not in report
    assert "!\\[x\\](" in report
    assert not any(line.startswith("# Injected") for line in lines)
    assert json.loads((out / "results.json").read_text())["wall_time_s"] > 0
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary files left


# --- everything else is one line, exit 2 ------------------------------------------------------------------------
@pytest.mark.parametrize(
    "error",
    [
        PermissionError(13, "Permission denied", "/x/report.md"),
        RecursionError("maximum recursion depth exceeded"),
        OverflowError("int too large to convert to float"),
        MemoryError("trajectory: 240000000 bytes"),
    ],
    ids=type,
)
def test_the_cli_turns_os_recursion_overflow_and_memory_errors_into_one_line(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, error: BaseException
) -> None:
    def fail(args: object) -> int:
        raise error

    monkeypatch.setattr(tune, "run", fail)
    assert main(["tune", "x.toml"]) == 2
    err = one_line_error(capsys, "tune")
    assert "Traceback" not in err
    for flags in (["--debug", "tune", "x.toml"], ["tune", "x.toml", "--debug"]):
        with pytest.raises(type(error)):
            main(flags)
