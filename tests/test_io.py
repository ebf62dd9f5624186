"""Outputs: marked folders, no-clobber atomic files, locks, OS errors (scara_pin.core.io).

Driven through the real CLI where a user meets them. A full disk and a read-only
folder are real tmpfs mounts where the machine allows it (root), else injected.
"""

import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from scara_pin.cli import main
from scara_pin.core.io import (
    MARKER,
    FolderLock,
    OutputError,
    mark_folder,
    write_file,
    write_files,
    write_folder,
)
from scara_pin.report.build import write_report
from scara_pin.sim.figures import pyplot, save_png


def _files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def _user_folder(path: Path) -> Path:
    path.mkdir()
    (path / "thesis.tex").write_text("years of work")
    (path / "sub").mkdir()
    (path / "sub" / "data.csv").write_text("1,2")
    return path


# ------------------------------------------------------------------ --force on folders
def test_force_refuses_a_folder_of_user_files(tmp_path, capsys):
    user = _user_folder(tmp_path / "mine")
    assert main(["report", "--quick", "--out", str(user), "--force"]) == 2
    err = capsys.readouterr().err
    assert "not written by scara-pin" in err and err.count("\n") == 1
    assert (user / "thesis.tex").read_text() == "years of work"
    assert (user / "sub" / "data.csv").is_file()


def test_force_refuses_the_current_folder(tmp_path, monkeypatch, capsys):
    user = _user_folder(tmp_path / "cwd")
    monkeypatch.chdir(user)
    assert main(["report", "--quick", "--out", ".", "--force"]) == 2
    assert "is the current folder" in capsys.readouterr().err
    assert _files(user) == ["sub", "thesis.tex"]


