"""culled's compiled kernel, as numba compiles it: imported by ``aclight.kernels`` only, on
the first call that needs it (importing numba takes about a second).

Module-level functions, so that numba's on-disk cache can find them again in the next
process; ``aclight.kernels`` points the cache at a directory named after the hash of this
file and of the ``physics`` and ``engines.model`` sources the kernel compiles in, because
numba's cache only notices a change of the file that holds the jitted function itself.
"""

from __future__ import annotations

import numba
import numpy as np
from numba.core import types
from numba.extending import overload, register_jitable

from aclight import physics as ph
from aclight.engines import model as mo


@overload(ph.select, jit_options={"error_model": "numpy"})
def _select(condition, if_true, if_false):
    if isinstance(condition, types.Boolean):
        def impl(condition, if_true, if_false):
            return if_true if condition else if_false
        return impl
    return None


opts = {"error_model": "numpy"}
for f in (ph.point_geometry, ph.bake_point_scale, ph.bake_point_channel, ph.hardware_point_scale,
          ph.bake_directional_scale, ph.hardware_directional_scale, ph.cone_passes, ph.bake_point_weight,
          ph.bake_point_gate, ph.bake_point_falloff, ph.hardware_point_gate, ph.hardware_point_falloff):
    register_jitable(**opts)(f)

point_geometry, bake_point_channel = ph.point_geometry, ph.bake_point_channel
bake_point_weight, bake_point_gate, bake_point_falloff = ph.bake_point_weight, ph.bake_point_gate, ph.bake_point_falloff
hardware_point_gate, hardware_point_falloff = ph.hardware_point_gate, ph.hardware_point_falloff
cone_passes = ph.cone_passes
bake_directional_scale, hardware_directional_scale = ph.bake_directional_scale, ph.hardware_directional_scale
sun_scale = ph.sun_scale
BAKE_POINT, BAKE_DIR = mo.FORM_BAKE_POINT, mo.FORM_BAKE_DIRECTIONAL
HW_POINT = mo.FORM_HARDWARE_POINT


to_local, unit_vectors, compose = ph.to_local, ph.unit_vectors, mo.compose
for f in (ph.to_local, ph.unit_vectors, ph.stored_bake, ph.saturate, ph.sun_scale, mo.compose):
    register_jitable(**opts)(f)


@numba.njit(cache=True, error_model="numpy", nogil=True)
def unit_normal(normals, v, i, ok, zero, have_un, un):  # pragma: no cover - compiled
    """N̂ of vertex v (row i of the cell's scratch), once: 0 for a zero or non-finite N."""
    if not have_un[i]:
        ux, uy, uz, _ = unit_vectors(normals[v, 0], normals[v, 1], normals[v, 2])
        if zero[i] or not ok:
            ux, uy, uz = 0.0, 0.0, 0.0
        un[i, 0], un[i, 1], un[i, 2] = ux, uy, uz
        have_un[i] = True


@numba.njit(cache=True, error_model="numpy", nogil=True)
def has_outside_here(cand, nb, in_sum):  # pragma: no cover - compiled
    for j in range(nb):
        if not in_sum[cand[j]]:
            return True
    return False


