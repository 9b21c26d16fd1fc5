"""RVO2's ORCA step for many small simulators at once, in numba (extra ``[fast]``): the
velocities pyrvo's ``RVOSimulator.do_step`` gives the pedestrians of each simulator, bit
for bit, without one Python call per agent (tests/test_batch_env.py compares them).

It follows pyrvo 0.4.3's RVO2 sources (``pyrvo/src/Agent.cc``, ``Vector2.cc``) operation
for operation in float32, as RVO2 computes: neighbours within ``neighbor_dist`` sorted by
squared distance and capped at ``max_neighbors`` (``insertAgentNeighbor``), the agent ORCA
lines, then ``linearProgram2`` and ``linearProgram3``. Vector division is multiplication by
the float32 reciprocal, as ``Vector2::operator/``. Only agents, no static obstacles: worlds
whose pedestrians see walls keep pyrvo. Two neighbours at exactly the same float32 squared
distance are taken in index order, RVO2's k-d tree may take them the other way.
"""

from __future__ import annotations

import numba as nb
import numpy as np

F = np.float32
EPS = F(0.00001)  # RVO_EPSILON
ZERO, HALF, ONE = F(0.0), F(0.5), F(1.0)


@nb.njit(cache=True)
def _det(ax, ay, bx, by):
    return ax * by - ay * bx


@nb.njit(cache=True)
def _lp1(px, py, dx, dy, no, radius, ox, oy, direction_opt, res):
    """linearProgram1 on line ``no`` of (px, py, dx, dy); result in res; False: fails."""
    dot = px[no] * dx[no] + py[no] * dy[no]
    disc = dot * dot + radius * radius - (px[no] * px[no] + py[no] * py[no])
    if disc < ZERO:
        return False
    sq = np.sqrt(disc)
    t_left = -dot - sq
    t_right = -dot + sq
    for i in range(no):
        den = _det(dx[no], dy[no], dx[i], dy[i])
        num = _det(dx[i], dy[i], px[no] - px[i], py[no] - py[i])
        if abs(den) <= EPS:
            if num < ZERO:
                return False
            continue
        t = num / den
        if den >= ZERO:
            t_right = t if t < t_right else t_right
        else:
            t_left = t if t_left < t else t_left
        if t_left > t_right:
            return False
    if direction_opt:
        t = t_right if ox * dx[no] + oy * dy[no] > ZERO else t_left
    else:
        t = dx[no] * (ox - px[no]) + dy[no] * (oy - py[no])
        if t < t_left:
            t = t_left
        elif t > t_right:
            t = t_right
    res[0] = px[no] + t * dx[no]
    res[1] = py[no] + t * dy[no]
    return True


@nb.njit(cache=True)
def _lp2(px, py, dx, dy, count, radius, ox, oy, direction_opt, res):
    """linearProgram2 over the first ``count`` lines: the index of the line that failed,
    or count."""
    if direction_opt:
        res[0], res[1] = ox * radius, oy * radius
    elif ox * ox + oy * oy > radius * radius:
        inv = ONE / np.sqrt(ox * ox + oy * oy)
        res[0], res[1] = (ox * inv) * radius, (oy * inv) * radius
    else:
        res[0], res[1] = ox, oy
    tmp = np.empty(2, np.float32)
    for i in range(count):
        if _det(dx[i], dy[i], px[i] - res[0], py[i] - res[1]) > ZERO:
            tmp[0], tmp[1] = res[0], res[1]
            if not _lp1(px, py, dx, dy, i, radius, ox, oy, direction_opt, res):
                res[0], res[1] = tmp[0], tmp[1]
                return i
    return count


@nb.njit(cache=True)
def _lp3(px, py, dx, dy, count, begin, radius, res):
    """linearProgram3 with no obstacle lines."""
    distance = ZERO
    qx, qy = np.empty(count, np.float32), np.empty(count, np.float32)
    ex, ey = np.empty(count, np.float32), np.empty(count, np.float32)
    tmp = np.empty(2, np.float32)
    for i in range(begin, count):
        if _det(dx[i], dy[i], px[i] - res[0], py[i] - res[1]) > distance:
            k = 0
            for j in range(i):
                dt = _det(dx[i], dy[i], dx[j], dy[j])
                if abs(dt) <= EPS:
                    if dx[i] * dx[j] + dy[i] * dy[j] > ZERO:
                        continue
                    qx[k] = HALF * (px[i] + px[j])
                    qy[k] = HALF * (py[i] + py[j])
                else:
                    s = _det(dx[j], dy[j], px[i] - px[j], py[i] - py[j]) / dt
                    qx[k] = px[i] + s * dx[i]
                    qy[k] = py[i] + s * dy[i]
                wx, wy = dx[j] - dx[i], dy[j] - dy[i]
                inv = ONE / np.sqrt(wx * wx + wy * wy)
                ex[k], ey[k] = wx * inv, wy * inv
                k += 1
            tmp[0], tmp[1] = res[0], res[1]
            if _lp2(qx, qy, ex, ey, k, radius, -dy[i], dx[i], True, res) < k:
                res[0], res[1] = tmp[0], tmp[1]
            distance = _det(dx[i], dy[i], px[i] - res[0], py[i] - res[1])