def _cli(args, cwd, env=None):
    """The real command line, in a fresh process."""
    return subprocess.run([sys.executable, "-m", "scara_pin.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300,
                          env={**os.environ, **(env or {})})


def test_cli_never_replaces_the_current_folder_even_its_own_report(tmp_path):
    rep = tmp_path / "rep"
    write_report(rep, sections=["models"], quick=True)
    (rep / "my_notes.txt").write_text("notes")
    done = _cli(["report", "--quick", "--out", ".", "--force"], rep)
    assert done.returncode == 2, done.stderr
    assert "is the current folder" in done.stderr and done.stderr.count("\n") == 1
    assert (rep / "my_notes.txt").read_text() == "notes"
    empty = tmp_path / "empty"
    empty.mkdir()
    done = _cli(["report", "--quick", "--out", "."], empty)
    assert done.returncode == 2 and "is the current folder" in done.stderr
    assert _files(empty) == [] and sorted(p.name for p in tmp_path.iterdir()) == ["empty", "rep"]
    done = _cli(["report", "--quick", "--out", "..", "--force"], rep)
    assert done.returncode == 2 and "a folder above the current folder" in done.stderr


def test_cli_refuses_home_with_a_copied_marker(tmp_path):
    rep = tmp_path / "rep"
    write_report(rep, sections=["models"], quick=True)
    home = _user_folder(tmp_path / "h")
    (home / MARKER).write_bytes((rep / MARKER).read_bytes())  # a copied marker
    work = tmp_path / "work"
    work.mkdir()
    done = _cli(["report", "--quick", "--out", str(home), "--force"],
                work, env={"HOME": str(home)})
    assert done.returncode == 2 and "is the home folder" in done.stderr, done.stderr
    assert (home / "thesis.tex").read_text() == "years of work"


def test_force_refuses_a_marked_folder_holding_user_files(tmp_path):
    """A marker proves nothing alone: only the files of its manifest, unchanged, may be
    replaced; anything else is named."""
    out = tmp_path / "rep"
    write_report(out, sections=["models"], quick=True)
    copy = _user_folder(tmp_path / "mine")
    (copy / MARKER).write_bytes((out / MARKER).read_bytes())
    with pytest.raises(OutputError, match="did not write there: sub/ and 1 more"):
        write_report(copy, sections=["models"], quick=True, force=True)
    assert (copy / "thesis.tex").read_text() == "years of work"
    (out / "my_notes.txt").write_text("notes")
    with pytest.raises(OutputError, match="did not write there: my_notes.txt;"):
        write_report(out, sections=["models"], quick=True, force=True)
    (out / "my_notes.txt").unlink()
    (out / "report.md").write_text("edited by hand")
    with pytest.raises(OutputError, match=r"report.md \(changed\)"):
        write_report(out, sections=["models"], quick=True, force=True)
    assert (out / "report.md").read_text() == "edited by hand"
    old = json.loads((out / MARKER).read_text())
    del old["files"]
    (out / MARKER).write_text(json.dumps(old))
    with pytest.raises(OutputError, match="no manifest"):
        write_report(out, sections=["models"], quick=True, force=True)


def test_a_resumed_sweep_refuses_a_marked_folder_of_user_files(tmp_path):
    from scara_pin.sweeps.sweep import parse_scenario, run_sweep

    folder = _user_folder(tmp_path / "sw")
    mark_folder(folder, "sweep", files={"runs.jsonl": None})
    scenario = parse_scenario({"name": "t", "base": {"robot": "rprr", "trajectory": "linear-1",
                                                      "controller": "pd", "t_end": 0.01}})
    with pytest.raises(OutputError, match="did not write there: sub/"):
        run_sweep(scenario, folder, workers=1)
    assert _files(folder) == [MARKER, "sub", "thesis.tex"]


def test_force_refuses_a_folder_of_another_kind(tmp_path, capsys):
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    mark_folder(sweep, "sweep", files={"runs.jsonl": None})
    (sweep / "runs.jsonl").write_text("")
    assert main(["report", "--quick", "--out", str(sweep), "--force"]) == 2
    assert "a scara-pin sweep folder, not a report folder" in capsys.readouterr().err
    assert (sweep / "runs.jsonl").exists()


def test_force_never_follows_a_symlink(tmp_path, capsys):
    target = _user_folder(tmp_path / "elsewhere")
    mark_folder(target, "report", files={})  # even a marked folder behind a link is refused
    link = tmp_path / "rep"
    link.symlink_to(target)
    assert main(["report", "--quick", "--out", str(link), "--force"]) == 2
    assert "symbolic link" in capsys.readouterr().err
    assert (target / "thesis.tex").read_text() == "years of work"
    assert link.is_symlink()


def test_force_replaces_its_own_report_folder(tmp_path):
    out = tmp_path / "rep"
    write_report(out, sections=["models"], quick=True)
    assert json.loads((out / MARKER).read_text())["kind"] == "report"
    (out / "report.md").write_text("old")
    with pytest.raises(OutputError, match="--force"):
        write_report(out, sections=["models"], quick=True)
    with pytest.raises(OutputError, match=r"report.md \(changed\)"):
        write_report(out, sections=["models"], quick=True, force=True)
    (out / "report.md").unlink()  # what is listed may be missing
    write_report(out, sections=["models"], quick=True, force=True)
    assert "1. Models" in (out / "report.md").read_text()
    write_report(out, sections=["models"], quick=True, force=True)  # its own, unchanged
    assert _files(tmp_path) == ["rep"]  # no temporary or old folder left


def test_a_killed_runs_temporary_folder_is_swept_up(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".rep.part-{dead.pid}-abc123"
    stale.mkdir()
    mark_folder(stale, "report", files={})
    (stale / "report.md").write_text("half")
    unmarked = tmp_path / f".rep.part-{dead.pid}-user"  # not ours: kept
    unmarked.mkdir()
    write_folder(tmp_path / "rep", lambda tmp: (tmp / "x.txt").write_text("x"), kind="report")
    assert _files(tmp_path) == [unmarked.name, "rep"]


def test_failure_inside_a_folder_build_leaves_nothing(tmp_path):
    def build(tmp):
        (tmp / "a.txt").write_text("a")
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OutputError, match="No space left on device"):
        write_folder(tmp_path / "rep", lambda t: _in_os_errors(build, t), kind="report")
    assert _files(tmp_path) == []


def _in_os_errors(build, tmp):
    from scara_pin.core.io import os_errors

    with os_errors(tmp):
        build(tmp)


# ------------------------------------------------------------------ files
def test_write_files_is_all_or_none(tmp_path, monkeypatch):
    import scara_pin.core.io as sio

    real = sio._commit
    calls = []

    def failing_second(tmp, path, **kw):
        calls.append(path)
        if len(calls) == 2:
            raise OutputError(f"cannot write {path}: injected")
        return real(tmp, path, **kw)

    monkeypatch.setattr(sio, "_commit", failing_second)
    a, b = tmp_path / "run.npz", tmp_path / "run.csv"
    with pytest.raises(OutputError, match="injected"):
        write_files([(a, lambda fh: fh.write(b"A")), (b, lambda fh: fh.write(b"B"))])
    assert _files(tmp_path) == []


def test_no_clobber_between_racing_writers(tmp_path):
    target = tmp_path / "run.txt"
    code = ("import sys; from scara_pin.core.io import write_file, OutputError\n"
            "try:\n"
            "    write_file(sys.argv[1], lambda fh: fh.write(sys.argv[2].encode() * 200000))\n"
            "except OutputError as e:\n"
            "    print(e, file=sys.stderr); sys.exit(2)\n")
    procs = [subprocess.Popen([sys.executable, "-c", code, str(target), str(i)],
                              stderr=subprocess.PIPE, text=True) for i in range(4)]
    codes = [p.wait(timeout=60) for p in procs]
    errs = [p.stderr.read() for p in procs]
    assert sorted(codes) == [0, 2, 2, 2], errs
    winner = codes.index(0)
    assert target.read_text() == str(winner) * 200000  # one writer's content, whole
    assert _files(tmp_path) == ["run.txt"]
    assert all("exists" in e for c, e in zip(codes, errs, strict=True) if c)


def test_simulate_save_and_csv_on_one_path_are_refused(tmp_path, capsys):
    path = str(tmp_path / "run.npz")
    code = main(["simulate", "--robot", "rprr", "--trajectory", "linear-1", "--controller",
                 "pd", "--t-end", "0.01", "--quiet", "--save", path, "--csv", path])
    assert code == 2
    assert "same file" in capsys.readouterr().err
    assert _files(tmp_path) == []


def test_simulate_csv_failure_leaves_no_npz(tmp_path, monkeypatch, capsys):
    from scara_pin.sim.result import SimulationResult

    def broken_csv(self):
        def write(fh):
            raise OSError(errno.ENOSPC, "No space left on device")
        return write

    monkeypatch.setattr(SimulationResult, "csv_writer", broken_csv)
    code = main(["simulate", "--robot", "rprr", "--trajectory", "linear-1", "--controller",
                 "pd", "--t-end", "0.01", "--quiet", "--save", str(tmp_path / "run.npz"),
                 "--csv", str(tmp_path / "run.csv")])
    assert code == 2
    err = capsys.readouterr().err
    assert "run.csv" in err and "No space left on device" in err and err.count("\n") == 1
    assert _files(tmp_path) == []


@pytest.mark.parametrize("where", ["missing", "is-a-dir", "proc"])
def test_bad_output_paths_are_one_line_errors(tmp_path, capsys, where):
    path = {"missing": tmp_path / "no" / "such" / "run.npz",
            "is-a-dir": tmp_path / "adir.npz",
            "proc": Path("/proc/self/run.npz")}[where]
    if where == "is-a-dir":
        path.mkdir()
    code = main(["simulate", "--robot", "rprr", "--trajectory", "linear-1", "--controller",
                 "pd", "--t-end", "0.01", "--quiet", "--save", str(path)])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("scara-pin simulate: error:") and err.count("\n") == 1
    assert str(path.parent if where != "is-a-dir" else path) in err


def _mount_tmpfs(path: Path, options: str) -> bool:
    path.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)],
                          capture_output=True)
    return proc.returncode == 0