@numba.njit(cache=True, error_model="numpy", nogil=True)
def kernel(positions, normals, cell_start, rotations, origins, cell_entries, entry_lo, entry_hi, form,
           cell_frame, wrap, min_distance, cone, in_sum, scale, weights, params, r2, block, saturating,
           ambient, sun, composition, total, color, stats):  # pragma: no cover - compiled
    """Cells cell_start[c]:cell_start[c+1] of the vertex rows; cell c evaluates the entries
    cell_entries[entry_lo[c]:entry_hi[c]] (increasing) of one model."""
    cap, quantize, ambient_first, has_outside, final, nan_zero = (
        composition[0], composition[1] != 0, composition[2] != 0, composition[3] != 0, composition[4],
        composition[5] != 0)
    has_sun = sun[6] != 0.0
    n_members = weights.shape[0]
    n_cells = cell_start.size - 1
    width = 0
    for c in range(n_cells):
        width = max(width, cell_start[c + 1] - cell_start[c])
    lp = np.empty((width, 3))
    ln = np.empty((width, 3))
    un = np.empty((width, 3))
    finite = np.empty(width, np.bool_)
    zero = np.empty(width, np.bool_)
    have_un = np.empty(width, np.bool_)
    n_entries = params.shape[0]
    loc = np.empty((n_entries, 3))  # entry positions / headings in the frame they are used in
    cell_cand = np.empty(n_entries, np.int64)
    cand = np.empty(n_entries, np.int64)
    acc = np.empty((n_members, 3))
    out = np.empty(3)
    t = np.empty(3)
    box = np.empty((4, 3))
    soa = np.empty((11, n_entries))
    kind = np.empty(n_entries, np.int64)
    bp = np.empty((12, block))  # a block's vertices: cell-frame P and N, landblock P and N̂
    bs = np.empty((6, block))  # and its sums: light sum, then outside
    normal_ok = np.empty(block, np.bool_)
    pairs = 0
    screened = 0
    for c in range(n_cells):
        v0, v1 = cell_start[c], cell_start[c + 1]
        rot = rotations[c]
        org = origins[c]
        for k in range(3):
            box[0, k], box[1, k], box[2, k], box[3, k] = np.inf, -np.inf, np.inf, -np.inf
        for i in range(v1 - v0):
            v = v0 + i
            px, py, pz = positions[v, 0], positions[v, 1], positions[v, 2]
            qx, qy, qz = normals[v, 0], normals[v, 1], normals[v, 2]
            ok = (np.isfinite(px) and np.isfinite(py) and np.isfinite(pz) and np.isfinite(qx)
                  and np.isfinite(qy) and np.isfinite(qz))
            finite[i] = ok
            a, b, d = to_local(px, py, pz, rot, org)
            lp[i, 0], lp[i, 1], lp[i, 2] = a, b, d
            a, b, d = to_local(qx, qy, qz, rot, None)
            ln[i, 0], ln[i, 1], ln[i, 2] = a, b, d
            # |N| = 0 exactly where |N|² = 0 (sqrt is 0 only at 0); N̂ itself is worked
            # out below, for the vertices whose block needs it
            zero[i] = qx * qx + qy * qy + qz * qz == 0.0
            have_un[i] = False
            # the cell's box (cell frame: rows 0-1; landblock: rows 2-3)
            if ok:
                for k in range(3):
                    box[0, k] = min(box[0, k], lp[i, k])
                    box[1, k] = max(box[1, k], lp[i, k])
                    box[2, k] = min(box[2, k], positions[v, k])
                    box[3, k] = max(box[3, k], positions[v, k])
        # the cell's lights in the frame each entry is evaluated in, and those whose
        # range meets the cell's box
        nc = 0
        for j in range(entry_lo[c], entry_hi[c]):
            e = cell_entries[j]
            f = form[e]
            if f == BAKE_POINT or f == HW_POINT:
                if cell_frame[e]:
                    a, b, d = to_local(params[e, 0], params[e, 1], params[e, 2], rot, org)
                else:
                    a, b, d = params[e, 0], params[e, 1], params[e, 2]
                loc[e, 0], loc[e, 1], loc[e, 2] = a, b, d
                row = 0 if cell_frame[e] else 2
                gap2 = 0.0
                for k in range(3):
                    g = max(max(box[row, k] - loc[e, k], loc[e, k] - box[row + 1, k]), 0.0)
                    gap2 += g * g
                if not gap2 < r2[e]:
                    continue
            elif f == BAKE_DIR:
                a, b, d = to_local(params[e, 8], params[e, 9], params[e, 10], rot, None)
                loc[e, 0], loc[e, 1], loc[e, 2] = a, b, d
            else:
                loc[e, 0], loc[e, 1], loc[e, 2] = params[e, 8], params[e, 9], params[e, 10]
            cell_cand[nc] = e
            nc += 1
        for b0 in range(v0, v1, block):
            b1 = min(v1, b0 + block)
            for k in range(3):
                box[0, k], box[1, k], box[2, k], box[3, k] = np.inf, -np.inf, np.inf, -np.inf
            for v in range(b0, b1):
                if finite[v - v0]:
                    for k in range(3):
                        box[0, k] = min(box[0, k], lp[v - v0, k])
                        box[1, k] = max(box[1, k], lp[v - v0, k])
                        box[2, k] = min(box[2, k], positions[v, k])
                        box[3, k] = max(box[3, k], positions[v, k])
            nb = 0
            for j in range(nc):
                e = cell_cand[j]
                f = form[e]
                if f == BAKE_POINT or f == HW_POINT:
                    row = 0 if cell_frame[e] else 2
                    gap2 = 0.0
                    for k in range(3):
                        g = max(max(box[row, k] - loc[e, k], loc[e, k] - box[row + 1, k]), 0.0)
                        gap2 += g * g
                    if not gap2 < r2[e]:
                        continue
                cand[nb] = e
                nb += 1
            # the common block (retail's): one member, light-sum bake points in the cell
            # frame with the wrap and weight 1, then outside hardware points, no cones:
            # a tight loop over the candidates' parameters laid out side by side
            fast = n_members == 1
            hw_here = False
            for j in range(nb):
                e = cand[j]
                if cone[e]:
                    fast = False
                elif form[e] == BAKE_POINT and cell_frame[e] and wrap[e] and in_sum[e] and weights[0, e] == 1.0:
                    pass
                elif form[e] == HW_POINT and not cell_frame[e] and not in_sum[e]:
                    hw_here = True
                else:
                    fast = False
                if not fast:
                    break
            if fast:
                nblk = b1 - b0
                for j in range(nb):
                    e = cand[j]
                    soa[0, j], soa[1, j], soa[2, j] = loc[e, 0], loc[e, 1], loc[e, 2]
                    soa[3, j], soa[4, j], soa[5, j] = r2[e], params[e, 3], params[e, 4]
                    soa[6, j], soa[7, j], soa[8, j] = params[e, 5], params[e, 6], params[e, 7]
                    soa[9, j], soa[10, j] = min_distance[e], scale[e]
                    kind[j] = 0 if in_sum[e] else 1
                # the block's vertices side by side, one array a coordinate, and its sums:
                # each light is then taken over the whole block in a loop with no branch,
                # which the compiler turns into vector instructions. A pair whose gate fails
                # adds +0.0, which leaves a sum as it was (a sum is never -0.0), so every
                # vertex's sum is exact's, term by term in the same order.
                for i in range(nblk):
                    r = b0 - v0 + i
                    bp[0, i], bp[1, i], bp[2, i] = lp[r, 0], lp[r, 1], lp[r, 2]
                    bp[3, i], bp[4, i], bp[5, i] = ln[r, 0], ln[r, 1], ln[r, 2]
                    for k in range(6):
                        bs[k, i] = 0.0
                if hw_here or has_sun:
                    for i in range(nblk):
                        v = b0 + i
                        r = v - v0
                        unit_normal(normals, v, r, finite[r], zero, have_un, un)
                        bp[6, i], bp[7, i], bp[8, i] = positions[v, 0], positions[v, 1], positions[v, 2]
                        bp[9, i], bp[10, i], bp[11, i] = un[r, 0], un[r, 1], un[r, 2]
                        normal_ok[i] = not zero[r]
                for j in range(nb):
                    lx, ly, lz, reach, intensity = soa[0, j], soa[1, j], soa[2, j], soa[4, j], soa[5, j]
                    c0, c1, c2 = soa[6, j], soa[7, j], soa[8, j]
                    passed = 0
                    if kind[j] == 0:
                        for i in range(nblk):
                            n_dot_d, d2, d = point_geometry(bp[0, i], bp[1, i], bp[2, i], bp[3, i], bp[4, i],
                                                            bp[5, i], lx, ly, lz)
                            w = bake_point_weight(n_dot_d, d, True)
                            g = bake_point_gate(w, d, reach)
                            sc = bake_point_falloff(w, d2, d, reach, intensity)
                            bs[0, i] += bake_point_channel(sc, g, c0)
                            bs[1, i] += bake_point_channel(sc, g, c1)
                            bs[2, i] += bake_point_channel(sc, g, c2)
                            passed += 1 if g else 0
                    else:
                        low, factor = soa[9, j], soa[10, j]
                        for i in range(nblk):
                            n_dot_d, d2, d = point_geometry(bp[6, i], bp[7, i], bp[8, i], bp[9, i], bp[10, i],
                                                            bp[11, i], lx, ly, lz)
                            g = hardware_point_gate(d, reach, normal_ok[i])
                            sc = hardware_point_falloff(n_dot_d, d, intensity, low)
                            bs[3, i] += factor * (sc * c0) if g else 0.0
                            bs[4, i] += factor * (sc * c1) if g else 0.0
                            bs[5, i] += factor * (sc * c2) if g else 0.0
                            passed += 1 if g else 0
                    pairs += passed
                    screened += nblk - passed
                for i in range(nblk):
                    v = b0 + i
                    r = v - v0
                    if not finite[r] or (nan_zero and zero[r]):
                        for k in range(3):
                            total[0, v, k] = np.nan
                            color[0, v, k] = np.nan
                        continue
                    for k in range(3):
                        sk = 0.0
                        if has_sun:
                            sk = sun_scale(un[r, 0], un[r, 1], un[r, 2], sun[0], sun[1], sun[2]) * sun[3 + k]
                        _, tk, ck = compose(bs[k, i], bs[3 + k, i], sk, ambient[k], cap, quantize, ambient_first,
                                            has_outside, final)
                        total[0, v, k] = tk
                        color[0, v, k] = ck
                continue
            for v in range(b0, b1):
                i = v - v0
                if not finite[i] or (nan_zero and zero[i]):
                    for m in range(n_members):
                        for k in range(3):
                            total[m, v, k] = np.nan
                            color[m, v, k] = np.nan
                    continue
                unit_normal(normals, v, i, finite[i], zero, have_un, un)
                acc[:, :] = 0.0
                out[:] = 0.0
                full = False
                wx, wy, wz = positions[v, 0], positions[v, 1], positions[v, 2]
                for j in range(nb):
                    e = cand[j]
                    inside = in_sum[e]
                    if inside and full:
                        continue
                    f = form[e]
                    if f == BAKE_POINT or f == HW_POINT:
                        if cell_frame[e]:
                            px, py, pz, nx, ny, nz = lp[i, 0], lp[i, 1], lp[i, 2], ln[i, 0], ln[i, 1], ln[i, 2]
                        else:
                            px, py, pz, nx, ny, nz = wx, wy, wz, un[i, 0], un[i, 1], un[i, 2]
                        # screening: a pair past the cull radius adds exactly +0.0 (its
                        # gate d < R fails), so only the distance is worked out for it
                        dx, dy, dz = loc[e, 0] - px, loc[e, 1] - py, loc[e, 2] - pz
                        if not dx * dx + dy * dy + dz * dz < r2[e]:
                            screened += 1
                            continue
                        n_dot_d, d2, d = point_geometry(px, py, pz, nx, ny, nz, loc[e, 0], loc[e, 1], loc[e, 2])
                        # a pair whose gate fails adds exactly +0.0 (``select``): skipped
                        if f == BAKE_POINT:
                            w = bake_point_weight(n_dot_d, d, wrap[e])
                            if not bake_point_gate(w, d, params[e, 3]):
                                screened += 1
                                continue
                            pairs += 1
                            s = bake_point_falloff(w, d2, d, params[e, 3], params[e, 4])
                            for k in range(3):
                                t[k] = bake_point_channel(s, True, params[e, 5 + k])
                        else:
                            if not hardware_point_gate(d, params[e, 3], not zero[i]):
                                screened += 1
                                continue
                            pairs += 1
                            sc = hardware_point_falloff(n_dot_d, d, params[e, 4], min_distance[e])
                            for k in range(3):
                                t[k] = sc * params[e, 5 + k]
                    else:
                        pairs += 1
                        if cell_frame[e]:
                            nx, ny, nz = ln[i, 0], ln[i, 1], ln[i, 2]
                        else:
                            nx, ny, nz = un[i, 0], un[i, 1], un[i, 2]
                        n_dot_h = nx * loc[e, 0] + ny * loc[e, 1] + nz * loc[e, 2]
                        if f == BAKE_DIR:
                            sc = bake_directional_scale(n_dot_h, params[e, 4])
                        else:
                            sc = hardware_directional_scale(n_dot_h, params[e, 4],
                                                            (params[e, 11] != 0.0) and not zero[i])
                        for k in range(3):
                            t[k] = sc * params[e, 5 + k]
                    if cone[e]:
                        if not cone_passes(wx - params[e, 13], wy - params[e, 14], wz - params[e, 15],
                                           params[e, 8], params[e, 9], params[e, 10], params[e, 12]):
                            for k in range(3):
                                t[k] = 0.0
                    if inside:
                        for m in range(n_members):
                            w = weights[m, e]
                            if w != 0.0:
                                for k in range(3):
                                    acc[m, k] += w * t[k]
                        if saturating and acc[0, 0] >= 1.0 and acc[0, 1] >= 1.0 and acc[0, 2] >= 1.0:
                            full = True
                    else:
                        for k in range(3):
                            out[k] += scale[e] * t[k]
                for k in range(3):
                    sk = 0.0
                    if has_sun:
                        sk = sun_scale(un[i, 0], un[i, 1], un[i, 2], sun[0], sun[1], sun[2]) * sun[3 + k]
                    for m in range(n_members):
                        _, tk, ck = compose(acc[m, k], out[k], sk, ambient[k], cap, quantize, ambient_first,
                                            has_outside, final)
                        total[m, v, k] = tk
                        color[m, v, k] = ck
    stats[0] += pairs
    stats[1] += screened

