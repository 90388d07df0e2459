"""Warp kernels of the inlet/outlet zones: buffer kinematics, classification/refilling, buffer data refresh.

One kernel of each kind serves every zone of a run: zone data live in small device arrays indexed by zone
(:class:`ZoneArgs`), and per-particle work reads the zone index from the particle ``code`` (state.py bit fields).
The order per step follows DualSPHysics 5.4 (inout.md section 3): the integrator step, then
:func:`move_buffer` (x += u dt for buffer particles, which the core integrator leaves alone), then
:func:`classify` (buffer -> fluid on crossing the plane with a conveyor refill at x - W n, fluid -> buffer or
removed on entering a zone, buffer removed behind the back face or above zsurf; the refills are written by
:func:`append_refills` in row order, solver.compaction), then :func:`refresh_buffer` (imposed velocity and density
at t + dt) and the zones' re-sort.

Counters (per zone, int32, summed on the host every step) are the flow accounting of inout.md 4.4 item 2.
"""

# no `from __future__ import annotations`: Warp resolves kernel, func and struct annotations at definition time

import warp as wp

from solver.neighbours import in_box
from solver.physics.profiles import (
    RHO_CONSTANT,
    RHO_EXTRAPOLATED,
    RHO_HYDROSTATIC,
    VEL_GRID,
    VEL_JET,
    VEL_POLY,
    grid_velx,
    hydrostatic_density,
    jet_velocity,
    zone_velocity,
)
from solver.state import (
    DEAD_BIT,
    INACTIVE_BIT,
    OUT_MASK,
    OUT_POS,
    OUT_SHIFT,
    TYPE_FLUID,
    TYPE_MASK,
    ZONE_MASK,
    ZONE_SHIFT,
)

#: code bit marking a buffer particle that entered as returning fluid (deliver mode): its release creates no refill
#: (the conveyor keeps its particle count per column), so a return and its re-release cancel in the accounting.
#: It is the top bit of the zone field (zone values are 1..16), so the particle stays "inout" for the core.
EXTRA_BIT = 0x8000
ZONE_INDEX_MASK = 0x7F00

# per-zone integer options (columns of ZoneArgs.iopt)
OPT_REFILLING = 0
OPT_TREATMENT = 1
OPT_REMOVE = 2
OPT_INPUT_CHECK = 3
OPT_VEL_KIND = 4
OPT_RHO_KIND = 5
OPT_CLAMP = 6
OPT_EXTRA_ON_CONVERT = 7
OPT_ZERO_ABOVE = 8
OPT_BOXLIMIT = 9
OPT_NEW_BLOCK = 10  # mk block index given to particles released into the fluid
OPT_BUFFER_BLOCK = 11  # mk block index of buffer particles
OPT_PROJECT = 12  # 1: buffer displacement projected on n (jet circle)
N_OPT = 13

# per-zone counters (columns of ZoneArgs.counters)
C_CREATED = 0  # buffer particles created by refilling
C_RELEASED = 1  # buffer -> fluid (crossed the plane)
C_CONVERTED = 2  # fluid found in the zone -> buffer (returned)
C_REMOVED_FLUID = 3  # fluid found in the zone deleted (remove treatment, or above zsurf with remove)
C_REMOVED_BACK = 4  # buffer particles deleted behind the back face (outflow of an outlet)
C_REMOVED_ZSURF = 5  # buffer particles deleted above zsurf (remove)
C_RELEASED_EXTRA = 6  # released particles that had entered as returning fluid (deliver mode, no refill)
N_COUNT = 7

TREAT_FREE = 0
TREAT_CONVERT = 1
TREAT_REMOVE = 2