@pytest.fixture
def small_disk(tmp_path, monkeypatch):
    """A 64 KiB tmpfs where the machine allows mounts, else a disk that fails writes."""
    disk = tmp_path / "disk"
    if _mount_tmpfs(disk, "size=64k"):
        yield disk
        subprocess.run(["umount", str(disk)], check=False)
        return
    import scara_pin.core.io as sio

    real = sio._stage

    def full(path, write):
        if Path(path).parent == disk:
            raise OutputError(f"cannot write {path}: No space left on device")
        return real(path, write)

    monkeypatch.setattr(sio, "_stage", full)
    yield disk


def test_full_disk(small_disk, capsys):
    code = main(["simulate", "--robot", "rprr", "--trajectory", "linear-1", "--controller",
                 "pd", "--t-end", "0.5", "--quiet", "--save", str(small_disk / "run.npz"),
                 "--csv", str(small_disk / "run.csv")])
    assert code == 2
    err = capsys.readouterr().err
    assert "No space left on device" in err and err.count("\n") == 1
    assert _files(small_disk) == []


def test_read_only_folder(tmp_path, capsys):
    ro = tmp_path / "ro"
    if not _mount_tmpfs(ro, "ro,size=64k"):
        pytest.skip("cannot mount a read-only tmpfs here (needs root)")
    try:
        code = main(["report", "--quick", "--out", str(ro / "rep")])
        assert code == 2
        assert "not writable" in capsys.readouterr().err
    finally:
        subprocess.run(["umount", str(ro)], check=False)


def test_closed_pipe_exits_quietly():
    proc = subprocess.run(
        f"{sys.executable} -m scara_pin.cli dynamics --robot rprr --q 0 0 0 0 --json "
        "| head -c1", shell=True, capture_output=True, text=True, timeout=60)
    assert proc.stdout == "{"
    assert proc.stderr == ""


