"""Ghost-node extrapolation of buffer density/velocity (imposerhop 2, imposevelocity 2; inout.md 2.6).

For a buffer particle at depth s the ghost node is its mirror x_g = x + 2 s n across the inlet plane. Ordinary
fluid within 2h of x_g gives a Shepard (zeroth-order) value, or a first-order corrected value where the moment
matrix is well conditioned (|det A| >= determlimit):

    [ sum V W        sum V dx^T W    ] [ phi_g  ]   [ sum V phi W  ]
    [ sum V gradW    sum V gradW dx^T] [ grad_g ] = [ sum V phi gradW ],   dx = x_j - x_g, V = m / rho_j

and phi_p = phi_g + grad_g . (x_p - x_g) (2-D uses x and z: a 3x3 system; 3-D 4x4).

The fluid near the zones is gathered into a small array each step, in row order (solver.compaction: the sums over
it are then the same on every run), and indexed with a Warp ``HashGrid`` of cell 2h, so the query needs no access
to the core's cell lists (which are stale once particles are appended and removed after the sort), and costs time
only near the zones. Accumulation is in float32 (``extrapolatemode`` 1 and 2;
mode 3 "double" is computed in single precision too, which is stated in docs/INOUT.md).
"""

# no `from __future__ import annotations`: Warp resolves kernel, func and struct annotations at definition time
import warp as wp

from solver.inout_kernels import OPT_RHO_KIND, OPT_VEL_KIND, ZoneArgs, buffer_zone, is_ordinary_fluid
from solver.neighbours import in_any_box
from solver.physics.profiles import RHO_EXTRAPOLATED, VEL_EXTRAPOLATED


@wp.kernel
def flag_near(pos: wp.array(dtype=wp.vec3d), code: wp.array(dtype=wp.uint32), n: int,
              gmin: wp.array(dtype=wp.vec3d), gmax: wp.array(dtype=wp.vec3d), nzones: int,
              flag: wp.array(dtype=wp.int32), count: wp.array(dtype=wp.int32)):
    """Flag ordinary fluid inside any zone's ghost region (mirror of the zone, widened by 2h) and count it."""
    i = wp.tid()
    if i >= n:
        return
    flag[i] = 0
    if is_ordinary_fluid(code[i]) and in_any_box(pos[i], gmin, gmax, nzones):
        flag[i] = 1
        wp.atomic_add(count, 0, 1)


@wp.kernel
def gather_near(pos: wp.array(dtype=wp.vec3d), velrho: wp.array(dtype=wp.vec4), n: int,
                flag: wp.array(dtype=wp.int32), slot: wp.array(dtype=wp.int32),
                out_pos: wp.array(dtype=wp.vec3), out_vr: wp.array(dtype=wp.vec4)):
    """Copy the flagged fluid to a compact list in row order (``slot``: exclusive prefix sum of ``flag``)."""
    i = wp.tid()
    if i >= n or flag[i] == 0:
        return
    x = pos[i]
    out_pos[slot[i]] = wp.vec3(float(x[0]), float(x[1]), float(x[2]))
    out_vr[slot[i]] = velrho[i]


_CACHE: dict = {}


