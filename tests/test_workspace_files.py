"""Workspace result files that cannot be trusted: tampered ``.npz`` archives (a seeded fuzz),
oversized headers and metadata, deep JSON, pickles, FIFOs, broken Zarr stores, booleans
where numbers belong."""

from __future__ import annotations

import io
import json
import os
import shutil
import time
import zipfile

import numpy as np
import pytest
from click.testing import CliRunner

import cdpr
from cdpr import workspace as ws
from cdpr.cli import main


@pytest.fixture(scope="module")
def paper():
    return cdpr.models.load("paper_planar")


@pytest.fixture(scope="module")
def stored(paper, tmp_path_factory):
    """A small stored result: 3 x 3 grid, one condition, one metric (NaN-free)."""
    g = ws.Grid([0.3, 0.3], [0.7, 0.7], 0.2, orientation=0.0)
    res = ws.evaluate(paper, g, ["wrench-closure"], ["condition-number"])
    path = res.save(tmp_path_factory.mktemp("good") / "good.npz")
    return res, path


def _members(path):
    with zipfile.ZipFile(path) as zf:
        return {i.filename: zf.read(i) for i in zf.infolist()}


def _write_zip(path, members, compression=zipfile.ZIP_DEFLATED):
    with zipfile.ZipFile(path, "w", compression=compression) as zf:
        for name, data in members:
            zf.writestr(name, data)


def _npy(a) -> bytes:
    """The .npy bytes of ``a`` (pickles allowed: the tests write hostile members)."""
    buf = io.BytesIO()
    np.save(buf, a, allow_pickle=True)
    return buf.getvalue()


def _magic_header(d: dict) -> bytes:
    """The magic and a 1.0 header for ``d`` (shape, fortran_order, descr)."""
    out = io.BytesIO()
    np.lib.format.write_array_header_1_0(out, d)
    return out.getvalue()


def _with_header(member: bytes, shape=None, descr=None) -> bytes:
    """``member`` (.npy bytes) with its header's shape and/or dtype replaced, data kept."""
    f = io.BytesIO(member)
    assert np.lib.format.read_magic(f) == (1, 0)
    shp, fortran, dt = np.lib.format.read_array_header_1_0(f)
    data = member[f.tell():]
    d = {"shape": shp if shape is None else shape, "fortran_order": fortran,
         "descr": np.lib.format.dtype_to_descr(dt) if descr is None else descr}
    return _magic_header(d) + data


def _assert_equal_results(a, b):
    assert a.names == b.names and a.grid.shape == b.grid.shape
    for n in a.masks:
        np.testing.assert_array_equal(np.asarray(a.masks[n]), np.asarray(b.masks[n]))
    for n in a.metrics:
        np.testing.assert_array_equal(np.asarray(a.metrics[n]), np.asarray(b.metrics[n]))


def _tamper(rng, good: bytes, members: dict, meta: dict, kind: str) -> tuple[bytes, list]:
    """One tampered archive: (bytes, or b"" with members to zip)."""
    names = sorted(members)
    if kind == "truncate":
        return good[: int(rng.integers(0, len(good)))], []
    if kind == "flip":
        b = bytearray(good)
        for _ in range(int(rng.integers(1, 8))):
            b[int(rng.integers(0, len(b)))] ^= int(rng.integers(1, 256))
        return bytes(b), []
    out = dict(members)
    if kind == "shape":
        name = names[int(rng.integers(0, len(names)))]
        shape = [(10**12,), (0,), (9, 2), (), (8,), (10,), (2**62,), (9, 10**11)][int(rng.integers(0, 8))]
        out[name] = _with_header(members[name], shape=shape)
    elif kind == "dtype":
        name = names[int(rng.integers(0, len(names)))]
        descr = ["<f8", "|b1", "|O", ">f8", "<f4", "<U3", "<i8", "|u1", "<c16", "<U100000000"][int(rng.integers(0, 10))]
        out[name] = _with_header(members[name], descr=descr)
    elif kind == "nest":
        depth = int(rng.choice([65, 200, 5000, 100_000]))
        m = {**meta, "parameters": {"deep": "@"}}
        text = json.dumps(m).replace('"@"', "[" * depth + "]" * depth, 1)
        out["meta.npy"] = _npy(np.array(text))
    elif kind == "replace":
        choice = int(rng.integers(0, 7))
        mask = "mask:wrench-closure.npy"
        metric = "metric:condition-number.npy"
        if choice == 0:
            out[mask] = members[metric]
        elif choice == 1:
            del out[mask]
        elif choice == 2:
            out["extra.npy"] = members[mask]
        elif choice == 3:
            out[mask] = _npy(np.array([object()] * 9, dtype=object))  # a pickle
        elif choice == 4:
            out[mask] = _npy(np.full(9, 7, np.uint8)).replace(b"'|u1'", b"'|b1'")  # bytes not 0/1
        elif choice == 5:
            out["meta.npy"] = _npy(np.array(["a", "b"]))
        else:
            out[metric] = b"not an npy member at all"
    return b"", sorted(out.items())