@wp.struct
class ZoneArgs:
    """Zone data of a run on the device (arrays of length nzones)."""

    nzones: int
    plane: wp.array(dtype=wp.vec3d)
    normal: wp.array(dtype=wp.vec3d)
    width: wp.array(dtype=wp.float64)
    bmin: wp.array(dtype=wp.vec3d)
    bmax: wp.array(dtype=wp.vec3d)
    iopt: wp.array2d(dtype=wp.int32)
    coef: wp.array(dtype=wp.vec4)  # (c0, c1, c2, zsurf) of the imposed speed, already scaled (controller, flow)
    center: wp.array(dtype=wp.vec3d)  # centre of the zone points (jet circle)
    jet: wp.array(dtype=wp.vec4)  # (distance, radius / R, dp, 0) of a jet circle
    grid_vals: wp.array(dtype=wp.float32)  # gridveldata velx at the current time, all grid zones back to back
    grid_meta: wp.array(dtype=wp.vec4)  # (x0, z0, dpx, dpz) per zone
    grid_dims: wp.array(dtype=wp.vec3i)  # (offset, nx, nz) per zone
    zs_cols: wp.array(dtype=wp.float32)  # calculated zsurf per gauge column, all zones back to back
    zs_meta: wp.array(dtype=wp.vec4)  # (s0, ds, offset, ncols) per zone; ncols < 2: uniform zsurf (coef[3])
    zs_tan: wp.array(dtype=wp.vec3d)  # horizontal in-plane direction along which the columns are spaced
    counters: wp.array2d(dtype=wp.int32)
    newcount: wp.array(dtype=wp.int32)  # new buffer particles of the step: [0] conveyor refills, [1] advanced refills


@wp.func
def code_zone(c: wp.uint32) -> int:
    """Zone index of a buffer particle, -1 for any other particle."""
    return int((c & wp.uint32(ZONE_INDEX_MASK)) >> wp.uint32(ZONE_SHIFT)) - 1


@wp.func
def is_fluid_ok(c: wp.uint32) -> bool:
    """A fluid particle (buffer or ordinary) that is not excluded, inactive or dead."""
    skip = wp.uint32(OUT_MASK) | wp.uint32(INACTIVE_BIT) | wp.uint32(DEAD_BIT)
    return (c & wp.uint32(TYPE_MASK)) == wp.uint32(TYPE_FLUID) and (c & skip) == wp.uint32(0)


@wp.func
def buffer_zone(c: wp.uint32) -> int:
    """Zone index of a live buffer particle (is_fluid_ok and in a zone), -1 for any other particle."""
    if not is_fluid_ok(c):
        return -1
    return code_zone(c)


@wp.func
def is_ordinary_fluid(c: wp.uint32) -> bool:
    """A live fluid particle outside every inlet/outlet buffer (is_fluid_ok and no zone)."""
    return is_fluid_ok(c) and code_zone(c) < 0


@wp.func
def set_out(c: wp.uint32) -> wp.uint32:
    """Mark excluded (removed at the next sort and written to PartOut as 'position')."""
    return (c & ~wp.uint32(OUT_MASK)) | (wp.uint32(OUT_POS) << wp.uint32(OUT_SHIFT))


@wp.func
def set_ignored(c: wp.uint32) -> wp.uint32:
    """Delete a buffer particle ("ignored", inout.md 2.3 step 7b: behind the back face or above zsurf): dead, so the
    zones' re-sort moves it to the tail, which is cut off there; it never appears in PartOut."""
    return c | wp.uint32(DEAD_BIT)


@wp.func
def make_buffer(c: wp.uint32, zone: int, block: int, extra: bool) -> wp.uint32:
    """Code of a buffer particle of ``zone`` (block index ``block``; ``extra`` sets EXTRA_BIT)."""
    r = (c & ~(wp.uint32(ZONE_MASK) | wp.uint32(EXTRA_BIT) | (wp.uint32(0xFFFF) << wp.uint32(16))))
    r = r | (wp.uint32(zone + 1) << wp.uint32(ZONE_SHIFT)) | (wp.uint32(block) << wp.uint32(16))
    if extra:
        r = r | wp.uint32(EXTRA_BIT)
    return r


