"""The sensor's reading of one joint at one control sample, for the compiled loops (numba).

:class:`armlab.model.unmodelled.Sensor` describes the sensor; the batch loop
(:mod:`armlab.sim.loop`, extended variant) and the environments' kernel
(:mod:`armlab.gym.kernel`) both read it through :func:`reading`, so that the two give
the same numbers bit for bit (a residual environment with zero action repeats
:func:`armlab.sim.simulate`).  The equations are those of ``docs/model.md``, section 8,
*Sensors*.
"""

from __future__ import annotations

import math

from armlab.numerics import inline_jit


@inline_jit
def reading(q, qd, dq, sq, sr, diff, alpha, vf, qp, zq, zr, k, Tc):
    """Angle (rad) and rate (rad/s) that the sensor reports for one joint at sample ``k``.

    Parameters
    ----------
    q, qd : float
        The joint's true angle (rad) and rate (rad/s).
    dq : float
        Encoder step ``2 pi / counts_per_rev`` (rad); 0 for none.
    sq, sr : float
        Standard deviations of the angle (rad) and rate (rad/s) noise.
    diff : bool
        Report the difference velocity instead of the true rate.
    alpha : float
        The velocity filter's coefficient ``1 - exp(-2 pi f_c Tc)``.
    vf, qp : float
        The filter's output (rad/s) and the measured angle (rad) of the previous sample.
    zq, zr : float
        Standard normal draws of this sample (0 where there is no noise).
    k : int
        Sample index (the filter holds its initial value at ``k = 0``).
    Tc : float
        Control period (s).

    Returns
    -------
    (qm, v, vf)
        Measured angle ``dq floor(q / dq + 1/2) + sq zq`` (rad), reported rate (the
        filter's or the true one, plus ``sr zr``; rad/s), and the filter's new output
        ``vf + alpha ((qm - qp) / Tc - vf)`` (rad/s).  Branch-free: selects only, so that
        an arm loop around it vectorises.
    """
    qm = dq * math.floor(q / dq + 0.5) if dq != 0.0 else q
    qm = qm + sq * zq if sq != 0.0 else qm
    raw = (qm - qp) / Tc
    vf_next = vf + alpha * (raw - vf)
    vf = vf_next if (diff and k > 0) else vf
    v = vf if diff else qd
    v = v + sr * zr if sr != 0.0 else v
    return qm, v, vf