KINDS = ("truncate", "flip", "shape", "dtype", "nest", "replace")


def test_fuzz_tampered_npz_is_one_value_error_naming_the_file(tmp_path, stored):
    """299+ seeded tamperings: each load is an equal result or a ValueError naming the file."""
    res, path = stored
    good = path.read_bytes()
    members = _members(path)
    meta = json.loads(str(np.load(path)["meta"][()]))
    rng = np.random.default_rng(20261221)
    outcomes = {"equal": 0, "refused": 0}
    for k in range(306):
        kind = KINDS[k % len(KINDS)]
        data, parts = _tamper(rng, good, members, meta, kind)
        bad = tmp_path / f"tampered-{k}-{kind}.npz"
        if parts:
            _write_zip(bad, parts, zipfile.ZIP_DEFLATED if k % 2 else zipfile.ZIP_STORED)
        else:
            bad.write_bytes(data)
        try:
            back = ws.load(bad)
        except ValueError as exc:
            assert bad.name in str(exc), (kind, str(exc))
            assert len(str(exc).splitlines()) == 1, str(exc)
            outcomes["refused"] += 1
        else:
            _assert_equal_results(res, back)
            outcomes["equal"] += 1
    assert outcomes["refused"] > 250, outcomes


def test_header_claiming_a_trillion_booleans_is_refused_before_allocating(tmp_path, stored):
    _, path = stored
    members = _members(path)
    huge = _magic_header({"shape": (10**12,), "fortran_order": False, "descr": "|b1"}) + b"\x00" * 2000
    bad = tmp_path / "claims.npz"
    _write_zip(bad, sorted({**members, "mask:wrench-closure.npy": huge}.items()))
    assert bad.stat().st_size < 8000
    with pytest.raises(ValueError, match=r"claims\.npz.*mask:wrench-closure.*shape \(9,\)"):
        ws.load(bad)
    # the metadata claims a grid as large: refused by the in-memory limit, named
    meta = json.loads(str(np.load(path)["meta"][()]))
    meta["grid"] = {"lower": [0, 0], "upper": [1, 1], "step": 1e-6, "orientation": [0.0]}
    meta["n"] = len(ws.Grid(**meta["grid"]))
    members2 = {**members, "meta.npy": _npy(np.array(json.dumps(meta))),
                "mask:wrench-closure.npy": _magic_header({"shape": (meta["n"],), "fortran_order": False,
                                                          "descr": "|b1"})}
    bad2 = tmp_path / "claims2.npz"
    _write_zip(bad2, sorted(members2.items()))
    with pytest.raises(ValueError, match=r"claims2\.npz.*MAX_IN_MEMORY_BYTES"):
        ws.load(bad2)


def test_deep_json_and_pickle_are_refused_naming_the_file(tmp_path, stored):
    _, path = stored
    members = _members(path)
    deep = tmp_path / "deep.npz"
    _write_zip(deep, sorted({**members, "meta.npy": _npy(np.array("[" * 100_000 + "]" * 100_000))}.items()))
    with pytest.raises(ValueError, match=r"deep\.npz.*MAX_JSON_DEPTH"):
        ws.load(deep)
    pick = tmp_path / "pickle.npz"
    _write_zip(pick, sorted({**members, "mask:wrench-closure.npy": _npy(np.array([{}] * 9, dtype=object))}.items()))
    with pytest.raises(ValueError, match=r"pickle\.npz.*mask:wrench-closure.*bool.*object"):
        ws.load(pick)


