"""State table: allocation follows the options, bytes/particle budget, code bit fields."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import warp as wp

from solver.state import (
    FIELDS,
    OPTIONS,
    WORK_VIEWS,
    ParticleState,
    active_fields,
    bytes_per_particle,
    code_out,
    code_type,
    fit_problem,
    make_code,
    max_capacity,
)


def test_bytes_per_particle_budget():
    """The Verlet layout (the benchmark's) meets the performance issue's 110 bytes/particle; the others stay < 200."""
    assert bytes_per_particle({"verlet"}) == 100
    assert bytes_per_particle({"symplectic"}) == 124
    assert bytes_per_particle({"symplectic", "shifting"}) < 200


def test_work_views_fit_and_do_not_overlap_within_a_phase():
    """Views of one phase never share bytes; every view lies inside the work block."""
    work = next(f for f in FIELDS if f.name == "work")
    for phase in ("interaction", "radix", "gather", "zones"):
        spans = sorted((v.offset, v.offset + v.nbytes) for v in WORK_VIEWS if phase in v.phases)
        assert all(a[1] <= b[0] for a, b in itertools.pairwise(spans))
        assert spans[-1][1] <= work.nbytes


def test_work_views_alias_the_block(device):
    """posl and the sort permutation share bytes (the point of the block); the keys and the scratch start after the
    permutation's two halves."""
    st = ParticleState(8, {"verlet"}, device)
    assert st.posl.ptr == st.work.ptr == st.sortval.ptr
    assert st.acerho.ptr == st.work.ptr + 16 * 8 and st.viscdt.ptr == st.work.ptr + 32 * 8
    assert st.sortkey.ptr == st.scratch_view(wp.vec3d).ptr == st.work.ptr + 8 * 8
    assert st.sortkey.shape[0] == 16 and st.scratch_view(wp.vec3d).ptr % 8 == 0
    st.upload("posl", np.ones((8, 4), np.float32))
    assert np.all(st.work.numpy().reshape(-1)[:32] == 1.0)
    with pytest.raises(ValueError):
        st.scratch_view(wp.types.vector(length=8, dtype=wp.float32))


def test_largest_case_fits_warp_array_lengths():
    """Warp arrays hold < 2**31 elements: the work block (36 bytes per particle) counted in float32 elements overflowed
    at ~600 M particles (the largest SPHERIC Test 2 on an 80 GB card, 565 M, failed so); in 16-byte elements every
    array and view stays below the limit up to ~950 M, beyond what 80 GB hold at 110 bytes per particle (~730 M)."""
    for opts in ({"verlet"}, {"symplectic", "shifting", "sps"}):
        cap = max_capacity(opts)
        assert cap >= 900_000_000
        st_work = next(f for f in active_fields(opts) if f.name == "work")
        assert -(-cap * st_work.nbytes // 16) < 2**31 and 2 * cap < 2**31
    with pytest.raises(ValueError, match="exceed"):
        ParticleState(max_capacity({"verlet"}) + 1, {"verlet"}, "cpu")  # refused before anything is allocated


def test_fit_problem_refuses_only_what_cannot_fit():
    """A run is refused before any allocation when the state table and the cell array alone exceed the free device
    memory, or the capacity exceeds Warp's array lengths; the message says how much is needed and what to do."""
    opts = {"verlet"}
    n, keys = 565_048_146, 400_000_000  # the dp 0.0011 SPHERIC Test 2 that ran on an 80 GB H100 (63.9 GB peak)
    assert fit_problem(n, opts, keys, 79_000_000_000, "cuda:0") is None
    msg = fit_problem(n, opts, keys, 40_000_000_000, "cuda:0")
    assert msg and "58.10 GB" in msg and "cuda:0 has 40.00 GB free" in msg and "coarser dp" in msg
    assert fit_problem(n, opts, keys, 0, "cpu") is None  # free memory unknown: not checked
    assert "exceed" in fit_problem(max_capacity(opts) + 1, opts, 0, 0, "cpu")


def test_table_consistency():
    names = [f.name for f in FIELDS]
    assert len(names) == len(set(names))
    assert all(f.needed_by in OPTIONS for f in FIELDS)
    assert "velrho_m1" not in [f.name for f in active_fields({"symplectic"})]
    assert "pos_pre" not in [f.name for f in active_fields({"verlet"})]
    with pytest.raises(ValueError):
        active_fields({"nonsense"})


def test_allocation(device):
    st = ParticleState(10, {"verlet", "sps"}, device)
    assert st.has("tau") and st.has("velrho_m1") and not st.has("pos_pre")
    assert st.sortkey.shape[0] == 20 and st.sortval.shape[0] == 20 and st.pos.shape[0] == 10
    assert st.bytes_per_particle == bytes_per_particle({"verlet", "sps"})
    st.n = 3
    st.upload("pos", np.arange(9.0).reshape(3, 3))
    assert np.array_equal(st.download("pos"), np.arange(9.0).reshape(3, 3))


def test_code_fields():
    code = make_code(np.array([0, 1, 3, 3]), block=np.array([0, 1, 2, 3]), zone=np.array([0, 0, 0, 5]))
    assert list(code_type(code)) == [0, 1, 3, 3]
    assert list(code_out(code)) == [0, 0, 0, 0]
    assert (code[3] >> 8) & 0xFF == 5 and code[2] >> 16 == 2
    assert code_out(np.array([3 | (2 << 2)], np.uint32))[0] == 2
