"""The compiled loop of the batch engine (:mod:`qcar.envs.batch`): many cars, many physics steps.

:func:`run_steps` does for every car of a shard what one pass of
:meth:`qcar.envs.simulator.Drive._advance` does for one car, with the same floating-point
operations in the same order, and calls MuJoCo's ``mj_step`` on each of the shard's models
itself (the C function the Python binding wraps, called at its address), so a whole hold runs
without returning to Python. A car in a batch follows the trajectory of the same car driven
alone bit for bit (``tests/test_batch.py``).
"""

from __future__ import annotations

import ctypes
import glob
import hashlib
import os
from pathlib import Path

# the kernels alternate with MuJoCo's own thread pool every physics step: OpenMP threads
# that spin-wait after a parallel loop would take the cores MuJoCo needs (measured: 25-50 %
# slower batches). Only a default: a user's setting wins. Read when numba starts its pool.
os.environ.setdefault("OMP_WAIT_POLICY", "passive")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from llvmlite import ir  # noqa: E402
from numba import njit, types  # noqa: E402
from numba.extending import intrinsic  # noqa: E402

from qcar.damper.compiled import (MAX_SUBSTEP, POSITION, SOURCE_FILES, TABLE_NODES, dynamic_step,  # noqa: E402
                                  linear_step, quasi_static_step, stroke_keeps_chambers, stroke_turn)

# KIND_EXTERNAL: a damper with no compiled step (a Python Damper); single vehicle only: the
# loop stops before a physics step for the caller to step every damper that asked (see EXT_*)
KIND_DYNAMIC, KIND_QUASI_STATIC, KIND_LINEAR, KIND_EXTERNAL = 0, 1, 2, 3
ERR_NONE, ERR_TYRE, ERR_DAMPER, ERR_STROKE = 0, 1, 2, 3
# a failed car's error row: the offending value (compression, mid-step stroke or turn), the
# stroke at the step's start and the mid-step stroke velocity the damper was sampled at
ERRX_VALUE, ERRX_STROKE, ERRX_VELOCITY = 0, 1, 2
# an external damper's exchange row: the mid-step sample asked for, the request flag
# (EXT_ASKED: the loop stopped for it; EXT_GIVEN: the force is in EXT_FORCE) and the force
EXT_STROKE, EXT_VELOCITY, EXT_FLAG, EXT_FORCE = 0, 1, 2, 3
EXT_ASKED, EXT_GIVEN = -1.0, 1.0
# the command series of a run that holds each car's command (its second axis is not the cars')
NO_SERIES = np.zeros((1, 0))
# per-car scratch of the step in progress, the order of qcar.envs.simulator.RECORD
WIDTH = 10

# what a shard's compiled loop reads and writes of each of its MuJoCo models and datas: the
# addresses of these arrays (float64), one row per model (FIELD_* columns): the data's, then
# the model's (the road is the tyre spring's input, its lower spring length; the road body,
# drawn only, is a mocap body)
FIELD_QPOS, FIELD_QVEL, FIELD_QACC, FIELD_CTRL, FIELD_MOCAP, FIELD_TYRE_SPRING = range(6)
DATA_FIELDS = ("qpos", "qvel", "qacc", "ctrl", "mocap_pos")
MODEL_FIELDS = ("tendon_lengthspring",)


def _mj_step_address() -> int:
    """Address of MuJoCo's C ``mj_step(const mjModel*, mjData*)`` in the library the binding loaded."""
    found = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*")) +
                   glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco*.dylib")))
    if not found:
        raise ImportError(f"qcar.envs.batch: MuJoCo's C library not found next to {mujoco.__file__}")
    return ctypes.cast(ctypes.CDLL(found[0]).mj_step, ctypes.c_void_p).value


MJ_STEP = _mj_step_address()


@intrinsic
def _load(typingctx, address, index):
    """Element ``index`` of the float64 array at ``address`` (a MuJoCo data array)."""

    def codegen(context, builder, signature, args):
        base = builder.inttoptr(args[0], ir.DoubleType().as_pointer())
        return builder.load(builder.gep(base, [args[1]]))

    return types.float64(types.int64, types.int64), codegen


@intrinsic
def _store(typingctx, address, index, value):
    """Set element ``index`` of the float64 array at ``address``."""

    def codegen(context, builder, signature, args):
        base = builder.inttoptr(args[0], ir.DoubleType().as_pointer())
        builder.store(args[2], builder.gep(base, [args[1]]))
        return context.get_dummy_value()

    return types.void(types.int64, types.int64, types.float64), codegen