def test_cli_view_of_tampered_files_is_one_line(tmp_path, stored):
    _, path = stored
    good = path.read_bytes()
    cases = {"trunc.npz": good[: len(good) // 2], "flip.npz": good[:200] + bytes([good[200] ^ 0xFF]) + good[201:],
             "junk.npz": b"PK\x03\x04" + b"\x00" * 100}
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
        r = CliRunner().invoke(main, ["view", str(tmp_path / name)])
        lines = r.output.strip().splitlines()
        assert r.exit_code == 2 and len(lines) == 1 and name in lines[0], r.output
        assert "Traceback" not in r.output


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_fifo_result_is_refused_before_open(tmp_path):
    fifo = tmp_path / "r.npz"
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match=r"r\.npz: is a FIFO"):
        ws.load(fifo)
    store = tmp_path / "s.zarr"
    store.mkdir()
    os.mkfifo(store / "zarr.json")
    with pytest.raises(ValueError, match=r"zarr\.json: is a FIFO"):
        ws.load(store)


# --- Zarr stores -------------------------------------------------------------------------------
@pytest.fixture()
def store(paper, tmp_path):
    pytest.importorskip("zarr")
    g = ws.Grid([0.0, 0.0], [1.0, 1.0], 0.1, orientation=0.0)  # 121 positions
    res = ws.evaluate(paper, g, ["wrench-closure"], ["condition-number"], out=tmp_path / "s.zarr", chunk_size=11)
    return res, tmp_path / "s.zarr"


def test_store_has_every_chunk_even_all_false_ones(store):
    res, path = store
    chunks = sorted((path / "masks" / "wrench-closure" / "c").iterdir())
    assert len(chunks) == 11  # a chunk of 11 positions outside the workspace is written too
    assert res.count("wrench-closure") == 63


@pytest.mark.parametrize("damage,needle", [
    ("delete one", "chunk 0 .* missing"),
    ("directory", "chunk 5 .* not a regular file"),
    ("delete all", "chunk 0 .* missing"),
    ("chunk shape 0", "masks/wrench-closure"),
    ("chunk shape text", "masks/wrench-closure"),
])
def test_broken_store_is_refused_on_load(store, damage, needle):
    _, path = store
    c = path / "masks" / "wrench-closure" / "c"
    if damage == "delete one":
        (c / "0").unlink()
    elif damage == "directory":
        (c / "5").unlink()
        (c / "5").mkdir()
    elif damage == "delete all":
        shutil.rmtree(c)
    else:
        md = path / "masks" / "wrench-closure" / "zarr.json"
        d = json.loads(md.read_text())
        d["chunk_grid"]["configuration"]["chunk_shape"] = [0] if damage == "chunk shape 0" else ["x"]
        md.write_text(json.dumps(d))
    with pytest.raises(ValueError, match=needle) as exc:
        ws.load(path)
    assert "s.zarr" in str(exc.value)


def test_corrupt_chunk_is_a_value_error_when_read(store):
    _, path = store
    (path / "masks" / "wrench-closure" / "c" / "3").write_bytes(b"\x28\xb5\x2f\xfd garbage")
    back = ws.load(path)
    with pytest.raises(ValueError, match=r"s\.zarr: field 'masks/wrench-closure': a chunk cannot be read"):
        back.count("wrench-closure")
    with pytest.raises(ValueError, match="s.zarr"):
        back.summary()


def _claim_grid(path, step, chunk=65536):
    """Rewrite the store's metadata to claim a grid of [0, 1]^2 at ``step`` (no chunks)."""
    g = json.loads((path / "zarr.json").read_text())
    meta = g["attributes"]["cdpr_workspace"]
    meta["grid"] = {"lower": [0, 0], "upper": [1, 1], "step": step, "orientation": [0.0]}
    meta["n"] = n = len(ws.Grid(**meta["grid"]))
    (path / "zarr.json").write_text(json.dumps(g))
    for arr in ("masks/wrench-closure", "metrics/condition-number"):
        md = path / arr / "zarr.json"
        d = json.loads(md.read_text())
        d["shape"] = [n]
        d["chunk_grid"]["configuration"]["chunk_shape"] = [chunk]
        md.write_text(json.dumps(d))
        shutil.rmtree(path / arr / "c", ignore_errors=True)
    return n


