"""The MuJoCo plant with sagging cables as lumped-mass chains (cdpr.sim.mujoco_chain,
docs/sag.md "The MuJoCo plant with sagging cables"): a hanging chain settles on the elastic
catenary, CoGiRo with steel ropes holds at home with the qp tensions, the sag-aware controller
tracks on it as on the own plant while the straight one shows the sag's error, bad input is
refused.  Runtime about 1.5 min on the 2-core development machine (the closed loops most of it)."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

import cdpr
from cdpr import catenary
from cdpr.cases import load_case, run_case
from cdpr.control import Command
from cdpr.dynamics import gravity_term
from cdpr.sim import make_plant
from cdpr.sim.mujoco_chain import ChainCables, MujocoChainPlant, hanging_chain_mjcf
from cdpr.sim.plant import OwnPlant

G = np.array([0.0, 0.0, -9.81])


@pytest.mark.parametrize("stretch", [1.0, 1.02, 1.15], ids=["taut", "moderate", "deep"])
def test_a_hanging_chain_settles_on_the_elastic_catenary(stretch):
    """An 8 mm steel rope (0.26 kg/m, EA 2.9 MN) between B and A 10 m apart horizontally and
    3 m up, of L0 the chord (taut: the sag is its own weight's), 2 % and 15 % longer; settled
    from the chord (strong drag: it changes nothing at rest): each node on the catenary at its
    s_k to 1 % of the sag, the end forces at B and A the catenary's to 1 %."""
    mu, EA, N = 0.26, 2.9e6, 10
    B, A = np.array([0.0, 0.0, 1.0]), np.array([8.0, 6.0, 4.0])
    chord = float(np.linalg.norm(A - B))
    L0 = stretch * chord
    w = mu * 9.81
    drag = 0.2
    xml = hanging_chain_mjcf(A, B, L0, mu, EA, G, segments=N, timestep=1e-4, drag_time=drag)
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    chains = ChainCables(model, np.array([0]), np.array([mu]), np.array([EA]), N, G, drag, planar=False)
    chains.set_lengths(model, np.array([L0]))
    assert model.opt.timestep * chains.omega_max(np.array([L0])) <= 1.0
    mujoco.mj_step(model, data, nstep=60000)  # 6 s: 30 drag times
    mujoco.mj_forward(model, data)
    assert np.abs(data.qvel).max() < 1e-4
    lh = float(np.linalg.norm((A - B)[:2]))
    sol = catenary.solve(lh, float(A[2] - B[2]), L0, w, EA)
    assert sol.success
    e_h = np.r_[(A - B)[:2] / lh, 0.0]
    ref = catenary.shape(sol.H, sol.V, L0, w, EA, points=N + 1)
    expect = B + ref[:, 1:2] * e_h + ref[:, 2:3] * np.array([0.0, 0.0, 1.0])
    u = (A - B) / chord
    off = expect - B - np.outer((expect - B) @ u, u)
    sag = float(np.linalg.norm(off, axis=1).max())
    nodes = chains.node_positions(data)[0]
    err = float(np.linalg.norm(nodes - expect[1:-1], axis=1).max())
    assert err < 0.01 * sag, (err, sag)
    at_b, at_a = chains.end_forces(model, data)
    f_b = sol.H * e_h + sol.V * np.array([0.0, 0.0, 1.0])
    f_a = sol.H * e_h + (sol.V + w * L0) * np.array([0.0, 0.0, 1.0])  # the anchor on the cable, negated: toward A
    np.testing.assert_allclose(at_b[0], f_b, atol=0.01 * np.linalg.norm(f_b))
    np.testing.assert_allclose(at_a[0], f_a, atol=0.01 * np.linalg.norm(f_a))
    # and the chain is not the straight cable: the sag is there (> 2 cm at the taut span)
    assert sag > 0.02
