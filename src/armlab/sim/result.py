"""The result of one simulation: a frozen set of named arrays."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from armlab.sim.status import FINISHED

#: Column names of :meth:`SimulationResult.to_pandas`, with their units.
COLUMNS: dict[str, str] = {
    "t": "s",
    "q1": "rad", "q2": "rad", "qd1": "rad/s", "qd2": "rad/s",
    "qdd1": "rad/s^2", "qdd2": "rad/s^2",
    "q1_ref": "rad", "q2_ref": "rad", "qd1_ref": "rad/s", "qd2_ref": "rad/s",
    "qdd1_ref": "rad/s^2", "qdd2_ref": "rad/s^2",
    "e1": "rad", "e2": "rad",
    "tau1": "N m", "tau2": "N m", "tau_nom1": "N m", "tau_nom2": "N m",
    "tau_sw1": "N m", "tau_sw2": "N m",
    "s1": "rad/s", "s2": "rad/s", "d1": "N m", "d2": "N m",
    "dhat1": "N m", "dhat2": "N m",
    "q1_meas": "rad", "q2_meas": "rad", "qd1_meas": "rad/s", "qd2_meas": "rad/s",
    "tau_act1": "N m", "tau_act2": "N m",
}  # fmt: skip


@dataclass(frozen=True, repr=False)
class SimulationResult:
    """Trajectories of one run, sampled at the control instants ``t``.

    A run that did not finish is a result too (as with SciPy's ``solve_ivp``): ``status``
    says how it ended, ``message`` when and in which state, and the arrays stop at the last
    sample before the failure.  With ``record_every`` > 1 the arrays hold every
    ``record_every``-th control instant; ``metrics`` are always those of every sample.

    Attributes
    ----------
    t : (n,) s
    q, qd, qdd : (n, 2) rad, rad/s, rad/s^2 -- the plant's state and acceleration.
    q_ref, qd_ref, qdd_ref : (n, 2) -- the reference.
    tau : (n, 2) N m -- the commanded torque after the torque limit, held until the next
        sample: the torque at the joint unless an actuator or command delay is on (then
        ``tau_applied``).
    tau_nominal, tau_switching : (n, 2) N m -- the controller's split of its command into
        the model-based part and the switching / robust / feedback part.
    s : (n, 2) rad/s -- the sliding variable (NaN for controllers without one).
    disturbance : (n, 2) N m -- the applied external torque d(t).
    estimate : (n, 2) N m -- the controller's estimate of the lumped disturbance (NaN if
        it has none).
    q_meas, qd_meas : (n, 2) rad, rad/s -- what the controller got at each sample: the
        angle and rate after the sensor (quantisation, noise, difference velocity) and the
        measurement delay (:mod:`armlab.model.unmodelled`); ``q`` and ``qd`` without them.
        ``None`` in a result built by hand.
    tau_applied : (n, 2) N m -- the torque applied to the joint at each sample, after the
        command delay, the rate limit and the actuator; ``tau`` (the command after the
        torque limit) without them.  ``None`` in a result built by hand.
    metrics : dict of (2,) arrays -- of every control sample whatever ``record_every`` (see
        :mod:`armlab.metrics`): accumulated in the loop, and the chattering metrics
        (``s_chatter_pp``, ``q_chatter_pp``, ``chatter_frequency``, ``chatter_power``)
        computed after the run from every sample, the angle's from the tracking error (NaN
        when that recording did not fit the memory budget: ``info["chatter_note"]``); NaN
        when the run did not finish.
    status : str -- how the run ended, a text of :mod:`armlab.sim.status`: ``finished``,
        ``diverged`` (non-finite state) or ``state_limit`` (state beyond the limits).
    message : str -- one line: ``"finished: ran to t_final = 20 s"`` or the time (s) and
        state of the failure.
    info : dict -- what was run (plant, controller, reference, rates, seed).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    qdd_ref: np.ndarray
    tau: np.ndarray
    tau_nominal: np.ndarray
    tau_switching: np.ndarray
    s: np.ndarray
    disturbance: np.ndarray
    estimate: np.ndarray
    q_meas: np.ndarray | None = None
    qd_meas: np.ndarray | None = None
    tau_applied: np.ndarray | None = None
    metrics: dict[str, np.ndarray] = field(default_factory=dict)
    status: str = FINISHED
    message: str = FINISHED
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            if isinstance(v, np.ndarray):
                v.setflags(write=False)

    @property
    def success(self) -> bool:
        """True when the run finished (ran to ``t_final`` without diverging)."""
        return self.status == FINISHED

    @property
    def error(self) -> np.ndarray:
        """Tracking error ``e = q_ref - q`` (rad), shape (n, 2)."""
        return self.q_ref - self.q

    def columns(self) -> dict[str, np.ndarray]:
        """All signals as 1-D arrays keyed by the names of :data:`COLUMNS` (``q1_meas``
        ... ``tau_act2``: the measured signals and the torque at the joint, see
        ``q_meas`` and ``tau_applied``)."""
        out: dict[str, np.ndarray] = {"t": self.t}
        pairs = {
            "q": self.q, "qd": self.qd, "qdd": self.qdd, "tau": self.tau,
            "tau_nom": self.tau_nominal, "tau_sw": self.tau_switching, "s": self.s,
            "d": self.disturbance, "dhat": self.estimate, "e": self.error,
            "q_meas": self.q_meas, "qd_meas": self.qd_meas, "tau_act": self.tau_applied,
        }  # fmt: skip
        refs = {"q": self.q_ref, "qd": self.qd_ref, "qdd": self.qdd_ref}
        for name in COLUMNS:
            if name == "t":
                continue
            if name.endswith("_ref"):
                base = name[:-4]
                out[name] = refs[base[:-1]][:, int(base[-1]) - 1]
            elif name.endswith("_meas"):
                a = pairs[name[:-6] + "_meas"]
                if a is not None:  # None in a result built by hand
                    out[name] = a[:, int(name[-6]) - 1]
            else:
                a = pairs[name[:-1]]
                if a is not None:
                    out[name] = a[:, int(name[-1]) - 1]
        return out

    def to_pandas(self):
        """The signals as a :class:`pandas.DataFrame` (one column per :data:`COLUMNS`)."""
        import pandas as pd

        return pd.DataFrame(self.columns())

    def to_csv(self, path: str | Path) -> Path:
        """Write the signals as CSV (header row of :data:`COLUMNS` names).

        Values are written by Arrow's CSV writer in their shortest form that reads back to
        the same float64 (``nan`` / ``inf`` for non-finite values).
        """
        import pyarrow as pa
        import pyarrow.csv as pcsv

        path = Path(path)
        table = pa.Table.from_pydict(self.columns())
        pcsv.write_csv(table, path, pcsv.WriteOptions(quoting_style="none"))
        return path

    def thinned(self, max_points: int) -> SimulationResult:
        """This result with every k-th sample only, at most ``max_points`` samples (for
        plots); metrics, status and message are unchanged (they are those of every sample).
        The arrays are copies, so the full result can be dropped."""
        if max_points < 2:
            raise ValueError(f"`max_points` must be >= 2, got {max_points!r}")
        step = -(-self.t.size // max_points)
        if step <= 1:
            return self
        arrays = {  # copies: a strided view would keep every sample alive
            name: np.ascontiguousarray(getattr(self, name)[::step])
            for name in self.__dataclass_fields__
            if isinstance(getattr(self, name), np.ndarray)
        }
        return replace(self, **arrays)

    def to_parquet(self, path: str | Path) -> Path:
        """Write the signals as Parquet, with ``info`` in the file metadata."""
        import json

        import pyarrow as pa
        import pyarrow.parquet as pq

        path = Path(path)
        table = pa.Table.from_pydict(self.columns())
        meta = {b"armlab.info": json.dumps(self.info, default=str).encode()}
        pq.write_table(table.replace_schema_metadata(meta), path)
        return path

    def summary(self, transient: float | None = None) -> dict[str, np.ndarray]:
        """Metrics recomputed from the recorded arrays by :func:`armlab.metrics.summarize`.

        Parameters
        ----------
        transient : float, optional
            Start of the steady-state window of the ``*_after`` and chattering metrics, s;
            default: the run's own ``sim.transient`` (``info["transient"]``, 5 s in a
            result built by hand without it), the window of :attr:`metrics`.

        Returns
        -------
        dict of str to ndarray, shape (2,)
            Keys and units of :data:`armlab.metrics.METRIC_UNITS`; the angle's chattering is
            that of the tracking error ``q - q_ref``.  From a result thinned by
            ``record_every`` they are those of the kept samples only (:attr:`metrics` are
            those of every sample).
        """
        from armlab.metrics import summarize

        if transient is None:
            transient = float(self.info.get("transient", 5.0))
        phi = np.asarray(self.info.get("boundary", [np.nan, np.nan]), dtype=float)
        return summarize(self.t, self.error, self.tau, self.s, phi, transient=transient)

    def plot(self, *, degrees: bool = True):
        """Figure of angles vs reference, errors, torques and sliding variables.

        In a notebook it shows inline whether or not pyplot was imported
        (:func:`armlab.html.notebook.inline`)."""
        from armlab.html.notebook import inline
        from armlab.plots.result import plot_result

        return inline(plot_result(self, degrees=degrees))

    def __repr__(self) -> str:
        from armlab.html.notebook import short_repr

        return short_repr(self, "result")

    def _repr_html_(self) -> str:
        """Notebook display: status, key metrics with units, parameters, the figure."""
        from armlab.html.notebook import result_html

        return result_html(self)