@intrinsic
def _call_step(typingctx, function, model, data):
    """Call ``void f(void*, void*)`` at address ``function``: MuJoCo's mj_step(model, data).

    The addresses are arguments, not constants of the compiled code, so the loop can be
    cached on disk (a ctypes function would bake this process's address into it)."""

    def codegen(context, builder, signature, args):
        void_p = ir.IntType(8).as_pointer()
        fn_type = ir.FunctionType(ir.VoidType(), [void_p, void_p])
        fn = builder.inttoptr(args[0], fn_type.as_pointer())
        builder.call(fn, [builder.inttoptr(args[1], void_p), builder.inttoptr(args[2], void_p)])
        return context.get_dummy_value()

    return types.void(types.int64, types.int64, types.int64), codegen


def _source_fingerprint(*files: Path) -> int:
    """A number that changes whenever one of the source ``files`` changes."""
    digest = hashlib.sha256()
    for path in files:
        digest.update(Path(path).read_bytes())
    return int.from_bytes(digest.digest()[:7], "little")


@njit(cache=True, nogil=True, _nrt=False)
def _stop_vehicle(alive, c, group):
    """Stop car ``c`` and the other corners of its vehicle (cars ``group * g ... + group - 1``)."""
    first = c - c % group
    for other in range(first, min(first + group, alive.size)):
        alive[other] = False


