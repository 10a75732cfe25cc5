"""A user's own robot and case files (issue 18 items 2, 3, 8, 14, 17; issue 19 item 10): no FIFO
or device is opened, a path in a message is never cut, a case file and a robot file are told
apart, the home pose is where the robot can be, cable names are unique, booleans are not numbers."""

from __future__ import annotations

import copy
import os
import socket
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
import yaml

import cdpr
from cdpr import _files
from cdpr.cases import CaseFileError, case_path, load_case
from cdpr.robot import CableRobot, RobotValidationError
from cdpr.robot_file import RobotFileError, robot_to_dict

SUSPENDED = {  # the user robot: a 3T point mass hung from four cables
    "name": "suspended3t", "motion": "3T", "gravity": [0.0, 0.0, -9.81], "platform": {"mass": 1.0},
    "tension_limits": [1.0, 200.0],
    "cables": [{"anchor": a, "stiffness": 1000.0} for a in ([0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 1.0],
                                                            [0.0, 1.0, 1.0])],
    "home_pose": [0.5, 0.5, 0.5],
}
CIRCLE = {
    "name": "circle", "robot": "suspended3t.yaml",
    "trajectory": {"type": "circle", "center": [0.5, 0.5, 0.5], "radius": 0.2, "period": 2.0},
    "duration": 0.2, "control_period": 0.001, "plant": {"type": "own", "step": 0.0001, "winch_mode": "length"},
    "controller": {"kp": 100.0, "kd": 20.0, "tension_method": "lp"},
}


def _write(path: Path, data) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(data))
    return path


def _cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(Path(cdpr.__file__).parents[1])}
    return subprocess.run([sys.executable, "-m", "cdpr", *args], capture_output=True, text=True, timeout=120,
                          cwd=cwd, env=env)


def _within(seconds: float, fn, *args):
    """``fn(*args)``'s exception (or None), failing the test if it has not returned after ``seconds``
    (a reader blocked in ``open()`` of a FIFO is left behind in a daemon thread)."""
    box: dict = {}

    def target():
        try:
            fn(*args)
            box["error"] = None
        except BaseException as exc:  # noqa: BLE001 - handed to the test
            box["error"] = exc

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join(seconds)
    assert "error" in box, f"{fn.__name__} blocked for {seconds} s"
    return box["error"]


# --- item 14: check_regular_file, before anything opens the file ---------------------------------------------------
@pytest.fixture
def fifo(tmp_path):
    p = tmp_path / "robot.yaml"
    os.mkfifo(p)
    return p


def test_check_regular_file_names_what_the_path_is(tmp_path, fifo):
    good = _write(tmp_path / "good.yaml", SUSPENDED)
    assert _files.check_regular_file(good, "robot file") == good
    link = tmp_path / "link.yaml"
    link.symlink_to(good)
    assert _files.check_regular_file(str(link)) == link  # a link to a regular file is one
    sock_path = tmp_path / "s.yaml"
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(sock_path))
    try:
        for path, what in ((fifo, "is a FIFO (named pipe), not a robot file"),
                           (tmp_path, "is a directory, not a robot file"),
                           (tmp_path / "missing.yaml", "no such robot file"),
                           (Path(os.devnull), "is a character device, not a robot file"),
                           (sock_path, "is a socket, not a robot file")):
            with pytest.raises(_files.FileLoadError) as info:
                _files.check_regular_file(path, "robot file")
            assert str(info.value) == f"{path}: {what}"
        fifo_link = tmp_path / "fifo-link.yaml"
        fifo_link.symlink_to(fifo)
        with pytest.raises(ValueError, match="FIFO"):
            _files.check_regular_file(fifo_link)
    finally:
        sock.close()