@wp.func
def make_fluid(c: wp.uint32, block: int) -> wp.uint32:
    """Code of an ordinary fluid particle of block ``block`` (zone and extra flag cleared)."""
    r = c & ~(wp.uint32(ZONE_MASK) | wp.uint32(EXTRA_BIT) | (wp.uint32(0xFFFF) << wp.uint32(16)))
    return r | (wp.uint32(block) << wp.uint32(16))


@wp.func
def put_buffer_row(pos: wp.array(dtype=wp.vec3d), velrho: wp.array(dtype=wp.vec4), code: wp.array(dtype=wp.uint32),
                   idp: wp.array(dtype=wp.uint32), j: int, x: wp.vec3d, c: wp.uint32, pid: int, rho0: float):
    """Row ``j`` becomes a new buffer particle at ``x`` with code ``c`` and id ``pid``, at rest with density rho0."""
    pos[j] = x
    velrho[j] = wp.vec4(0.0, 0.0, 0.0, rho0)
    code[j] = c
    idp[j] = wp.uint32(pid)


@wp.func
def zsurf_at(zones: ZoneArgs, k: int, x: wp.vec3d) -> float:
    """zsurf of zone k at x: the nearest gauge column's level for a non-uniform calculated zsurf, else coef[3]."""
    m = zones.zs_meta[k]
    nc = int(m[3])
    if nc < 2:
        return zones.coef[k][3]
    s = float(wp.dot(x - zones.plane[k], zones.zs_tan[k]))
    ic = int(wp.round((s - m[0]) / m[1]))
    ic = wp.clamp(ic, 0, nc - 1)
    return zones.zs_cols[int(m[2]) + ic]


@wp.kernel
def move_buffer(pos: wp.array(dtype=wp.vec3d), velrho: wp.array(dtype=wp.vec4), code: wp.array(dtype=wp.uint32),
                n: int, dt: float, zones: ZoneArgs):
    """Prescribed buffer kinematics x += u dt (inout.md 2.4), or x += (u.n) n dt for a jet circle; velocity and
    density are left as imposed."""
    i = wp.tid()
    if i >= n:
        return
    k = buffer_zone(code[i])
    if k < 0:
        return
    vr = velrho[i]
    u = wp.vec3d(wp.float64(vr[0]), wp.float64(vr[1]), wp.float64(vr[2]))
    if zones.iopt[k, OPT_PROJECT] != 0:
        nd = zones.normal[k]
        u = wp.dot(u, nd) * nd
    pos[i] = pos[i] + u * wp.float64(dt)


