"""Compiled fast paths against their readable references (lft_twin.laws.fast)."""
from __future__ import annotations

import numpy as np

import pytest

from lft_twin.laws import fast
from lft_twin.laws.fast import relax_speed
from lft_twin.laws.vector_math import AVAILABLE, REASON
from lft_twin.laws.friction import Savkoor
from lft_twin.material import load_material


def _inputs(n: int = 4000, seed: int = 1):
    rng = np.random.default_rng(seed)
    # speeds over 8 decades (below v_min too), pressures over 4 (below p_min too), zeros included
    v = 10.0 ** rng.uniform(-7, 1, n)
    v[:50] = 0.0
    p = 10.0 ** rng.uniform(3, 7, n)
    p[50:100] = 0.0
    return v, p


def test_savkoor_fast_path_equals_reference():
    """Same expression, compiled: equal to 1e-13 relative (libm exp/log/pow against numpy's may
    differ in the last ulp; 1e-13 is some 500 ulp, far below any physical meaning)."""
    law = Savkoor(**load_material("compound_A").savkoor)
    hot = Savkoor(**{**load_material("compound_A").savkoor, "c_temp_per_k": -0.05})  # clips at 0 when hot
    v, p = _inputs()
    for lw in (law, hot):
        for temp in (-5.0, 23.0, 80.0, 300.0):
            ref = lw.mu(v, p, np.full(v.shape, temp))
            out = np.empty_like(v)
            lw.mu_into(out, v, p, temp)
            np.testing.assert_allclose(out, ref, rtol=1e-13, atol=0.0)
    assert np.all(out == 0.0)  # the clipped temperature factor reaches the fast path too


def test_friction_memory_fast_path_equals_reference():
    v, _ = _inputs()
    state = np.random.default_rng(2).uniform(0.0, 0.2, v.size)
    k = 4e-3 / 5e-4  # friction period / memory length, as the quickstart's rates give
    ref = state + (v - state) * -np.expm1(-v * k)
    relax_speed(state, v, k)
    np.testing.assert_allclose(state, ref, rtol=1e-13, atol=1e-300)


needs_libmvec = pytest.mark.skipif(not AVAILABLE, reason=f"libmvec vector maths not usable here: {REASON}")


@needs_libmvec
@pytest.mark.parametrize("n", [1, 3, 4, 7, 256, 4001])
def test_vector_forms_equal_scalar_forms(n):
    """The libmvec forms against the scalar libm loops (libmvec is accurate to 4 ulp: 1e-14
    relative leaves room for the exp(-k log x) form of the pressure factor), every tail length."""
    v, p = _inputs(n=max(n, 1), seed=3)
    law = Savkoor(**load_material("compound_A").savkoor)
    args = (law.mu_s, law.mu_max, law.h, law.v_max_m_per_s, law.p0_pa, law.k, law.v_min_m_per_s, law.p_min_pa,
            law.c_temp_per_k, law.t_ref_c)
    a, b = np.empty(n), np.empty(n)
    fast.savkoor_mu_scalar(a, v, p, 31.0, *args)
    fast.savkoor_mu_vector(b, v, p, 31.0, *args)
    np.testing.assert_allclose(b, a, rtol=1e-14, atol=0.0)
    s0 = np.random.default_rng(4).uniform(0.0, 0.2, n)
    s1 = s0.copy()
    fast.relax_speed_scalar(s0, v, 8.0)
    fast.relax_speed_vector(s1, v, 8.0)
    np.testing.assert_allclose(s1, s0, rtol=1e-14, atol=1e-300)


def test_loops_use_the_vector_forms_where_available():
    assert (fast.savkoor_mu_into is fast.savkoor_mu_vector) == AVAILABLE
    assert (fast.relax_speed is fast.relax_speed_vector) == AVAILABLE
