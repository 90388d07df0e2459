"""Read-only loads of contiguous 1-D state arrays in the neighbour loops, without Warp's general indexing, and a
reciprocal the CUDA compiler cannot move into those loops (native snippets, CUDA and CPU branches; CI compiles
the CUDA side for sm_90, tests/unit/solver/test_cuda_build.py).

Warp's ``arr[i]`` wraps negative indices and multiplies by the run-time stride in 64 bits (about ten integer
instructions on CUDA) and reads a ``vec4`` as separate 32-bit words. The force pass reads ~650 candidate positions
and ~260 neighbour velocities per particle and step, and its SASS showed that index arithmetic as a quarter of a
candidate's instructions. Every state array is a contiguous 1-D allocation (``solver.state``: its own allocation or
a view of the work block at a 16-byte multiple), so ``data[i]`` is the same element; on CUDA it is one 128-bit load
through the read-only cache. The callers never pass a negative or out-of-range index.
"""

# no `from __future__ import annotations`: Warp resolves the native function's annotations at definition time
import warp as wp

_LOAD_VEC4 = """
#if defined(__CUDA_ARCH__)
    const float4 v = __ldg(reinterpret_cast<const float4*>(arr.data) + i);
    return wp::vec4(v.x, v.y, v.z, v.w);
#else
    return arr.data[i];
#endif
"""


@wp.func_native(_LOAD_VEC4)
def load_vec4(arr: wp.array(dtype=wp.vec4), i: int) -> wp.vec4:
    """``arr[i]`` of a contiguous array, 0 <= i < len(arr) (one 128-bit read-only load on CUDA)."""


_LOAD_I32 = """
#if defined(__CUDA_ARCH__)
    return __ldg(arr.data + i);
#else
    return arr.data[i];
#endif
"""


@wp.func_native(_LOAD_I32)
def load_i32(arr: wp.array(dtype=wp.int32), i: int) -> int:
    """``arr[i]`` of a contiguous int32 array, 0 <= i < len(arr) (the cell-begin array: six loads per stencil row)."""


def check_contiguous(*arrays: wp.array) -> None:
    """Raise if an array given to :func:`load_vec4` / :func:`load_i32` is not a contiguous 1-D array (a programming
    error)."""
    for a in arrays:
        if a is not None and (a.ndim != 1 or not a.is_contiguous):
            raise ValueError(f"solver.loads needs contiguous 1-D arrays, got shape {a.shape} strides {a.strides}")
        if a is not None and a.dtype == wp.vec4 and a.ptr is not None and a.ptr % 16 != 0:
            raise ValueError("solver.loads.load_vec4 needs 16-byte aligned arrays (one 128-bit load on CUDA)")


_RECIP_ONCE = """
#if defined(__CUDA_ARCH__)
    float r;
    asm volatile("rcp.approx.ftz.f32 %0, %1;" : "=f"(r) : "f"(x));
    return r;
#else
    return 1.0f / x;
#endif
"""


@wp.func_native(_RECIP_ONCE)
def recip_once(x: float) -> float:
    """1/x computed where it is written, once: NVRTC otherwise recomputes a particle's 1/rho_a inside the neighbour
    loop at every neighbour (a special-function op each) instead of keeping it in a register."""