@wp.kernel
def classify(pos: wp.array(dtype=wp.vec3d), code: wp.array(dtype=wp.uint32), n: int, zones: ZoneArgs,
             refill: wp.array(dtype=wp.int32), refill_code: wp.array(dtype=wp.uint32)):
    """Per-step classification, conversion, deletion and simple refilling (inout.md 2.3, end-of-step positions).

    A released particle that refills its column sets ``refill[i] = 1`` (0 for every other row) and keeps its buffer
    code in ``refill_code[i]``; :func:`append_refills` then creates the new buffer particles in row order
    (solver.compaction), and ``zones.newcount[0]`` counts them for the host.
    """
    i = wp.tid()
    if i >= n:
        return
    refill[i] = 0
    c = code[i]
    if not is_fluid_ok(c):
        return
    x = pos[i]
    k = code_zone(c)
    if k >= 0:
        nrm = zones.normal[k]
        s = -wp.dot(nrm, x - zones.plane[k])
        zok = float(x[2]) <= zsurf_at(zones, k, x)
        if s > zones.width[k]:
            code[i] = set_ignored(c)
            wp.atomic_add(zones.counters, k, C_REMOVED_BACK, 1)
        elif zones.iopt[k, OPT_REMOVE] != 0 and not zok:
            code[i] = set_ignored(c)
            wp.atomic_add(zones.counters, k, C_REMOVED_ZSURF, 1)
        elif s < wp.float64(0.0):
            extra = (c & wp.uint32(EXTRA_BIT)) != wp.uint32(0)
            code[i] = make_fluid(c, zones.iopt[k, OPT_NEW_BLOCK])
            wp.atomic_add(zones.counters, k, C_RELEASED, 1)
            if extra:
                wp.atomic_add(zones.counters, k, C_RELEASED_EXTRA, 1)
            mode = zones.iopt[k, OPT_REFILLING]
            if mode != 2 and (mode == 0 or zok) and not extra:
                refill[i] = 1
                refill_code[i] = c
                wp.atomic_add(zones.newcount, 0, 1)
                wp.atomic_add(zones.counters, k, C_CREATED, 1)
        return
    # ordinary fluid: the first zone (with input check) whose box holds it behind the plane wins
    for kk in range(zones.nzones):
        if zones.iopt[kk, OPT_INPUT_CHECK] == 0:
            continue
        if zones.iopt[kk, OPT_BOXLIMIT] != 0 and not in_box(x, zones.bmin[kk], zones.bmax[kk]):
            continue
        d = wp.dot(zones.normal[kk], x - zones.plane[kk])
        if d >= wp.float64(0.0):
            continue
        zok = float(x[2]) <= zsurf_at(zones, kk, x)
        treat = zones.iopt[kk, OPT_TREATMENT]
        if treat == TREAT_REMOVE or (zones.iopt[kk, OPT_REMOVE] != 0 and not zok):
            code[i] = set_out(c)
            wp.atomic_add(zones.counters, kk, C_REMOVED_FLUID, 1)
        elif treat == TREAT_CONVERT:
            code[i] = make_buffer(c, kk, zones.iopt[kk, OPT_BUFFER_BLOCK], zones.iopt[kk, OPT_EXTRA_ON_CONVERT] != 0)
            wp.atomic_add(zones.counters, kk, C_CONVERTED, 1)
        return


@wp.kernel
def append_refills(pos: wp.array(dtype=wp.vec3d), velrho: wp.array(dtype=wp.vec4), code: wp.array(dtype=wp.uint32),
                   idp: wp.array(dtype=wp.uint32), n: int, next_id: int, rho0: float, zones: ZoneArgs,
                   refill: wp.array(dtype=wp.int32), slot: wp.array(dtype=wp.int32),
                   refill_code: wp.array(dtype=wp.uint32)):
    """The conveyor refills :func:`classify` flagged: row ``n + slot[i]`` gets a buffer particle at x - W n with the
    id ``next_id + slot[i]`` (``slot``: the exclusive prefix sum of ``refill``; the host made room for them)."""
    i = wp.tid()
    if i >= n or refill[i] == 0:
        return
    c = refill_code[i]
    k = code_zone(c)
    put_buffer_row(pos, velrho, code, idp, n + slot[i], pos[i] - zones.width[k] * zones.normal[k],
                   make_buffer(c, k, zones.iopt[k, OPT_BUFFER_BLOCK], False), next_id + slot[i], rho0)


