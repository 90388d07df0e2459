"""The force pass compiles for an H100 (sm_90) through NVRTC even where no GPU is present (CI), so a CUDA-only code
path (``solver.loads``'s native load, fast math, launch bounds) cannot break the GPU build unnoticed.

Only compilation is checked here (the force pass in two variants and every other Warp module of the solver);
running on CUDA is tests/gpu's and the ``cuda:0`` variants' job.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import warp as wp

from solver.passes import DEFAULT_TUNING, force_pass
from solver.physics.boundary import Dbc
from solver.physics.ddt import FourtakasFull, Molteni
from solver.physics.shifting import NoShifting, ShiftFull
from solver.physics.smoothing import Cubic, Wendland
from solver.physics.viscosity import Artificial, LaminarSps

#: SPHERIC Test 2's variant (3-D, cells of h) and one with every other piece (2-D, cells of 2h)
VARIANTS = {
    "wendland-artificial-molteni-3d": (Wendland, Artificial, Molteni, NoShifting, Dbc, 3, 2),
    "cubic-sps-fourtakas-shifting-2d": (Cubic, LaminarSps, FourtakasFull, ShiftFull, Dbc, 2, 1),
}


def _nvrtc_available() -> bool:
    """Whether this Warp build can compile CUDA code (its NVRTC knows at least one architecture)."""
    wp.init()
    try:
        return int(wp._src.context.runtime.core.wp_nvrtc_supported_arch_count()) > 0
    except AttributeError:  # another Warp version: the probe is not there, so the check cannot run
        return False


@pytest.mark.skipif(not _nvrtc_available(), reason="this Warp build has no CUDA compiler (NVRTC)")
@pytest.mark.parametrize("variant", list(VARIANTS))
def test_force_pass_compiles_for_sm90(tmp_path: Path, variant: str) -> None:
    kernel = force_pass(*VARIANTS[variant], tuning=DEFAULT_TUNING)
    paths = wp.compile_aot_module(kernel.module, arch=90, module_dir=tmp_path, use_ptx=False)
    assert paths and all(Path(p).is_file() and Path(p).stat().st_size > 0 for p in paths)


@pytest.mark.skipif(not _nvrtc_available(), reason="this Warp build has no CUDA compiler (NVRTC)")
@pytest.mark.parametrize("module", ["solver.passes", "solver.neighbours", "solver.timestep", "solver.integrators",
                                    "solver.diagnostics", "solver.inout_kernels", "solver.inout_extrap"])
def test_solver_modules_compile_for_sm90(tmp_path: Path, module: str) -> None:
    """Every other Warp module of the solver (the small per-particle kernels, sort, dt, integrators, zones)."""
    import importlib

    importlib.import_module(module)
    paths = wp.compile_aot_module(module, arch=90, module_dir=tmp_path, use_ptx=False)
    assert paths and all(Path(p).is_file() and Path(p).stat().st_size > 0 for p in paths)