@nb.njit(cache=True)
def _neighbours(a, lo, hi, pos, range_sq, max_nb):
    """Agent a's neighbours among lo..hi, nearest first, and how many (RVO2's
    computeNeighbors: insertAgentNeighbor on candidates in index order)."""
    nb_d = np.empty(max_nb, np.float32)
    nb_j = np.empty(max_nb, np.int64)
    size = 0
    rsq = range_sq
    for b in range(lo, hi):
        if b == a:
            continue
        ddx, ddy = pos[a, 0] - pos[b, 0], pos[a, 1] - pos[b, 1]
        d2 = ddx * ddx + ddy * ddy
        if d2 < rsq:
            if size < max_nb:
                size += 1
            i = size - 1
            while i != 0 and d2 < nb_d[i - 1]:
                nb_d[i], nb_j[i] = nb_d[i - 1], nb_j[i - 1]
                i -= 1
            nb_d[i], nb_j[i] = d2, b
            if size == max_nb:
                rsq = nb_d[size - 1]
    return nb_j, size


@nb.njit(cache=True)
def _agent(a, lo, hi, pos, vel, pref, radius, max_speed, range_sq, max_nb, inv_th, inv_ts,
           out):
    """One agent's new velocity (RVO2's computeNeighbors + computeNewVelocity)."""
    nb_j, size = _neighbours(a, lo, hi, pos, range_sq, max_nb)
    px, py = np.empty(size, np.float32), np.empty(size, np.float32)
    dx, dy = np.empty(size, np.float32), np.empty(size, np.float32)
    vx, vy = vel[a, 0], vel[a, 1]
    for k in range(size):
        b = nb_j[k]
        rx, ry = pos[b, 0] - pos[a, 0], pos[b, 1] - pos[a, 1]
        wvx, wvy = vx - vel[b, 0], vy - vel[b, 1]
        dist_sq = rx * rx + ry * ry
        cr = radius[a] + radius[b]
        cr_sq = cr * cr
        if dist_sq > cr_sq:
            wx, wy = wvx - inv_th * rx, wvy - inv_th * ry
            wl_sq = wx * wx + wy * wy
            dot = wx * rx + wy * ry
            if dot < ZERO and dot * dot > cr_sq * wl_sq:
                wl = np.sqrt(wl_sq)
                inv = ONE / wl
                ux, uy = wx * inv, wy * inv
                dx[k], dy[k] = uy, -ux
                s = cr * inv_th - wl
                gx, gy = s * ux, s * uy
            else:
                leg = np.sqrt(dist_sq - cr_sq)
                inv = ONE / dist_sq
                if _det(rx, ry, wx, wy) > ZERO:
                    dx[k] = (rx * leg - ry * cr) * inv
                    dy[k] = (rx * cr + ry * leg) * inv
                else:
                    dx[k] = -(rx * leg + ry * cr) * inv
                    dy[k] = -(-rx * cr + ry * leg) * inv
                dp = wvx * dx[k] + wvy * dy[k]
                gx, gy = dp * dx[k] - wvx, dp * dy[k] - wvy
        else:
            wx, wy = wvx - inv_ts * rx, wvy - inv_ts * ry
            wl = np.sqrt(wx * wx + wy * wy)
            inv = ONE / wl
            ux, uy = wx * inv, wy * inv
            dx[k], dy[k] = uy, -ux
            s = cr * inv_ts - wl
            gx, gy = s * ux, s * uy
        px[k], py[k] = vx + HALF * gx, vy + HALF * gy
    res = np.empty(2, np.float32)
    fail = _lp2(px, py, dx, dy, size, max_speed[a], pref[a, 0], pref[a, 1], False, res)
    if fail < size:
        _lp3(px, py, dx, dy, size, fail, max_speed[a], res)
    out[0], out[1] = res[0], res[1]


@nb.njit(cache=True)
def orca_velocities(pos, vel, pref, radius, max_speed, ptr, members, neighbor_dist,
                    max_neighbors, time_horizon, dt):
    """New velocities (float64, as pyrvo returns them) of the first ``members`` agents of
    each simulator c, whose agents are rows ptr[c]..ptr[c+1] of the float64 inputs (each
    converted to float32 as pyrvo converts what it is given)."""
    p32, v32, w32 = pos.astype(np.float32), vel.astype(np.float32), pref.astype(np.float32)
    r32, s32 = radius.astype(np.float32), max_speed.astype(np.float32)
    nd = F(neighbor_dist)
    range_sq = nd * nd
    inv_th = ONE / F(time_horizon)
    inv_ts = ONE / F(dt)
    K = len(ptr) - 1
    out = np.empty((K * members, 2))
    res = np.empty(2, np.float32)
    for c in range(K):
        for a in range(members):
            row = ptr[c] + a
            _agent(row, ptr[c], ptr[c + 1], p32, v32, w32, r32, s32, range_sq,
                   max_neighbors, inv_th, inv_ts, res)
            out[c * members + a, 0] = res[0]
            out[c * members + a, 1] = res[1]
    return out