@wp.kernel
def refresh_buffer(pos: wp.array(dtype=wp.vec3d), velrho: wp.array(dtype=wp.vec4), code: wp.array(dtype=wp.uint32),
                   n: int, rho0: float, coef_hydro: float, inv_gamma: float, zones: ZoneArgs):
    """Analytic imposed velocity and density of every buffer particle (inout.md 2.5), at t + dt.

    Extrapolated kinds keep their value here; the ghost-node kernel overwrites them.
    """
    i = wp.tid()
    if i >= n:
        return
    k = buffer_zone(code[i])
    if k < 0:
        return
    x = pos[i]
    z = float(x[2])
    c0 = zones.coef[k]
    coef = wp.vec4(c0[0], c0[1], c0[2], zsurf_at(zones, k, x))
    vr = velrho[i]
    vkind = zones.iopt[k, OPT_VEL_KIND]
    if vkind == VEL_JET:
        nd = zones.normal[k]
        nf = wp.vec3(float(nd[0]), float(nd[1]), float(nd[2]))
        cd = zones.center[k]
        jt = zones.jet[k]
        depth = float(-wp.dot(nd, x - zones.plane[k]))
        u = jet_velocity(wp.vec3(float(x[0]), float(x[1]), float(x[2])), wp.vec3(float(cd[0]), float(cd[1]),
                         float(cd[2])), nf, depth, coef[0], jt[2], jt[0], jt[1])
        vr = wp.vec4(u[0], u[1], u[2], vr[3])
    if vkind == VEL_GRID:
        gd = zones.grid_dims[k]
        vx = grid_velx(float(x[0]), z, zones.grid_vals, gd[0], gd[1], gd[2], zones.grid_meta[k])
        vr = wp.vec4(vx, 0.0, 0.0, vr[3])
    if vkind == VEL_POLY:
        nd = zones.normal[k]
        u = zone_velocity(z, coef, wp.vec3(float(nd[0]), float(nd[1]), float(nd[2])), zones.iopt[k, OPT_ZERO_ABOVE])
        vr = wp.vec4(u[0], u[1], u[2], vr[3])
    kind = zones.iopt[k, OPT_RHO_KIND]
    if kind == RHO_CONSTANT:
        vr = wp.vec4(vr[0], vr[1], vr[2], rho0)
    elif kind == RHO_HYDROSTATIC:
        vr = wp.vec4(vr[0], vr[1], vr[2],
                     hydrostatic_density(z, coef[3], rho0, coef_hydro, inv_gamma, zones.iopt[k, OPT_CLAMP]))
    elif kind == RHO_EXTRAPOLATED and vr[3] <= 0.0:
        vr = wp.vec4(vr[0], vr[1], vr[2], rho0)
    velrho[i] = vr


@wp.kernel
def count_side(pos: wp.array(dtype=wp.vec3d), code: wp.array(dtype=wp.uint32), idp: wp.array(dtype=wp.uint32),
               n: int, point: wp.vec3d, normal: wp.vec3d, lo: wp.vec3d, hi: wp.vec3d, side: wp.array(dtype=wp.int8),
               flux: wp.array(dtype=wp.int32)):
    """Signed crossings of a control plane by ordinary fluid (inout.md 4.5), tracked per particle id.

    ``side[id]`` holds the last side (-1 upstream, +1 downstream, 0 unknown); a particle going from -1 to +1 adds 1
    to ``flux[0]``, from +1 to -1 adds 1 to ``flux[1]``. Only particles inside [lo, hi] are considered (the plane's
    extent); buffer particles are not fluid yet and are skipped.
    """
    i = wp.tid()
    if i >= n:
        return
    if not is_ordinary_fluid(code[i]):
        return
    x = pos[i]
    if not in_box(x, lo, hi):
        return
    d = wp.dot(normal, x - point)
    s = wp.int8(1)
    if d < wp.float64(0.0):
        s = wp.int8(-1)
    j = int(idp[i])
    if j >= side.shape[0]:
        wp.atomic_add(flux, 2, 1)  # id beyond the table: reported, so the caller can size it
        return
    old = side[j]
    if old == wp.int8(-1) and s == wp.int8(1):
        wp.atomic_add(flux, 0, 1)
    elif old == wp.int8(1) and s == wp.int8(-1):
        wp.atomic_add(flux, 1, 1)
    side[j] = s


@wp.kernel
def copy_buffer_velrho(code: wp.array(dtype=wp.uint32), src: wp.array(dtype=wp.vec4), dst: wp.array(dtype=wp.vec4),
                       n: int):
    """dst[i] = src[i] for buffer particles only (Verlet keeps the imposed (u, rho) in its n-1 copy)."""
    i = wp.tid()
    if i >= n:
        return
    if buffer_zone(code[i]) >= 0:
        dst[i] = src[i]