def extrapolate_kernel(smoothing: type, dim: int):
    """Build (once per smoothing kernel and dimension) the ghost-node extrapolation kernel."""
    key = (smoothing.name, dim)
    if key in _CACHE:
        return _CACHE[key]
    w_fn = smoothing.w
    fac_fn = smoothing.fac
    Params = smoothing.Params
    is2d = dim == 2

    @wp.kernel(module="unique")
    def extrapolate(pos: wp.array(dtype=wp.vec3d), velrho: wp.array(dtype=wp.vec4), code: wp.array(dtype=wp.uint32),
                    n: int, zones: ZoneArgs, grid: wp.uint64, near_pos: wp.array(dtype=wp.vec3),
                    near_vr: wp.array(dtype=wp.vec4), kp: Params, kernel_size: float, mass: float,
                    determlimit: float):
        i = wp.tid()
        if i >= n:
            return
        k = buffer_zone(code[i])
        if k < 0:
            return
        do_rho = zones.iopt[k, OPT_RHO_KIND] == RHO_EXTRAPOLATED
        do_vel = zones.iopt[k, OPT_VEL_KIND] == VEL_EXTRAPOLATED
        if not do_rho and not do_vel:
            return
        xd = pos[i]
        nd = zones.normal[k]
        s = -wp.dot(nd, xd - zones.plane[k])
        xp = wp.vec3(float(xd[0]), float(xd[1]), float(xd[2]))
        nrm = wp.vec3(float(nd[0]), float(nd[1]), float(nd[2]))
        xg = xp + 2.0 * float(s) * nrm
        ks2 = kernel_size * kernel_size
        # moment matrix (shared by every quantity) and right-hand sides for rho, ux, uy, uz
        a = wp.mat44(0.0)
        b_rho = wp.vec4(0.0)
        b_ux = wp.vec4(0.0)
        b_uy = wp.vec4(0.0)
        b_uz = wp.vec4(0.0)
        query = wp.hash_grid_query(grid, xg, kernel_size)
        j = int(0)  # noqa: RUF046, UP018 - a dynamic Warp variable, updated by hash_grid_query_next
        while wp.hash_grid_query_next(query, j):
            dxv = near_pos[j] - xg  # x_j - x_g
            r2 = wp.dot(dxv, dxv)
            if r2 > ks2 or r2 < 1.0e-18:
                continue
            r = wp.sqrt(r2)
            wv = wp.static(w_fn)(r, kp)
            fr = wp.static(fac_fn)(r, kp)
            g = -fr * dxv  # grad wrt x_g of W(x_g - x_j) = F (x_g - x_j)
            vr = near_vr[j]
            vol = mass / vr[3]
            if wp.static(is2d):
                row = wp.vec4(wv, dxv[0] * wv, dxv[2] * wv, 0.0)
                a = a + vol * wp.mat44(row[0], row[1], row[2], 0.0,
                                       g[0], dxv[0] * g[0], dxv[2] * g[0], 0.0,
                                       g[2], dxv[0] * g[2], dxv[2] * g[2], 0.0,
                                       0.0, 0.0, 0.0, 0.0)
                q = wp.vec4(wv, g[0], g[2], 0.0)
            else:
                a = a + vol * wp.mat44(wv, dxv[0] * wv, dxv[1] * wv, dxv[2] * wv,
                                       g[0], dxv[0] * g[0], dxv[1] * g[0], dxv[2] * g[0],
                                       g[1], dxv[0] * g[1], dxv[1] * g[1], dxv[2] * g[1],
                                       g[2], dxv[0] * g[2], dxv[1] * g[2], dxv[2] * g[2])
                q = wp.vec4(wv, g[0], g[1], g[2])
            b_rho = b_rho + mass * q
            b_ux = b_ux + vol * vr[0] * q
            b_uy = b_uy + vol * vr[1] * q
            b_uz = b_uz + vol * vr[2] * q
        sumw = a[0, 0]
        if sumw <= 0.0:
            return  # no fluid near the ghost node: keep the previous value
        vr_i = velrho[i]
        rho = vr_i[3]
        ux = vr_i[0]
        uy = vr_i[1]
        uz = vr_i[2]
        first = False
        dpg = xp - xg
        if wp.static(is2d):
            m3 = wp.mat33(a[0, 0], a[0, 1], a[0, 2], a[1, 0], a[1, 1], a[1, 2], a[2, 0], a[2, 1], a[2, 2])
            det = wp.determinant(m3)
            if wp.abs(det) >= determlimit:
                first = True
                inv = wp.inverse(m3)
                d3 = wp.vec3(1.0, dpg[0], dpg[2])
                rho = wp.dot(inv * wp.vec3(b_rho[0], b_rho[1], b_rho[2]), d3)
                ux = wp.dot(inv * wp.vec3(b_ux[0], b_ux[1], b_ux[2]), d3)
                uz = wp.dot(inv * wp.vec3(b_uz[0], b_uz[1], b_uz[2]), d3)
                uy = 0.0
        else:
            det = wp.determinant(a)
            if wp.abs(det) >= determlimit:
                first = True
                inv = wp.inverse(a)
                d4 = wp.vec4(1.0, dpg[0], dpg[1], dpg[2])
                rho = wp.dot(inv * b_rho, d4)
                ux = wp.dot(inv * b_ux, d4)
                uy = wp.dot(inv * b_uy, d4)
                uz = wp.dot(inv * b_uz, d4)
        if not first:
            rho = b_rho[0] / sumw
            ux = b_ux[0] / sumw
            uy = b_uy[0] / sumw
            uz = b_uz[0] / sumw
            if wp.static(is2d):
                uy = 0.0
        if do_rho:
            vr_i = wp.vec4(vr_i[0], vr_i[1], vr_i[2], rho)
        if do_vel:
            vr_i = wp.vec4(ux, uy, uz, vr_i[3])
        velrho[i] = vr_i

    _CACHE[key] = extrapolate
    return extrapolate


def gauge_kernel(smoothing: type):
    """Build (once per smoothing kernel) the calculated-zsurf gauge: sum_j V_j W(x_g - x_j) at gauge points."""
    key = ("gauge", smoothing.name)
    if key in _CACHE:
        return _CACHE[key]
    w_fn = smoothing.w
    Params = smoothing.Params

    @wp.kernel(module="unique")
    def gauge(points: wp.array(dtype=wp.vec3), grid: wp.uint64, near_pos: wp.array(dtype=wp.vec3),
              near_vr: wp.array(dtype=wp.vec4), kp: Params, kernel_size: float, mass: float,
              out: wp.array(dtype=wp.float32)):
        i = wp.tid()
        xg = points[i]
        ks2 = kernel_size * kernel_size
        s = float(0.0)  # noqa: UP018 - a dynamic Warp variable
        query = wp.hash_grid_query(grid, xg, kernel_size)
        j = int(0)  # noqa: RUF046, UP018 - a dynamic Warp variable, updated by hash_grid_query_next
        while wp.hash_grid_query_next(query, j):
            dxv = near_pos[j] - xg
            r2 = wp.dot(dxv, dxv)
            if r2 > ks2:
                continue
            s += mass / near_vr[j][3] * wp.static(w_fn)(wp.sqrt(r2), kp)
        out[i] = s

    _CACHE[key] = gauge
    return gauge