def test_no_reader_blocks_on_a_fifo(tmp_path, fifo):
    case = tmp_path / "case.yaml"
    os.mkfifo(case)
    readers = [(cdpr.load_robot, fifo), (cdpr.models.resolve, str(fifo)), (load_case, case), (case_path, case),
               (_files.load_yaml_file, fifo), (_files.read_bytes_limited, fifo),
               (lambda p: cdpr.load_caspr(p, p), fifo)]  # the CASPR reader reads through read_bytes_limited
    for fn, path in readers:
        err = _within(10.0, fn, path)
        assert isinstance(err, ValueError) and "FIFO" in str(err) and str(path) in str(err), (fn, err)
    base = _write(tmp_path / "sub" / "circle.yaml", {**CIRCLE, "robot": str(fifo)})
    err = _within(10.0, load_case, base)
    assert isinstance(err, CaseFileError) and "field 'robot'" in str(err) and "FIFO" in str(err)


def test_a_fifo_put_in_place_after_the_check_is_refused_not_waited_on(tmp_path, fifo, monkeypatch):
    """The descriptor is opened without blocking and checked again: a FIFO that replaces the file
    between check_regular_file and open() is refused too."""
    monkeypatch.setattr(_files, "check_regular_file", lambda path, what="file": Path(path))
    err = _within(10.0, _files.read_bytes_limited, fifo, "robot file")
    assert isinstance(err, _files.FileLoadError) and str(err) == f"{fifo}: is a FIFO (named pipe), not a robot file"


def test_load_robot_refuses_a_fifo_in_a_process_that_cannot_hang(tmp_path, fifo):
    """``cdpr.load_robot`` (through ``load_yaml_file``) and a result's robot lookup beside it
    (``robot_for_result``, which reads the folder's ``robot.yaml`` with ``load_robot``) refuse a
    FIFO without opening it for reading: in a child process, killed after 60 s if it blocked."""
    from cdpr.sim.result import SimulationResult

    k, names = 3, ["c1", "c2", "c3", "c4"]
    res = SimulationResult("3T", names, np.arange(k) * 0.01, *(np.zeros((k, 3)) for _ in range(4)),
                           *(np.ones((k, 4)) for _ in range(2)), np.zeros((k, 4), dtype=bool), np.ones(k),
                           np.ones(k), np.zeros(k, dtype=np.int64))
    res.save(tmp_path, "run")  # no robot of its own, no shipped case: the folder's robot.yaml is looked at
    script = ("import sys\nfrom pathlib import Path\nimport cdpr\n"
              "from cdpr.sim.result import SimulationResult\nfrom cdpr.viewer.sources import robot_for_result\n"
              "for call in (lambda: cdpr.load_robot(sys.argv[1]),\n"
              "             lambda: robot_for_result(SimulationResult.load(sys.argv[2]), Path(sys.argv[2]))):\n"
              "    try:\n        call()\n    except ValueError as exc:\n        print(type(exc).__name__, exc)\n")
    env = {**os.environ, "PYTHONPATH": str(Path(cdpr.__file__).parents[1])}
    proc = subprocess.run([sys.executable, "-c", script, str(fifo), str(tmp_path)], capture_output=True, text=True,
                          timeout=60, env=env)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == [f"RobotFileError {fifo}: is a FIFO (named pipe), not a robot file"] * 2


def test_a_result_opened_for_streaming_is_checked_on_its_descriptor_too(tmp_path, fifo, monkeypatch):
    """``open_regular_file`` (a result's rows are streamed through it) opens without blocking
    and checks the descriptor: a FIFO that passes a stale check is refused, not waited on."""
    monkeypatch.setattr(_files, "check_regular_file", lambda path, what="file": Path(path))
    err = _within(10.0, _files.open_regular_file, fifo, "result file")
    assert isinstance(err, _files.FileLoadError) and str(err) == f"{fifo}: is a FIFO (named pipe), not a result file"
    good = tmp_path / "rows.csv"
    good.write_bytes(b"t\n0.0\n")
    with _files.open_regular_file(good, "result file") as fh:
        assert fh.read() == b"t\n0.0\n"