@wp.kernel
def gather_advanced(pos: wp.array(dtype=wp.vec3d), code: wp.array(dtype=wp.uint32), n: int, zones: ZoneArgs,
                    out_pos: wp.array(dtype=wp.vec3d), out_zone: wp.array(dtype=wp.int32),
                    count: wp.array(dtype=wp.int32)):
    """Compact list of the buffer particles of advanced-refilling zones (refilling 2)."""
    i = wp.tid()
    if i >= n:
        return
    k = buffer_zone(code[i])
    if k < 0 or zones.iopt[k, OPT_REFILLING] != 2:
        return
    slot = wp.atomic_add(count, 0, 1)
    if slot < out_pos.shape[0]:
        out_pos[slot] = pos[i]
        out_zone[slot] = k


@wp.kernel
def advanced_refill(qpoints: wp.array(dtype=wp.vec3d), qzone: wp.array(dtype=wp.int32),
                    buf_pos: wp.array(dtype=wp.vec3d), buf_zone: wp.array(dtype=wp.int32), nbuf: int, dp: float,
                    zones: ZoneArgs, due: wp.array(dtype=wp.int32), due_pos: wp.array(dtype=wp.vec3d)):
    """Advanced refilling (inout.md 2.3 step 4): for each plane point Q_k below zsurf, the deepest covered depth
    s_max = max_j [s_j + sqrt(dp^2 - |Q_k - pi_j|^2)] over the zone's buffer particles j whose projection pi_j lies
    within dp of Q_k (dp when none); if s_max < W one particle is due at Q_k - s_max n: ``due[t] = 1`` and its
    position in ``due_pos[t]`` (:func:`append_advanced` creates it; ``zones.newcount[1]`` counts them)."""
    t = wp.tid()
    due[t] = 0
    k = qzone[t]
    q = qpoints[t]
    if float(q[2]) > zsurf_at(zones, k, q):
        return
    nrm = zones.normal[k]
    plane = zones.plane[k]
    dpd = wp.float64(dp)
    smax = wp.float64(-1.0)
    for j in range(nbuf):
        if buf_zone[j] != k:
            continue
        x = buf_pos[j]
        d = x - q
        along = wp.dot(nrm, d)
        rp2 = wp.dot(d, d) - along * along
        if rp2 < dpd * dpd:
            sj = -wp.dot(nrm, x - plane)
            v = sj + wp.sqrt(wp.max(dpd * dpd - rp2, wp.float64(0.0)))
            smax = wp.max(smax, v)
    if smax < wp.float64(0.0):
        smax = dpd
    if smax < zones.width[k]:
        due[t] = 1
        due_pos[t] = q - smax * nrm
        wp.atomic_add(zones.newcount, 1, 1)
        wp.atomic_add(zones.counters, k, C_CREATED, 1)


@wp.kernel
def append_advanced(qzone: wp.array(dtype=wp.int32), nq: int, due: wp.array(dtype=wp.int32),
                    slot: wp.array(dtype=wp.int32), due_pos: wp.array(dtype=wp.vec3d), pos: wp.array(dtype=wp.vec3d),
                    velrho: wp.array(dtype=wp.vec4), code: wp.array(dtype=wp.uint32), idp: wp.array(dtype=wp.uint32),
                    first: int, first_id: int, rho0: float, fluid_code: wp.uint32, zones: ZoneArgs):
    """The particles :func:`advanced_refill` found due, in plane-point order: row ``first + slot[t]``, id
    ``first_id + slot[t]`` (after the step's conveyor refills; the host made room for them)."""
    t = wp.tid()
    if t >= nq or due[t] == 0:
        return
    k = qzone[t]
    put_buffer_row(pos, velrho, code, idp, first + slot[t], due_pos[t],
                   make_buffer(fluid_code, k, zones.iopt[k, OPT_BUFFER_BLOCK], False), first_id + slot[t], rho0)
