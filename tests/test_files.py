"""Files and processes (issue 9, items 8-12 and 17): bounded YAML, atomic result pairs,
plain output names, ordinary file modes, a silent HiGHS that leaves stdout alone and the
MJCF home keyframe."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import textwrap
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

import cdpr
from cdpr import _files
from cdpr.cases import CaseFileError, load_case
from cdpr.robot_file import RobotFileError
from cdpr.sim import SimulationResult

# --- item 8: YAML bombs, huge files, bounded messages ----------------------------------

def bomb(field: str, rest: str) -> str:
    """A "billion laughs": nine levels of nine aliases in ``field`` (9**9 strings once expanded)."""
    return (f"{field}:\n  - &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n"
            + "".join(f"  - &{b} [" + ", ".join([f"*{a}"] * 9) + "]\n"
                      for a, b in zip("abcdefgh", "bcdefghi", strict=True))
            + rest)


ROBOT_BOMB = bomb("name", "motion: 2T\nplatform: {mass: 1.0}\ncables: []\n")
CASE_BOMB = bomb("robot", "name: x\ntrajectory: {}\nduration: 1\ncontrol_period: 0.001\nplant: {}\ncontroller: {}\n")


def test_billion_laughs_is_small():
    assert len(ROBOT_BOMB.encode()) < 700 and len(CASE_BOMB.encode()) < 700  # the is 653 bytes


@pytest.mark.parametrize("loader,error,text", [(cdpr.load_robot, RobotFileError, ROBOT_BOMB),
                                               (load_case, CaseFileError, CASE_BOMB)])
def test_billion_laughs_refused_quickly_in_bounded_memory(tmp_path, loader, error, text):
    p = tmp_path / "bomb.yaml"
    p.write_text(text)
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        with pytest.raises(error, match="aliases") as info:
            loader(p)
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert time.perf_counter() - t0 < 2.0
    assert peak < 20e6
    assert str(p) in str(info.value) and len(str(info.value)) < 400


def test_recursive_alias_and_deep_nesting_refused(tmp_path):
    p = tmp_path / "r.yaml"
    p.write_text("name: &x [*x]\nmotion: 2T\nplatform: {mass: 1.0}\ncables: []\n")
    with pytest.raises(RobotFileError, match="recursive alias"):
        cdpr.load_robot(p)
    p.write_text("name: " + "[" * 5000 + "]" * 5000 + "\nmotion: 2T\nplatform: {mass: 1.0}\ncables: []\n")
    with pytest.raises(RobotFileError, match="nesting deeper"):
        cdpr.load_robot(p)


def test_aliases_within_the_bound_still_load(tmp_path):
    p = tmp_path / "ok.yaml"
    p.write_text(textwrap.dedent("""
        name: aliased
        motion: 2T
        platform: {mass: 1.0}
        cables:
          - {anchor: [0.0, 0.0], stiffness: &k 1000.0, tension_limits: &lim [1.0, 50.0]}
          - {anchor: [1.0, 0.0], stiffness: *k, tension_limits: *lim}
          - {anchor: [0.5, 1.0], stiffness: *k, tension_limits: *lim}
    """))
    r = cdpr.load_robot(p)
    assert r.n_cables == 3 and np.all(r.tension_max == 50.0) and np.all(r.cable_stiffness == 1000.0)
    assert _files.load_yaml_text("a: &a [1, 2]\nb: *a\n") == {"a": [1, 2], "b": [1, 2]}


@pytest.mark.parametrize("loader,error", [(cdpr.load_robot, RobotFileError), (load_case, CaseFileError)])
def test_file_over_the_size_limit_refused(tmp_path, loader, error):
    p = tmp_path / "huge.yaml"
    with open(p, "w") as fh:
        fh.write("# " + "x" * (_files.MAX_FILE_BYTES + 10) + "\n")
    t0 = time.perf_counter()
    with pytest.raises(error, match=r"over the limit of 10 MB") as info:
        loader(p)
    assert time.perf_counter() - t0 < 1.0
    assert str(p) in str(info.value)


def test_error_messages_are_bounded(tmp_path):
    d = cdpr.robot_to_dict(cdpr.models.load("paper_planar"))
    d["cables"][0]["stiffness"] = "x" * 1_000_000
    p = tmp_path / "r.yaml"
    p.write_text(json.dumps(d))  # JSON is YAML
    with pytest.raises(RobotFileError, match=r"cables\[0\].stiffness") as info:
        cdpr.load_robot(p)
    assert len(str(info.value)) < 300
    p.write_text("name: !<tag:" + "y" * 100_000 + "> 1\n")
    with pytest.raises(RobotFileError, match="not valid YAML") as info:
        cdpr.load_robot(p)
    assert len(str(info.value)) < 400
    assert len(_files.short_repr(list(range(10**6)))) <= 80


def test_binary_file_and_directory_name_the_file(tmp_path):
    p = tmp_path / "bin.yaml"
    p.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff")
    with pytest.raises(RobotFileError, match="not a text file") as info:
        cdpr.load_robot(p)
    assert str(p) in str(info.value)
    with pytest.raises(RobotFileError, match="is a directory") as info:
        cdpr.load_robot(tmp_path)
    with pytest.raises(CaseFileError, match="directory") as info:
        load_case(tmp_path)
    assert str(tmp_path) in str(info.value)


# --- items 9-11: results ----------------------------------------------------------------

def small_result(k: int = 5, offset: float = 0.0) -> SimulationResult:
    rng = np.random.default_rng(3)
    m, n = 3, 4
    return SimulationResult(
        motion="1R2T", cable_names=[f"c{i}" for i in range(n)], time=np.arange(k) * 1e-3,
        pose=rng.normal(size=(k, m)) + offset, reference=rng.normal(size=(k, m)), error=rng.normal(size=(k, m)),
        twist=rng.normal(size=(k, m)), commanded=rng.uniform(1, 9, (k, n)), actual=rng.uniform(0, 9, (k, n)),
        slack=rng.uniform(size=(k, n)) < 0.3, lam_min=rng.normal(size=k), lam_max=rng.normal(size=k) + 5,
        status=np.array([0, 1] * k)[:k], messages={1: "infeasible"}, metadata={"case": "t", "x": 1.5},
    )


def assert_same(a: SimulationResult, b: SimulationResult) -> None:
    for f in ("time", "pose", "reference", "error", "twist", "commanded", "actual", "slack", "lam_min",
              "lam_max", "status"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert (a.motion, a.cable_names, a.messages, a.completed, a.message, a.metadata) == (
        b.motion, b.cable_names, b.messages, b.completed, b.message, b.metadata)


def listing(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_result_round_trip(tmp_path):
    r = small_result()
    csv_path, json_path = r.save(tmp_path, "run")
    assert listing(tmp_path) == ["run.csv", "run.json"]
    assert_same(r, SimulationResult.load(tmp_path, "run"))


def test_metadata_error_leaves_old_pair_and_no_temporary(tmp_path, monkeypatch):
    old = small_result()
    old.save(tmp_path, "run")
    before = {p: p.read_bytes() for p in tmp_path.iterdir()}
    bad = small_result(k=7, offset=1.0)
    bad.metadata = {"obj": object()}  # json cannot encode it: a TypeError
    with pytest.raises(TypeError):
        bad.save(tmp_path, "run")
    assert {p: p.read_bytes() for p in tmp_path.iterdir()} == before

    def boom(*args, **kwargs):
        raise TypeError("simulated")

    monkeypatch.setattr(json, "dumps", boom)
    with pytest.raises(TypeError, match="simulated"):
        small_result(k=9, offset=2.0).save(tmp_path, "run")
    monkeypatch.undo()
    assert {p: p.read_bytes() for p in tmp_path.iterdir()} == before
    assert_same(old, SimulationResult.load(tmp_path, "run"))


def test_interrupted_commit_is_detected_and_cleaned(tmp_path, monkeypatch):
    small_result().save(tmp_path, "run")
    real_replace = os.replace
    calls = []

    def replace_once(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise KeyboardInterrupt("killed between the renames")
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", replace_once)
    with pytest.raises(KeyboardInterrupt):
        small_result(k=8, offset=1.0).save(tmp_path, "run")
    monkeypatch.undo()
    assert listing(tmp_path) == ["run.csv", "run.json"]  # no temporary file left
    with pytest.raises(ValueError, match="does not match") as info:
        SimulationResult.load(tmp_path, "run")  # new rows with old metadata: refused, not silent
    assert "run" in str(info.value)


def rewrite_manifest(folder: Path, name: str) -> None:
    """Make the JSON agree with an edited CSV, as a consistent but malformed pair."""
    import hashlib

    meta = json.loads((folder / f"{name}.json").read_text())
    data = (folder / f"{name}.csv").read_bytes()
    meta["csv"]["sha256"] = hashlib.sha256(data).hexdigest()
    meta["csv"]["rows"] = data.count(b"\n") - 1
    (folder / f"{name}.json").write_text(json.dumps(meta))


def test_truncated_or_corrupted_results_are_clear_errors(tmp_path):
    r = small_result(k=6)
    csv_path, json_path = r.save(tmp_path, "run")
    good_csv, good_json = csv_path.read_bytes(), json_path.read_bytes()

    def load_fails(match):
        with pytest.raises(ValueError, match=match) as info:
            SimulationResult.load(tmp_path, "run")
        assert "run." in str(info.value)
        csv_path.write_bytes(good_csv)
        json_path.write_bytes(good_json)

    csv_path.write_bytes(good_csv[: good_csv.rindex(b"\n", 0, len(good_csv) - 1) + 1])  # last row gone
    load_fails("does not match")
    flipped = bytearray(good_csv)
    flipped[len(flipped) // 2] ^= 0x01
    csv_path.write_bytes(bytes(flipped))
    load_fails("does not match")
    json_path.write_bytes(good_json[:-5])
    load_fails("not valid JSON")
    csv_path.unlink()
    load_fails("no such")
    json_path.unlink()
    load_fails("no such")
    lines = good_csv.decode().splitlines(keepends=True)
    csv_path.write_text("".join(ln.split(",", 1)[1] for ln in lines))  # column t gone
    rewrite_manifest(tmp_path, "run")
    load_fails("columns")
    csv_path.write_text("".join(lines[:2]) + "abc" + lines[2][lines[2].index(","):] + "".join(lines[3:]))
    rewrite_manifest(tmp_path, "run")
    load_fails(r"row 2.*column 't'.*not a number")
    csv_path.write_text("".join(lines[:3]) + lines[3].rsplit(",", 1)[0] + "\n" + "".join(lines[4:]))
    rewrite_manifest(tmp_path, "run")
    load_fails("row 3.*cells")
    meta = json.loads(good_json)
    del meta["cable_names"]
    json_path.write_text(json.dumps(meta))
    load_fails("cable_names")


@pytest.mark.parametrize("name", ["../x", "a/b", "/tmp/abs", "", ".", "..", "a\\b", "x\x00y", "bell\x07",
                                  "tab\tname", " lead", 5, None])
def test_result_names_must_be_plain_file_names(tmp_path, name):
    out = tmp_path / "out"
    with pytest.raises(ValueError):
        _files.check_output_name(name)
    with pytest.raises(ValueError):
        small_result().save(out, name)
    assert listing(tmp_path) in ([], ["out"]) and (not out.exists() or listing(out) == [])


@pytest.mark.parametrize("name", ["run", "disturbance_lbsc", "fig6.png", "a b", "ümlaut", "-x", ".hidden"])
def test_plain_names_pass(name):
    assert _files.check_output_name(name) == name


@pytest.fixture
def umask022():
    old = os.umask(0o022)
    try:
        yield
    finally:
        os.umask(old)


def mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


def test_output_files_get_the_ordinary_mode(tmp_path, umask022):
    assert _files.file_mode() == 0o644
    paths = [cdpr.save_robot(cdpr.models.load("paper_planar"), tmp_path / "robot.yaml")]
    paths += list(small_result().save(tmp_path, "run"))
    paths.append(_files.atomic_write_text(tmp_path / "a.txt", "text"))
    paths.append(_files.atomic_write_bytes(tmp_path / "b.bin", b"\x00"))
    with _files.atomic_path(tmp_path / "c.png") as tmp:
        tmp.write_bytes(b"png")
    paths.append(tmp_path / "c.png")
    for p in paths:
        assert mode(p) == 0o644, p
    assert sorted(listing(tmp_path)) == sorted(p.name for p in paths)
    os.umask(0o077)
    assert mode(_files.atomic_write_text(tmp_path / "private.txt", "x")) == 0o600


def test_atomic_path_failure_leaves_nothing(tmp_path):
    with pytest.raises(RuntimeError):
        with _files.atomic_path(tmp_path / "fig.png") as tmp:
            tmp.write_bytes(b"half")
            raise RuntimeError("savefig failed")
    assert listing(tmp_path) == []


# --- item 12: HiGHS silenced by its own options, stdout left alone ------------------------

HIGHS_SCRIPT = textwrap.dedent("""
    import os, sys, threading
    dups = []
    real_dup2 = os.dup2
    def dup2(a, b, *args, **kwargs):
        dups.append((a, b))
        return real_dup2(a, b, *args, **kwargs)
    os.dup2 = dup2
    import numpy as np
    import cdpr
    robot = cdpr.models.load("ipanema2")
    robot.tension_max = np.full(robot.n_cables, np.inf)  # no vertex enumeration: HiGHS
    x = robot.home()
    w = np.zeros(6); w[2] = 5.0
    barrier = threading.Barrier(16)
    results = []
    def solve():
        barrier.wait()
        results.append(cdpr.distribute_tensions(robot, x, w, method="lp"))
    threads = [threading.Thread(target=solve) for _ in range(16)]
    for t in threads: t.start()
    for t in threads: t.join()
    assert "highspy" in sys.modules, "HiGHS was not used"
    assert all(r.success for r in results), [r.message for r in results]
    print("MARKER", len(results), len(dups), flush=True)
