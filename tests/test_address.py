"""Kernels calling kernels by address (cdpr._address): same results, no linked-in copy."""

from __future__ import annotations

import re
import threading

import numpy as np
from numba import njit, typeof

from cdpr._address import VEC, AddressCalls


@njit
def _weighted_norm(x, w):
    s = 0.0
    for i in range(x.shape[0]):
        s += w * x[i] * x[i]
    return np.sqrt(s), x.shape[0]


def _rows(norm, X, w, out):
    count = 0
    for q in range(X.shape[0]):
        v, k = norm(X[q], w)
        out[q] = v
        count += k
    return count


def _norm_types(X, w, out):
    return VEC, typeof(w)


def test_same_result_as_the_direct_call_and_no_linked_copy():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(7, 4))
    out = np.empty(7)
    loop = AddressCalls(_rows, (_weighted_norm, _norm_types), cache=False)
    assert loop(X, 2.0, out) == 28
    np.testing.assert_allclose(out, np.sqrt(2.0 * (X ** 2).sum(axis=1)), rtol=1e-15)
    # the loop's own code calls the kernel through a pointer: no definition of it inside
    (ir,) = loop._compiled[tuple(typeof(a) for a in (X, 2.0, out))].inspect_llvm().values()
    defined = re.findall(r"^define .*$", ir, flags=re.M)
    assert defined and not any("_weighted_norm" in d for d in defined)
    assert any("_rows" in d for d in defined)


def test_compiles_once_when_several_threads_call_first():
    X = np.ones((5, 3))
    loop = AddressCalls(_rows, (_weighted_norm, _norm_types), cache=False)
    outs = [np.empty(5) for _ in range(4)]
    threads = [threading.Thread(target=loop, args=(X, 1.0, o)) for o in outs]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert len(loop._compiled) == 1
    for o in outs:
        np.testing.assert_allclose(o, np.sqrt(3.0))


def test_other_argument_types_compile_another_loop():
    X = np.arange(6.0).reshape(2, 3)
    out = np.empty(2)
    loop = AddressCalls(_rows, (_weighted_norm, _norm_types), cache=False)
    loop(X, 2.0, out)
    np.testing.assert_allclose(out, np.sqrt(2.0 * (X ** 2).sum(axis=1)))
    loop(X, 3, out)  # an integer weight: numba converts it, the same loop
    np.testing.assert_allclose(out, np.sqrt(3.0 * (X ** 2).sum(axis=1)))
    assert len(loop._compiled) == 1
    out32 = np.empty(2, dtype=np.float32)  # arrays are not converted: a second loop is compiled
    loop(X, 2.0, out32)
    np.testing.assert_allclose(out32, np.sqrt(2.0 * (X ** 2).sum(axis=1)), rtol=1e-6)
    assert len(loop._compiled) == 2