def test_the_command_line_refuses_a_fifo_in_one_line(tmp_path, fifo):
    for args in (("info", str(fifo)), ("simulate", str(fifo), "--out", str(tmp_path / "out"))):
        proc = _cli(*args)
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.strip().count("\n") == 0 and "FIFO" in proc.stderr and str(fifo) in proc.stderr


# --- item 2: the path it looked for, whole ---------------------------------------------------------------------------
def test_a_missing_robot_file_next_to_a_case_is_named_whole(tmp_path):
    folder = tmp_path / ("a-long-folder-name-" * 6) / "sub"
    case = _write(folder / "circle.yaml", CIRCLE)
    with pytest.raises(CaseFileError) as info:
        load_case(case)
    msg = str(info.value)
    assert msg.startswith(f"{case}: field 'robot': no such robot file {folder / 'suspended3t.yaml'} ")
    assert "..." not in msg
    proc = _cli("simulate", "sub/circle.yaml", "--out", "run", cwd=folder.parent)
    assert proc.returncode == 2
    assert f"no such robot file {Path('sub') / 'suspended3t.yaml'}" in proc.stderr and "..." not in proc.stderr


def test_a_robot_file_that_does_not_load_is_named_whole_with_its_field(tmp_path):
    folder = tmp_path / ("another-long-folder-name-" * 5)
    bad = copy.deepcopy(SUSPENDED)
    bad["cables"][2]["stiffness"] = -5.0
    robot = _write(folder / "suspended3t.yaml", bad)
    case = _write(folder / "circle.yaml", CIRCLE)
    with pytest.raises(CaseFileError) as info:
        load_case(case)
    msg = str(info.value)
    assert msg.startswith(f"{case}: field 'robot': the robot 'suspended3t.yaml' does not load: {robot}: ")
    assert "field 'cables[2].stiffness'" in msg and "-5" in msg


def test_a_shipped_model_and_a_robot_file_beside_the_case_both_load(tmp_path):
    _write(tmp_path / "suspended3t.yaml", SUSPENDED)
    case = load_case(_write(tmp_path / "circle.yaml", CIRCLE))
    assert case.robot.name == "suspended3t"
    assert load_case(_write(tmp_path / "c2.yaml", {**CIRCLE, "robot": "spatial_point"})).robot.n_cables == 8


# --- item 3: the other kind of file is named as what it is ----------------------------------------------------------
def test_a_case_file_is_not_a_robot_file(tmp_path):
    case = _write(tmp_path / "my case.yaml", CIRCLE)
    for load in (cdpr.load_robot, cdpr.models.resolve):
        with pytest.raises(RobotFileError) as info:
            load(case)
        assert str(info.value) == (f"{case}: is a case file, not a robot file; its robot is 'suspended3t.yaml'; "
                                   f"load the case with cdpr.cases.load_case or run it with "
                                   f"`cdpr simulate '{case}'`")
    proc = _cli("info", str(case))
    assert proc.returncode == 2 and "is a case file, not a robot file; its robot is 'suspended3t.yaml'" in proc.stderr


def test_a_shipped_case_name_is_not_a_robot():
    with pytest.raises(RobotFileError) as info:
        cdpr.models.resolve("tracking")
    assert str(info.value) == ("tracking: 'tracking' is a shipped case, not a robot; its robot is paper_planar; "
                               "run the case with `cdpr simulate tracking` or look at its robot with "
                               "`cdpr info paper_planar`")
    proc = _cli("info", "cable_break")
    assert proc.returncode == 2 and "'cable_break' is a shipped case, not a robot; its robot is ipanema2" in proc.stderr