def test_store_claiming_a_huge_grid_with_no_chunks_is_refused_at_once(store):
    _, path = store
    assert _claim_grid(path, 1e-5) == (10**5 + 1) ** 2
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"s\.zarr: field 'masks/wrench-closure'.*chunk 0 .* missing"):
        ws.load(path)
    assert time.perf_counter() - t0 < 60  # was hours (counting 10^10 fill values)
    # 10^6 x 10^6: more chunks than MAX_STORE_CHUNKS, refused with the limit named
    assert _claim_grid(path, 1e-6) == (10**6 + 1) ** 2
    with pytest.raises(ValueError, match=r"s\.zarr: field 'masks/wrench-closure'.*MAX_STORE_CHUNKS = 10000000"):
        ws.load(path)


def test_deep_store_attributes_are_refused(store):
    _, path = store
    g = json.loads((path / "zarr.json").read_text())
    g["attributes"]["cdpr_workspace"]["parameters"] = {"x": json.loads("[" * 80 + "]" * 80)}
    (path / "zarr.json").write_text(json.dumps(g))
    with pytest.raises(ValueError, match=r"s\.zarr.*MAX_JSON_DEPTH"):
        ws.load(path)


# --- booleans are not numbers ------------------------------------------------------------------
@pytest.mark.parametrize("make,needle", [
    (lambda: ws.Grid([0, 0], [1, 1], 0.5, orientation=True), "Grid.orientation.*booleans"),
    (lambda: ws.Grid([0, 0], [1, 1], 0.5, orientation=[0.0, np.True_]), "Grid.orientation.*booleans"),
    (lambda: ws.Grid([True, 0], [1, 1], 0.5), "Grid.lower.*booleans"),
    (lambda: ws.Grid([0, 0], [1, 1], True), "Grid.step.*booleans"),
    (lambda: ws.Grid([0, 0], np.array([1, 1], bool), 0.5), "Grid.upper.*booleans"),
])
def test_booleans_are_not_numbers_in_grids(make, needle):
    with pytest.raises(ValueError, match=needle):
        make()


@pytest.mark.parametrize("cond,needle", [
    (ws.StiffnessFeasible(sigma_min=True), "sigma_min"),
    (ws.InterferenceFree(min_distance=True), "min_distance"),
    (ws.WrenchFeasible(wrenches=[[True, 0.0, 0.0]]), "wrench-feasible.wrenches.*booleans"),
    (ws.WrenchFeasible(weights=[1.0, True, 1.0]), "wrench-feasible.weights.*booleans"),
    (ws.StiffnessFeasible(sigma_min=1.0, wrench=[0.0, False, 0.0]), "stiffness-feasible.wrench.*booleans"),
])
def test_booleans_are_not_numbers_in_conditions(paper, cond, needle):
    with pytest.raises(ValueError, match=needle):
        ws.evaluate(paper, np.array([[0.5, 0.5, 0.0]]), [cond])
    with pytest.raises(ValueError, match="poses.*booleans"):
        ws.evaluate(paper, np.array([[True, True, False]]), ["wrench-closure"])


def test_booleans_in_a_file_are_refused(tmp_path, stored):
    _, path = stored
    members = _members(path)
    meta = json.loads(str(np.load(path)["meta"][()]))
    for fld, value in (("grid", {**meta["grid"], "orientation": True}), ("times", {"wrench-closure": True})):
        bad = tmp_path / f"bool-{fld}.npz"
        _write_zip(bad, sorted({**members, "meta.npy": _npy(np.array(json.dumps({**meta, fld: value})))}.items()))
        with pytest.raises(ValueError, match=rf"bool-{fld}\.npz.*{fld}"):
            ws.load(bad)