""")


def test_threads_racing_on_highs_leave_stdout_intact():
    env = dict(os.environ, PYTHONPATH=str(Path(cdpr.__file__).resolve().parents[1]))
    for _ in range(4):
        out = subprocess.run([sys.executable, "-c", HIGHS_SCRIPT], capture_output=True, text=True, timeout=120,
                             env=env)
        assert out.returncode == 0, out.stderr[-2000:]
        # exactly the marker: no HiGHS banner or log, and descriptor 1 still ours at the end
        assert out.stdout == "MARKER 16 0\n", (out.stdout[-500:], out.stderr[-500:])


# --- item 17: the MJCF has a home keyframe -----------------------------------------------

@pytest.mark.parametrize("name", ["paper_planar", "planar_point", "spatial_point", "ipanema2", "cogiro"])
def test_mjcf_home_keyframe_is_the_home_pose(name):
    mujoco = pytest.importorskip("mujoco")
    from scipy.spatial.transform import Rotation

    from cdpr.sim.mjcf import robot_to_mjcf

    robot = cdpr.models.load(name)
    x = robot.home()
    if robot.motion.rot_dof == 3:
        x = x + np.array([0.0, 0.0, 0.0, 0.05, -0.1, 0.2])
        robot.home_pose = x
    elif robot.motion.rot_dof == 1:
        x = x + np.array([0.0, 0.0, 0.3])
        robot.home_pose = x
    model = mujoco.MjModel.from_xml_string(robot_to_mjcf(robot))
    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    assert key >= 0
    mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_forward(model, data)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "platform")
    d = robot.motion.dim
    np.testing.assert_allclose(data.xpos[body][:d], x[:d], atol=1e-12)
    if d == 2:
        assert data.xpos[body][2] == 0.0
    _, R, _ = cdpr.robot.pose_arrays(robot, x)
    R3 = np.eye(3)
    R3[:d, :d] = R[0]
    np.testing.assert_allclose(data.xmat[body].reshape(3, 3), R3, atol=1e-12)
    if robot.motion.rot_dof == 3:
        q = Rotation.from_rotvec(x[3:]).as_quat()
        np.testing.assert_allclose(np.abs(data.xquat[body] @ np.array([q[3], q[0], q[1], q[2]])), 1.0, atol=1e-12)


def test_a_file_read_again_is_parsed_once_and_each_caller_owns_its_copy(tmp_path):
    from cdpr import _files

    f = tmp_path / "a.yaml"
    f.write_text("a: [1, 2]\nb: {c: 3}\n")
    first = _files.load_yaml_file(f)
    hits = _files._parse_yaml_file_text.cache_info().hits
    first["a"].append(99)
    second = _files.load_yaml_file(f)
    assert second == {"a": [1, 2], "b": {"c": 3}} and _files._parse_yaml_file_text.cache_info().hits == hits + 1
    f.write_text("a: [1, 3]\nb: {c: 3}\n")  # the same size, another text: parsed anew
    assert _files.load_yaml_file(f) == {"a": [1, 3], "b": {"c": 3}}
    f.write_text("a: [1, 2\n")
    with pytest.raises(_files.FileLoadError, match="not valid YAML"):
        _files.load_yaml_file(f)


def test_a_key_given_twice_is_refused_with_its_line(tmp_path):
    """A duplicate ``name:`` was taken silently (the last one won)."""
    p = tmp_path / "r.yaml"
    d = cdpr.robot_to_dict(cdpr.models.load("paper_planar"))
    text = json.dumps(d, indent=1)[:-2] + ',\n "name": "again"\n}\n'  # JSON is YAML
    p.write_text(text)
    with pytest.raises(RobotFileError, match=r"r\.yaml: not valid YAML \(the key 'name' is given twice at line \d+"):
        cdpr.load_robot(p)
    # a merge key still overrides, as YAML defines
    assert _files.load_yaml_text("x: &A {p: 1}\ny: {<<: *A, p: 2}\n") == {"x": {"p": 1}, "y": {"p": 2}}


def test_invalid_yaml_says_where(tmp_path):
    f = tmp_path / "f.yaml"
    f.write_text("a: 1\nb: [1, 2\n")
    with pytest.raises(_files.FileLoadError, match=r"f\.yaml: not valid YAML \(.* at line 3, column 1\)"):
        _files.load_yaml_file(f)