def test_a_robot_file_or_a_model_is_not_a_case(tmp_path):
    robot = _write(tmp_path / "suspended3t.yaml", SUSPENDED)
    with pytest.raises(CaseFileError) as info:
        load_case(robot)
    assert str(info.value).startswith(f"{robot}: is a robot file (robot 'suspended3t'), not a case file; a case "
                                      f"file names its robot in its 'robot' field; look at the robot with "
                                      f"`cdpr info {robot}`")
    with pytest.raises(CaseFileError, match=r"^paper_planar: a shipped robot model, not a case; .*`cdpr info "
                                            r"paper_planar`"):
        load_case("paper_planar")
    proc = _cli("simulate", str(robot), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2 and "is a robot file (robot 'suspended3t'), not a case file" in proc.stderr
    proc = _cli("simulate", "ipanema2", "--out", str(tmp_path / "out"))
    assert proc.returncode == 2 and "ipanema2: a shipped robot model, not a case" in proc.stderr


# --- item 17: cable names are unique --------------------------------------------------------------------------------
def test_two_cables_with_one_name_are_refused():
    r = cdpr.models.load("paper_planar")
    names = list(r.cable_names)
    with pytest.raises(RobotValidationError, match=r"field 'cable_names\[2\]': expected a name no other cable has "
                                                   r"\(cables\[0\] has it too"):
        CableRobot(**{**_fields(r), "cable_names": [names[0], names[1], names[0], names[3]]})
    with pytest.raises(ValueError, match=r"cable_names\[1\]"):
        r.cable_names = ["a", "a", "b", "c"]
    assert r.cable_names == names and r.revision == 0  # unchanged


def test_a_robot_file_with_two_cables_of_one_name_is_refused(tmp_path):
    data = copy.deepcopy(SUSPENDED)
    data["cables"][0]["name"] = "winch"
    data["cables"][3]["name"] = "winch"
    with pytest.raises(RobotFileError, match=r"robot.yaml: field 'cables\[3\].name': expected a name no other "
                                             r"cable has \(cables\[0\] has it too.*got 'winch'"):
        cdpr.load_robot(_write(tmp_path / "robot.yaml", data))
    data["cables"][3]["name"] = "cable 2"  # the name cable 2 (index 1) has by default
    with pytest.raises(RobotFileError, match=r"field 'cables\[3\].name'.*cables\[1\] has it too.*'cable k'"):
        cdpr.load_robot(_write(tmp_path / "robot.yaml", data))


def _fields(r: CableRobot) -> dict:
    return {f: getattr(r, f) for f in ("name", "motion", "anchors", "attachments", "cable_stiffness", "tension_min",
                                       "tension_max", "mass", "inertia", "center_of_mass", "gravity", "cable_names",
                                       "home_pose", "workspace_box")}


# --- item 8: the home pose is where the robot can be ---------------------------------------------------------------
@pytest.mark.parametrize("home,match", [
    ([0.5, 0.5, 1.5], r"its z = 1.5 m is above the highest anchor's reach 1 m"),
    ([1.5, 0.5, 0.5], r"its x = 1.5 m is above the highest anchor's reach 1 m"),
    ([0.5, -0.2, 0.5], r"its y = -0.2 m is below the lowest anchor's reach 0 m"),
])
def test_a_home_pose_out_of_the_anchors_reach_is_refused(tmp_path, home, match):
    data = {**SUSPENDED, "home_pose": home}
    with pytest.raises(RobotFileError, match=rf"robot.yaml: field 'home_pose': expected a position between the "
                                             rf"anchors .*{match}; got \[{home[0]}, {home[1]}, {home[2]}\]"):
        cdpr.load_robot(_write(tmp_path / "robot.yaml", data))


def test_a_suspended_platform_may_hang_below_its_anchors(tmp_path):
    r = cdpr.load_robot(_write(tmp_path / "robot.yaml", {**SUSPENDED, "home_pose": [0.5, 0.5, -3.0]}))
    assert r.home_pose[2] == -3.0
    with pytest.raises(RobotFileError, match="below the lowest anchor's reach"):  # not without gravity
        cdpr.load_robot(_write(tmp_path / "robot.yaml", {**SUSPENDED, "home_pose": [0.5, 0.5, -3.0],
                                                          "gravity": [0.0, 0.0, 0.0]}))


def test_the_reach_grows_by_the_platform_size():
    """A planar plate with attachments 0.168 m from its centre may sit that far outside the anchors'
    box (its cables' ends still between the anchors), not farther."""
    r = cdpr.models.load("paper_planar")
    grow = float(np.linalg.norm(r.attachments, axis=1).max())
    r.home_pose = [1.0 + 0.99 * grow, 0.5, 0.0]
    with pytest.raises(ValueError, match=r"field 'home_pose'.*its x = 1.169.* reach 1.1677"):
        r.home_pose = [1.0 + 1.01 * grow, 0.5, 0.0]
    assert r.home_pose[0] == pytest.approx(1.0 + 0.99 * grow)


def test_a_home_pose_outside_the_workspace_box_is_refused(tmp_path):
    data = {**SUSPENDED, "workspace_box": {"lower": [0.1, 0.1, 0.1], "upper": [0.9, 0.9, 0.4]}}
    with pytest.raises(RobotFileError, match=r"field 'home_pose': expected a position within the workspace_box "
                                             r"\(its z = 0.5 m is outside \[0.1, 0.4\] m\); got \[0.5, 0.5, 0.5\]"):
        cdpr.load_robot(_write(tmp_path / "robot.yaml", data))
    data["workspace_box"]["upper"][2] = 0.6
    assert cdpr.load_robot(_write(tmp_path / "robot.yaml", data)).workspace_box[1, 2] == 0.6


def test_every_shipped_model_has_its_home_within_reach():
    from cdpr.robot import home_reach

    for name in cdpr.models.list_models():
        r = cdpr.models.load(name)
        lower, upper = home_reach(r.anchors, r.attachments, r.gravity)
        p = r.home()[: r.motion.dim]
        assert np.all((lower <= p) & (p <= upper)), name


# --- issue 19 item 10: booleans are not numbers in robot files ------------------------------------------------------
@pytest.mark.parametrize("edit,field", [
    (lambda d: d["cables"][1].update(stiffness=True), r"cables\[1\].stiffness"),
    (lambda d: d["platform"].update(mass=True), r"platform.mass"),
    (lambda d: d.update(tension_limits=[True, 200.0]), r"tension_limits\[0\]"),
    (lambda d: d.update(gravity=[0.0, False, -9.81]), r"gravity\[1\]"),
    (lambda d: d.update(home_pose=[0.5, True, 0.5]), r"home_pose\[1\]"),
])
def test_booleans_are_not_numbers_in_a_robot_file(tmp_path, edit, field):
    data = copy.deepcopy(SUSPENDED)
    edit(data)
    with pytest.raises(RobotFileError, match=rf"field '{field}': expected a number; got (True|False)"):
        cdpr.load_robot(_write(tmp_path / "robot.yaml", data))


def test_booleans_are_not_numbers_in_the_constructor():
    r = cdpr.models.load("planar_point")
    for field, value in (("cable_stiffness", True), ("mass", True), ("tension_max", [True] * 4)):
        with pytest.raises(RobotValidationError, match=field):
            CableRobot(**{**_fields(r), field: value})
    assert robot_to_dict(r)["cables"][0]["stiffness"] == float(r.cable_stiffness[0])


def test_an_output_name_in_a_message_is_whole():
    name = "results-of-a-long-study-" * 6 + "/x"  # 146 characters, refused for its separator
    with pytest.raises(ValueError) as info:
        _files.check_output_name(name)
    assert repr(name) in str(info.value)
    with pytest.raises(CaseFileError, match="field 'name'") as info:
        cdpr.cases.case_from_dict({**CIRCLE, "robot": "spatial_point", "name": name}, "c.yaml")
    assert repr(name) in str(info.value)