# ------------------------------------------------------------------ locks
def test_folder_lock_names_the_holder(tmp_path):
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from scara_pin.core.io import FolderLock\n"
         "lock = FolderLock(sys.argv[1]).acquire(); print('locked', flush=True); "
         "time.sleep(60)", str(tmp_path)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(OutputError, match=f"PID {holder.pid}"):
            FolderLock(tmp_path).acquire()
    finally:
        holder.kill()
        holder.wait()
    with FolderLock(tmp_path):  # a killed holder leaves no stale lock
        pass


def test_existing_file_needs_overwrite(tmp_path):
    path = tmp_path / "a.txt"
    write_file(path, lambda fh: fh.write(b"1"))
    with pytest.raises(OutputError, match="exists"):
        write_file(path, lambda fh: fh.write(b"2"))
    write_file(path, lambda fh: fh.write(b"2"), overwrite=True)
    assert path.read_text() == "2"
    assert oct(path.stat().st_mode & 0o777) == oct(0o666 & ~_umask())


def _umask():
    m = os.umask(0)
    os.umask(m)
    return m


def test_a_truncated_or_foreign_npz_is_a_clear_error(tmp_path):
    from scara_pin.sim.result import SimulationResult
    from scara_pin.sim.simulate import simulate

    path = simulate("rprr", "linear-1", "pd", t_end=0.05).save(tmp_path / "run.npz")
    data = path.read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(OutputError.__mro__[1], match="damaged or of another kind"):
        SimulationResult.load(tmp_path / "cut.npz")
    import numpy as np

    np.savez(tmp_path / "other.npz", t=np.zeros(3))
    with pytest.raises(OutputError.__mro__[1], match="not a scara-pin simulation file"):
        SimulationResult.load(tmp_path / "other.npz")


def test_physically_invalid_urdfs_are_refused(tmp_path):
    from scara_pin.core.errors import ScaraPinError
    from scara_pin.model.robot import load_robot

    def urdf(mass, ixx, iyy, izz):
        return f"""<robot name="bad"><link name="base"/>
<link name="arm"><inertial><mass value="{mass}"/><origin xyz="0 0 0"/>
<inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint></robot>"""

    for (m, a, b, c), message in (((-1, 1, 1, 1), "mass -1"), ((0, 1, 1, 1), "mass 0"),
                                  ((1, 1, 1, -1), "not positive definite"),
                                  ((1, 0.1, 0.1, 1), "triangle inequality")):
        path = tmp_path / "bad.urdf"
        path.write_text(urdf(m, a, b, c))
        with pytest.raises(ScaraPinError, match=message):
            load_robot(path)
    with pytest.raises(TypeError, match="name must be a robot name or a URDF path"):
        load_robot(123)


def test_a_figure_under_a_file_is_one_output_error(tmp_path):
    (tmp_path / "f").write_text("keep")
    with pytest.raises(OutputError, match="cannot write .*f/sub: Not a directory"):
        save_png(pyplot().figure(), tmp_path / "f" / "sub" / "x.png")
    assert (tmp_path / "f").read_text() == "keep"


def test_a_file_is_synced_to_disk_before_it_is_renamed_into_place(tmp_path, monkeypatch):
    """The order a crash needs: the staged file's data reach the disk (fsync) before the
    rename that makes it visible, so the target is never an empty or partial file."""
    from scara_pin.core.io import text_writer
    events = []
    real_fsync, real_replace, real_link = os.fsync, os.replace, os.link
    monkeypatch.setattr(os, "fsync", lambda fd: (events.append("fsync"), real_fsync(fd))[1])
    monkeypatch.setattr(os, "replace", lambda a, b: (events.append("move"), real_replace(a, b))[1])
    monkeypatch.setattr(os, "link", lambda a, b: (events.append("move"), real_link(a, b))[1])
    write_file(tmp_path / "a.txt", text_writer("hello"))
    assert (tmp_path / "a.txt").read_text() == "hello"
    assert "fsync" in events and events.index("fsync") < events.index("move")


def test_a_folder_target_that_appears_while_building_is_not_clobbered(tmp_path):
    """write_folder checks the target again before the move: a file put there while the
    report was building makes it stop with a clear error, and the file stays."""
    out = tmp_path / "rep"

    def build(tmp):
        (tmp / "x.txt").write_text("x")
        out.write_text("someone else's file")

    with pytest.raises(Exception, match="rep"):
        write_folder(out, build, kind="report")
    assert out.read_text() == "someone else's file"