def _define_run_steps(dependencies: int):
    """The loop, compiled with the damper kernels inlined into it and cached on disk.

    numba's cache key holds the loop's own file but not the files of the functions it
    inlines; ``dependencies``, a fingerprint of the damper kernels' sources, is held by the
    loop as a closure variable, whose value the key does hold, so an edited kernel is never
    run from a stale cache.
    """

    @njit(cache=True, nogil=True, _nrt=False)
    def run_steps(steps, chunk, h, mj_step, model_ptr, data_ptr, fields, per_model, group, jb, cb, jw, ib, iw,
                  ad, at, ts, mz, kind, states, params, tables, set_of, command, series, zr, zm, vr,
                  column, count, k_t, c_t, radius, gap, force, a_rel, a_wheel, alive, error, error_x, external,
                  scratch, log, log_u, log_p, record, p0):
        """Up to ``steps`` physics steps of a shard's live cars; returns the steps taken.

        Returns early (fewer steps) when a live car has used up its chunk of road input, for the
        caller to refill it. ``mj_step`` is the address of MuJoCo's C function, ``model_ptr`` and
        ``data_ptr`` those of the shard's models and datas, ``fields[k]`` those of model ``k``'s
        data and model arrays (``DATA_FIELDS``, ``MODEL_FIELDS``), read and written element by
        element; ``ts[j]`` is car ``j``'s tyre tendon in its model and ``mz[j]`` the index of its
        road body's height in the data's ``mocap_pos`` (-1: none, as in a batch's models).

        A "car" is one suspension corner: its body side is ``sum_m cb[c, m] q[jb[j, m]]`` over
        the joints ``jb[j]`` with car ``c``'s own lever arms ``cb[c]`` (a quarter car: its body's slide joint, coefficient 1; a full
        car's corner: heave, pitch and roll with the small-angle lever arms ``1, -x_i, y_i``),
        velocities and accelerations alike over the dofs ``ib[j]``; its wheel is the slide
        joint ``jw[j]`` (dof ``iw[j]``). The cars ``group * g ... group * g + group - 1`` are
        one vehicle: when one of them fails, all of them stop.

        The valve command is ``command[c]``, held, or with ``series`` the road input's own row
        ``zr``'s companion ``series[col, c]`` (a command per step). ``record`` logs each sample
        (``log``, ``log_u``) and, with ``p0 >= 0``, the three chamber pressures at state
        offset ``p0`` (``log_p``). A model whose cars have all stopped is not stepped (a car
        alone keeps the state it failed in; in a model of several cars a failed car is carried
        along with its last forces, its record stopped).

        Dampers: each car's state row ``states[c]`` with the parameters (and, hydraulic, the
        passage tables) of its parameter set ``set_of[c]``, shared by the cars that have the
        same damper, so a large homogeneous batch keeps one set of tables in cache.
        """
        if dependencies < 0:  # never: only puts the fingerprint into the cache key
            return -1
        half = 0.5 * h
        n = alive.size
        for step in range(steps):
            for c in range(n):
                if alive[c] and column[c] >= chunk:
                    return step
            # before mj_step: each car's damper at mid-step, its actuators and its road
            asked = False
            for c in range(n):
                if not alive[c]:
                    continue
                k = c // per_model
                j = c % per_model
                col = column[c]
                q = fields[k, FIELD_QPOS]
                qd = fields[k, FIELD_QVEL]
                zb = cb[c, 0] * _load(q, jb[j, 0])
                vb = cb[c, 0] * _load(qd, ib[j, 0])
                for m in range(1, jb.shape[1]):
                    zb += cb[c, m] * _load(q, jb[j, m])
                    vb += cb[c, m] * _load(qd, ib[j, m])
                zw = _load(q, jw[j])
                vw = _load(qd, iw[j])
                x = zb - zw
                v = vb - vw
                f = force[c]
                u = series[col, c] if series.shape[1] == n else command[c]
                v_mid = x_mid = 0.0
                if count[c] > 0:
                    # the force is held over the step: the damper sampled at the step's middle
                    # (predicted with the last stroke acceleration: second-order coupling)
                    v_mid = v + half * a_rel[c]
                    x_mid = x + half * v_mid
                    if kind == KIND_EXTERNAL:
                        ext = external[c]
                        if ext[EXT_FLAG] != EXT_GIVEN:
                            ext[EXT_STROKE] = x_mid
                            ext[EXT_VELOCITY] = v_mid
                            ext[EXT_FLAG] = EXT_ASKED
                            asked = True
                            continue
                        ext[EXT_FLAG] = 0.0
                        f = ext[EXT_FORCE]
                    elif kind != KIND_LINEAR:
                        s = set_of[c]
                        P = params[s]
                        T = tables[s, :, :, :int(P[TABLE_NODES])]
                        if kind == KIND_DYNAMIC:
                            f = dynamic_step(states[c], P, T, x_mid, v_mid, h, u, P[MAX_SUBSTEP])
                        else:
                            f = quasi_static_step(states[c], P, T, x_mid, v_mid, h, u)
                    else:
                        f = linear_step(states[c], params[set_of[c]], x_mid, v_mid, h, u)
                    if f != f:
                        _stop_vehicle(alive, c, group)
                        error[c] = ERR_DAMPER
                        error_x[c, ERRX_VALUE] = x_mid
                        error_x[c, ERRX_STROKE] = x
                        error_x[c, ERRX_VELOCITY] = v_mid
                        if kind == KIND_DYNAMIC:  # the state still holds the step's start
                            turn = stroke_turn(states[c][POSITION], x_mid, v_mid, h)
                            if not stroke_keeps_chambers(turn, params[set_of[c]]):
                                error[c] = ERR_STROKE
                                error_x[c, ERRX_VALUE] = turn
                        continue
                u_row = fields[k, FIELD_CTRL]
                _store(u_row, ad[j], -f)
                compression = gap[c] + zr[col, c] - zw
                if compression > 0.0:
                    if compression >= radius[c]:
                        _stop_vehicle(alive, c, group)
                        error[c] = ERR_TYRE
                        error_x[c, ERRX_VALUE] = compression
                        error_x[c, ERRX_STROKE] = x
                        error_x[c, ERRX_VELOCITY] = v_mid
                        continue
                    spring = k_t[c] * compression
                    damping = c_t[c] * (vr[col, c] - vw - half * a_wheel[c])
                    if damping < -spring:  # the tyre never pulls
                        damping = -spring
                    _store(u_row, at[j], damping)
                    tyre = spring + damping
                else:
                    _store(u_row, at[j], 0.0)
                    tyre = 0.0
                # the tyre's spring length, where it touches the road: MuJoCo's tyre force is
                # then k_t (gap + z_m - z_w) while positive (the single car's arithmetic)
                _store(fields[k, FIELD_TYRE_SPRING], 2 * ts[j], gap[c] + zm[col, c])
                if mz[j] >= 0:  # the drawn road under the tyre
                    _store(fields[k, FIELD_MOCAP], mz[j], zm[col, c])
                force[c] = f
                command[c] = u
                row = scratch[c]
                row[0] = zb
                row[1] = zw
                row[2] = vb
                row[3] = vw
                row[6] = x
                row[7] = v
                row[8] = f
                row[9] = tyre
            if asked:  # every external damper's sample is asked for at once; the step is redone
                return step
            for k in range(model_ptr.size):
                for c in range(k * per_model, min((k + 1) * per_model, n)):
                    if alive[c]:
                        _call_step(mj_step, model_ptr[k], data_ptr[k])
                        break
            # after: accelerations, the sample logged, the step counted
            for c in range(n):
                if not alive[c]:
                    continue
                k = c // per_model
                j = c % per_model
                acc = fields[k, FIELD_QACC]
                ab = cb[c, 0] * _load(acc, ib[j, 0])
                for m in range(1, ib.shape[1]):
                    ab += cb[c, m] * _load(acc, ib[j, m])
                aw = _load(acc, iw[j])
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
                    if p0 >= 0:
                        pressures = log_p[c, count[c]]
                        state = states[c]
                        for i in range(3):
                            pressures[i] = state[p0 + i]
                count[c] += 1
                column[c] += 1
        return steps
    return run_steps


run_steps = _define_run_steps(_source_fingerprint(*SOURCE_FILES))
