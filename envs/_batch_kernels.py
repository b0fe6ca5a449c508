"""Compiled per-step kernels of the batch engine (:mod:`envs.batch`), vectorised over cars.

Each does for every car what one pass of :meth:`envs.simulator.Drive._advance` does for one,
with the same floating-point operations in the same order, so a car in a batch follows the
trajectory of the same car driven alone bit for bit (``tests/test_batch.py``).
"""

from __future__ import annotations

import os

# the kernels alternate with MuJoCo's own thread pool every physics step: OpenMP threads
# that spin-wait after a parallel loop would take the cores MuJoCo needs (measured: 25-50 %
# slower batches). Only a default: a user's setting wins. Read when numba starts its pool.
os.environ.setdefault("OMP_WAIT_POLICY", "passive")

from numba import njit, prange  # noqa: E402

from damper._kernels import P_MAX_SUBSTEP, P_TABLE_N, dynamic_step, quasi_static_step  # noqa: E402

KIND_DYNAMIC, KIND_QUASI_STATIC, KIND_LINEAR = 0, 1, 2
ERR_NONE, ERR_TYRE, ERR_DAMPER = 0, 1, 2
# per-car scratch of the step in progress, the order of envs.simulator.RECORD
WIDTH = 10

# linear damper: parameters (c_reb, c_comp, soft_ratio, decay over the host step) and
# state (opening, energy, force, velocity), as damper.models.LinearDamper keeps them
LP_REB, LP_COMP, LP_SOFT, LP_DECAY = 0, 1, 2, 3
LS_OPEN, LS_ENERGY, LS_FORCE, LS_VEL = 0, 1, 2, 3


@njit(cache=True)
def linear_step(p, s, velocity, dt, command):
    """:meth:`damper.LinearDamper.step` on arrays (its operations, in its order)."""
    s[LS_OPEN] = command + (s[LS_OPEN] - command) * p[LP_DECAY]
    c = p[LP_REB] if velocity > 0.0 else p[LP_COMP]
    force = c * (1.0 - s[LS_OPEN] * (1.0 - p[LP_SOFT])) * velocity
    s[LS_ENERGY] += 0.5 * dt * (force * velocity + s[LS_FORCE] * s[LS_VEL])
    s[LS_FORCE] = force
    s[LS_VEL] = velocity
    return force


def _pre_step(h, qpos, qvel, ctrl, mocap, per_model, jb, jw, ib, iw, ad, at, mo, kind, states, params, tables,
             set_of, lin_p, lin_s, command, zr, zm, vr, column, steps, k_t, c_t, radius, gap, force, a_rel, a_wheel,
             alive, error, error_x, scratch):
    """Sample each live car's damper at mid-step, set its actuators and its road (before mj_step).

    Hydraulic dampers: each car's state row ``states[c]`` with the parameters and passage
    tables of its parameter set ``set_of[c]`` (shared by the cars that have the same
    damper, so a large homogeneous batch keeps one set of tables in cache).
    """
    half = 0.5 * h
    for c in prange(alive.size):
        if not alive[c]:
            continue
        k = c // per_model
        j = c % per_model
        col = column[c]
        zb = qpos[k, jb[j]]
        zw = qpos[k, jw[j]]
        vb = qvel[k, ib[j]]
        vw = qvel[k, iw[j]]
        x = zb - zw
        v = vb - vw
        f = force[c]
        u = command[c]
        if steps[c] > 0:
            # the force is held over the step: the damper sampled at the step's middle
            v_mid = v + half * a_rel[c]
            x_mid = x + half * v_mid
            if kind != KIND_LINEAR:
                s = set_of[c]
                P = params[s]
                T = tables[s, :, :, :int(P[P_TABLE_N])]
                if kind == KIND_DYNAMIC:
                    f = dynamic_step(states[c], P, T, x_mid, v_mid, h, u, P[P_MAX_SUBSTEP])
                else:
                    f = quasi_static_step(states[c], P, T, x_mid, v_mid, h, u)
            else:
                f = linear_step(lin_p[c], lin_s[c], v_mid, h, u)
            if f != f:
                alive[c] = False
                error[c] = ERR_DAMPER
                error_x[c] = x_mid
                continue
        ctrl[k, ad[j]] = -f
        compression = gap[c] + zr[col, c] - zw
        if compression > 0.0:
            if compression >= radius[c]:
                alive[c] = False
                error[c] = ERR_TYRE
                error_x[c] = compression
                continue
            spring = k_t[c] * compression
            damping = c_t[c] * (vr[col, c] - vw - half * a_wheel[c])
            if damping < -spring:  # the tyre never pulls
                damping = -spring
            ctrl[k, at[j]] = damping
            tyre = spring + damping
        else:
            ctrl[k, at[j]] = 0.0
            tyre = 0.0
        mocap[k, mo[j], 2] = zm[col, c]
        force[c] = f
        row = scratch[c]
        row[0] = zb
        row[1] = zw
        row[2] = vb
        row[3] = vw
        row[6] = x
        row[7] = v
        row[8] = f
        row[9] = tyre


def _post_step(qacc, per_model, ib, iw, alive, a_rel, a_wheel, scratch, steps, column, log, log_u, command,
              record):
    """Read each live car's accelerations after mj_step; log its sample; count its step."""
    for c in prange(alive.size):
        if not alive[c]:
            continue
        k = c // per_model
        j = c % per_model
        ab = qacc[k, ib[j]]
        aw = qacc[k, iw[j]]
        a_rel[c] = ab - aw
        a_wheel[c] = aw
        row = scratch[c]
        row[4] = ab
        row[5] = aw
        if record:
            out = log[c, steps[c]]
            for i in range(WIDTH):
                out[i] = row[i]
            log_u[c, steps[c]] = command[c]
        steps[c] += 1
        column[c] += 1


# each kernel twice: across threads for large batches, in one thread for small ones (where
# waking a thread pool every physics step costs more than the work)
pre_step = njit(parallel=True, cache=True)(_pre_step)
post_step = njit(parallel=True, cache=True)(_post_step)
pre_step_serial = njit(cache=True, nogil=True)(_pre_step)  # nogil: one shard per Python thread
post_step_serial = njit(cache=True, nogil=True)(_post_step)
