"""The compiled loop of the batch engine (:mod:`envs.batch`): many cars, many physics steps.

:func:`run_steps` does for every car of a shard what one pass of
:meth:`envs.simulator.Drive._advance` does for one car, with the same floating-point
operations in the same order, and calls MuJoCo's ``mj_step`` on each of the shard's models
itself (through ctypes, the C function the Python binding wraps), so a whole hold runs
without returning to Python. A car in a batch follows the trajectory of the same car driven
alone bit for bit (``tests/test_batch.py``).
"""

from __future__ import annotations

import ctypes
import glob
import os

# the kernels alternate with MuJoCo's own thread pool every physics step: OpenMP threads
# that spin-wait after a parallel loop would take the cores MuJoCo needs (measured: 25-50 %
# slower batches). Only a default: a user's setting wins. Read when numba starts its pool.
os.environ.setdefault("OMP_WAIT_POLICY", "passive")

import mujoco  # noqa: E402
from numba import njit  # noqa: E402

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




def _load_mj_step():
    """MuJoCo's C ``mj_step(const mjModel*, mjData*)`` from the library the binding loaded."""
    found = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*")) +
                   glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco*.dylib")))
    if not found:
        raise ImportError(f"envs.batch: MuJoCo's C library not found next to {mujoco.__file__}")
    step = ctypes.CDLL(found[0]).mj_step
    step.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    step.restype = None
    return step


mj_step = _load_mj_step()


@njit(cache=False, nogil=True)
def run_steps(steps, chunk, h, model_ptr, data_ptr, qpos, qvel, qacc, ctrl, mocap, per_model, jb, jw, ib, iw, ad,
              at, mo, kind, states, params, tables, set_of, lin_p, lin_s, command, zr, zm, vr, column, count, k_t,
              c_t, radius, gap, force, a_rel, a_wheel, alive, error, error_x, scratch, log, log_u, record):
    """Up to ``steps`` physics steps of a shard's live cars; returns the steps taken.

    Returns early (fewer steps) when a live car has used up its chunk of road input, for the
    caller to refill it. ``qpos`` ... ``mocap`` are per-model lists of the MuJoCo data
    arrays; ``model_ptr`` and ``data_ptr`` the models' and datas' addresses.

    Hydraulic dampers: each car's state row ``states[c]`` with the parameters and passage
    tables of its parameter set ``set_of[c]`` (shared by the cars that have the same damper,
    so a large homogeneous batch keeps one set of tables in cache).
    """
    half = 0.5 * h
    n = alive.size
    for step in range(steps):
        for c in range(n):
            if alive[c] and column[c] >= chunk:
                return step
        # before mj_step: each car's damper at mid-step, its actuators and its road
        for c in range(n):
            if not alive[c]:
                continue
            k = c // per_model
            j = c % per_model
            col = column[c]
            q = qpos[k]
            qd = qvel[k]
            zb = q[jb[j]]
            zw = q[jw[j]]
            vb = qd[ib[j]]
            vw = qd[iw[j]]
            x = zb - zw
            v = vb - vw
            f = force[c]
            u = command[c]
            if count[c] > 0:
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
            u_row = ctrl[k]
            u_row[ad[j]] = -f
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
                u_row[at[j]] = damping
                tyre = spring + damping
            else:
                u_row[at[j]] = 0.0
                tyre = 0.0
            mocap[k][mo[j], 2] = zm[col, c]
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
        for k in range(model_ptr.size):
            mj_step(model_ptr[k], data_ptr[k])
        # after: accelerations, the sample logged, the step counted
        for c in range(n):
            if not alive[c]:
                continue
            k = c // per_model
            j = c % per_model
            acc = qacc[k]
            ab = acc[ib[j]]
            aw = acc[iw[j]]
            a_rel[c] = ab - aw
            a_wheel[c] = aw
            row = scratch[c]
            row[4] = ab
            row[5] = aw
            if record:
                out = log[c, count[c]]
                for i in range(WIDTH):
                    out[i] = row[i]
                log_u[c, count[c]] = command[c]
            count[c] += 1
            column[c] += 1
    return steps
