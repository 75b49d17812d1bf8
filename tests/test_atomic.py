"""Outputs whole or absent: atomic writes, stale temporaries, output checks, locks, signals."""

import os
import signal
import subprocess
import sys

import pytest

from mjcplan.atomic import (
    OutputLock, atomic_write, check_output, exit_code, refuse_inputs,
    remove_stale_temps, same_file, signals_as_interrupt, temp_path,
)
from mjcplan.errors import Interrupted, OutputBusy, ParameterError


def test_a_write_that_succeeds_replaces_the_target_and_leaves_nothing_else(tmp_path):
    target = tmp_path / "plan.npz"
    target.write_text("old")
    with atomic_write(target) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".npz" and tmp.name.startswith(".plan.npz.")
        tmp.write_text("new")
        assert target.read_text() == "old"  # untouched until the block ends
    assert target.read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.npz"]


def test_a_write_that_fails_keeps_the_old_target_and_removes_its_temporary(tmp_path):
    target = tmp_path / "log.mcap"
    target.write_text("old")
    with pytest.raises(KeyboardInterrupt):
        with atomic_write(target) as tmp:
            tmp.write_text("half")
            raise KeyboardInterrupt
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["log.mcap"]


def test_temporaries_are_unique_and_stale_ones_of_dead_processes_go(tmp_path):
    target = tmp_path / "x.png"
    assert temp_path(target) != temp_path(target)
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = tmp_path / f".x.png.{int(dead.stdout)}-abcdef.partial.png"
    mine = temp_path(target)
    stale.write_text("")
    mine.write_text("")
    assert remove_stale_temps(target) == [stale]
    assert not stale.exists() and mine.exists()  # this process's own temporary stays


def test_check_output_refuses_a_directory_or_a_path_below_a_file(tmp_path):
    with pytest.raises(ParameterError, match="is a directory"):
        check_output(tmp_path)
    (tmp_path / "file").write_text("")
    with pytest.raises(ParameterError, match="is a file, not a folder"):
        check_output(tmp_path / "file" / "out.npz")
    assert check_output(tmp_path / "new" / "out.npz") == tmp_path / "new" / "out.npz"
    assert not (tmp_path / "new").exists()  # creates nothing


def test_a_second_lock_on_the_same_output_is_refused_naming_the_holder(tmp_path):
    target = tmp_path / "run.mcap"
    with OutputLock([target], holder="mjcplan run A"):
        code = ("import sys; from mjcplan.atomic import OutputLock\n"
                f"try:\n    OutputLock([{str(target)!r}]).acquire()\nexcept Exception as e:\n    print(type(e).__name__, e)")
        other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={**os.environ, "PYTHONPATH": os.getcwd()})
        assert other.stdout.startswith(OutputBusy.__name__) and "mjcplan run A" in other.stdout
        assert OutputLock.lock_path(target).exists()
    assert not OutputLock.lock_path(target).exists()  # removed on release
    with OutputLock([target]):  # and free again
        pass


def test_sigterm_raises_interrupted_once_and_the_handler_comes_back():
    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(Interrupted) as err:
        with signals_as_interrupt():
            os.kill(os.getpid(), signal.SIGTERM)
            for _ in range(1000):  # the handler runs between bytecodes
                pass
    assert err.value.signum == signal.SIGTERM and exit_code(err.value) == 128 + signal.SIGTERM
    assert signal.getsignal(signal.SIGTERM) is before
    assert exit_code(KeyboardInterrupt()) == 130


def test_an_output_that_is_an_input_by_name_link_or_hard_link_is_refused(tmp_path):
    source = tmp_path / "scene.xml"
    source.write_text("mine")
    (tmp_path / "sym.npz").symlink_to(source)
    os.link(source, tmp_path / "hard.npz")
    (tmp_path / "sub").mkdir()
    for output, how in ((source, "is"), (tmp_path / "sub" / ".." / "scene.xml", "is a link to"),
                        (tmp_path / "sym.npz", "is a link to"), (tmp_path / "hard.npz", "is a hard link to")):
        assert same_file(output, source)
        with pytest.raises(ParameterError, match=f"--out '.*' {how} the input '.*scene.xml': writing it would replace"):
            refuse_inputs([(output, "--out")], [source])
    refuse_inputs([(tmp_path / "new.npz", "--out"), (None, "--log")], [source])  # not yet there: fine
    assert not same_file(tmp_path / "new.npz", tmp_path / "other.npz")
    with pytest.raises(ParameterError, match="--plot and --csv name the same file"):
        refuse_inputs([(tmp_path / "x", "--plot"), (tmp_path / "x", "--csv")], [])
    assert source.read_text() == "mine"


def test_check_output_refuses_names_the_file_system_would_refuse_after_the_work(tmp_path):
    name_max = os.pathconf(tmp_path, "PC_NAME_MAX")
    extra = len(f".x.npz.{'0' * 7}-000000.partial.npz") - len("x.npz")  # the temporary name's, at its longest
    check_output(tmp_path / ("p" * (name_max - extra - 4) + ".npz"))
    with pytest.raises(ParameterError, match=f"temporary name {extra} bytes longer.*at most {name_max - extra} bytes"):
        check_output(tmp_path / ("p" * (name_max - extra - 3) + ".npz"))
    with pytest.raises(ParameterError, match="the folder name 'dddd"):
        check_output(tmp_path / ("d" * (name_max + 1)) / "p.npz")
    with pytest.raises(ParameterError, match="temporary name"):
        check_output(tmp_path / ("p" * (name_max + 1)))
    assert list(tmp_path.iterdir()) == []


def test_save_figure_writes_a_whole_png_and_closes_the_figure(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mjcplan.atomic import save_figure

    fig = plt.figure()
    out = save_figure(fig, tmp_path / "f.png", dpi=50)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and not plt.fignum_exists(fig.number)
    assert [p.name for p in tmp_path.iterdir()] == ["f.png"]


def test_a_jsonl_tail_is_repaired_before_appending(tmp_path):
    from mjcplan.atomic import repair_jsonl_tail

    whole = lambda line: line.startswith(b"{") and line.endswith(b"}")  # noqa: E731
    path = tmp_path / "rows.jsonl"
    path.write_bytes(b'{"a": 1}\n{"a": 2')  # torn
    repair_jsonl_tail(path, whole)
    assert path.read_bytes() == b'{"a": 1}\n'
    path.write_bytes(b'{"a": 1}\n{"a": 2}')  # whole, newline missing
    repair_jsonl_tail(path, whole)
    assert path.read_bytes() == b'{"a": 1}\n{"a": 2}\n'
    repair_jsonl_tail(tmp_path / "absent.jsonl", whole)
    assert not (tmp_path / "absent.jsonl").exists()
