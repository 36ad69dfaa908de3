"""Curve: the result of a frequency-response run, as numpy arrays."""

from __future__ import annotations

import json
from typing import Any, Dict, List, Optional, Tuple

import numpy as np


class Curve:
    """Every branch of one frequency-response curve.

    The arrays hold one entry per point, in the row order of ``frc.csv`` (branch after
    branch, each in the order it was traced). Units: Ω in rad/s, amplitudes in the units of
    the output coordinate (m for displacements).

    Attributes
    ----------
    omega : ndarray
        Ω (rad/s).
    branch : ndarray of int
        Branch index of each point (see :attr:`branches`).
    fold : ndarray of bool
        The point is a fold (turning point).
    kind : list of str
        ``start``, ``regular``, ``fold`` or ``end``.
    newton_iterations, residual : ndarray
        Corrector iterations and the 2-norm of the condensed residual (m).
    outputs : list of str
        The outputs' names.
    amplitude : dict of ndarray
        |first harmonic| of each output (``<name>_a1`` of ``frc.csv``).
    max : dict of ndarray
        max |x(t)| over a period of each output (``<name>_max``).
    harmonics : dict of ndarray
        Fourier coefficients of each output, shape (points, 2H+1), ordered
        ``[x₀, x_c1, x_s1, …, x_cH, x_sH]`` (no ½ on the mean).
    stable : ndarray of bool or None
        Floquet stability of each point (None without stability); False where the
        multipliers could not be computed.
    computed : ndarray of bool
        (With stability) False where the multipliers could not be computed (``frc.csv``
        writes ``not computed`` there, and ``frc.json`` gives the reason).
    max_multiplier, multiplier_error : ndarray or None
        Largest |μ| and its estimated error (NaN where not computed).
    confident : ndarray of bool or None
        False where the label lies within three error estimates of the unit circle.
    columns : dict of ndarray
        The extra columns of the CSV. For a vehicle: ``omega_norm`` (ω/ω_c3), ``gamma_c``
        and ``gamma_b`` (|first harmonic| / x0 of the car-body centroid and the front
        bogie), then the engineering quantities (spring forces in N, coil stresses in Pa,
        accelerations in m/s², Wz, Wb-weighted rms); a speed curve starts with
        ``speed_kmh``.
    crossings : list of dict
        (Speed curves) where a harmonic of the base frequency meets B1–B5 or a surge mode.
    failure : str or None
        Why a continuation stopped early, when it did.
    """

    # Derived from the direct results, computed natively on first use: a curve that is only
    # read for its harmonics or amplitudes does not pay for them.
    _LAZY = ("max", "columns", "figures", "record", "crossings")

    def __init__(self, columns: Dict[str, Any]):
        self._d = dict(columns)
        self._native = self._d.pop("native", None)
        self.failure: Optional[str] = None

    def _full(self) -> Dict[str, Any]:
        """The columns, with the derived ones computed (once)."""
        if self._native is not None:
            self._d.update(self._native.extras())
            self._native = None
        return self._d

    # -- pickling: plain data ----------------------------------------------------------------
    def __getstate__(self):
        return {"d": self._full(), "failure": self.failure}

    def __setstate__(self, s):
        self._d = s["d"]
        self._native = None
        self.failure = s["failure"]

    def __getattr__(self, name):
        d = self.__dict__.get("_d")
        if d is None:
            raise AttributeError(name)
        if name in Curve._LAZY and name not in d:
            d = self._full()
        if name in d and name not in ("record", "figures"):
            return d[name]
        raise AttributeError(name)

    def __len__(self) -> int:
        return len(self._d["omega"])

    def __repr__(self) -> str:
        return (
            f"<railvib.Curve: {len(self)} points on {len(self.branches)} branch(es), "
            f"{int(np.sum(self.fold))} folds, outputs {', '.join(self.outputs)}>"
        )

    @property
    def record(self) -> dict:
        """The content of ``frc.json``: the configuration, the problem, how each branch was
        found and why it stopped, the folds, the stability summary and the statistics."""
        r = self.__dict__.get("_record")
        if r is None:
            r = json.loads(self._full()["record"])
            self.__dict__["_record"] = r
        return r

    @property
    def branches(self) -> List[dict]:
        """One dict per branch: ``branch``, ``origin`` (how it was started), ``found_by``,
        ``stop`` (why it ended), ``points``, ``omega_range``, ``statistics`` and its
        ``bifurcations``."""
        return self.record["branches"]

    @property
    def folds(self) -> List[dict]:
        """The folds: ``omega``, ``branch`` and each output's ``<name>_a1`` and
        ``<name>_max``."""
        return self.record["folds"]

    @property
    def bifurcations(self) -> List[dict]:
        """Bifurcations found from the Floquet multipliers (empty without stability):
        ``branch``, ``label`` (``fold``, ``branch_point``, ``period_doubling``,
        ``neimark_sacker``), ``kind``, ``omega`` (interpolated, rad/s), ``multipliers``
        and ``after`` (the crossing lies between that point of the branch and the next)."""
        out = []
        for b in self.branches:
            for x in b["bifurcations"]:
                out.append({"branch": b["branch"], **x})
        return out

    @property
    def wall_time(self) -> float:
        """Seconds spent building the problem and tracing, post-processing included."""
        return self.record["statistics"]["wall_time_s"]

    def branch_slice(self, b: int) -> slice:
        """The points of branch ``b`` (they are contiguous)."""
        idx = np.flatnonzero(self._d["branch"] == b)
        if idx.size == 0:
            raise IndexError(f"no branch {b}: the curve has {len(self.branches)}")
        return slice(int(idx[0]), int(idx[-1]) + 1)

    def to_pandas(self):
        """A DataFrame with the columns of ``frc.csv``: ``omega``, (vehicle) ``omega_norm``,
        ``gamma_c``, ``gamma_b``, ``<name>_a1`` and ``<name>_max`` per output, ``fold``,
        ``newton_iterations``, ``residual``, ``branch`` and, with stability, ``stable``,
        ``max_multiplier``, ``multiplier_error``, ``truncation_error``, ``confident``."""
        import pandas as pd

        d = self._full()
        cols: Dict[str, Any] = {"omega": d["omega"]}
        cols.update(d["columns"])
        for n in d["outputs"]:
            cols[f"{n}_a1"] = d["amplitude"][n]
            cols[f"{n}_max"] = d["max"][n]
        cols["fold"] = d["fold"]
        cols["newton_iterations"] = d["newton_iterations"]
        cols["residual"] = d["residual"]
        cols["branch"] = d["branch"]
        if d["stable"] is not None:
            cols["stable"] = d["stable"]
            cols["max_multiplier"] = d["max_multiplier"]
            cols["multiplier_error"] = d["multiplier_error"]
            cols["truncation_error"] = d["truncation_error"]
            cols["confident"] = d["confident"]
        return pd.DataFrame(cols)

    def harmonics_frame(self):
        """A DataFrame with the columns of ``frc_harmonics.csv``: ``omega``, ``branch`` and
        ``<name>_0``, ``<name>_c1``, ``<name>_s1``, … per output."""
        import pandas as pd

        d = self._d
        h = d["harmonic_count"]
        cols: Dict[str, Any] = {"omega": d["omega"], "branch": d["branch"]}
        for n in d["outputs"]:
            a = d["harmonics"][n]
            cols[f"{n}_0"] = a[:, 0]
            for k in range(1, h + 1):
                cols[f"{n}_c{k}"] = a[:, 2 * k - 1]
                cols[f"{n}_s{k}"] = a[:, 2 * k]
        return pd.DataFrame(cols)

    @property
    def figures(self) -> List[dict]:
        """The panels of ``frc.png`` as data: title, axis labels and the series (solid or
        dashed stretches with their colour) and markers (folds, bifurcations)."""
        return self._full()["figures"]

    def plot(
        self,
        ax=None,
        *,
        panel: int = 0,
        label: Optional[str] = None,
        color: Any = None,
        legend: bool = True,
    ):
        """Draw the curve with matplotlib as ``frc.png`` draws it: unstable stretches dashed,
        folds circled in red, other bifurcations as purple triangles.

        A vehicle has two panels (``panel=0``: γ_c, ``panel=1``: γ_b against ω/ω_c3); a
        general system has one (every output's first harmonic against Ω). ``label`` and
        ``color`` replace the series' own (to overlay several curves on one axes).
        Returns the axes.
        """
        return plot_figure(self._full()["figures"][panel], ax, label=label, color=color, legend=legend)


def plot_figure(fig: dict, ax=None, *, label=None, color=None, legend: bool = True):
    """Draw one figure of the library's plots (a dict of series and markers, as
    ``Curve.figures`` holds them) on matplotlib axes, as the PNG draws it. Returns the
    axes."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(8, 5))
    seen = set()
    for s in fig["series"]:
        lab = label if label is not None else s["label"]
        c = color if color is not None else tuple(v / 255 for v in s["color"])
        ax.plot(
            s["x"],
            s["y"],
            linestyle="--" if s["dashed"] else "-",
            color=c,
            linewidth=1.5,
            label=None if lab in seen else lab,
        )
        seen.add(lab)
    styles = {
        "circle": dict(marker="o", facecolors="none", edgecolors="red", s=40, zorder=3),
        "triangle": dict(marker="^", color="purple", s=40, zorder=3),
        "cross": dict(marker="x", color="green", s=30, zorder=3),
    }
    for m in fig["markers"]:
        if len(m["x"]) == 0:
            continue
        lab = m["label"] if m["label"] not in seen else None
        ax.scatter(m["x"], m["y"], label=lab, **styles[m["shape"]])
        seen.add(m["label"])
    ax.set_title(fig["title"])
    ax.set_xlabel(fig["x_label"])
    ax.set_ylabel(fig["y_label"])
    if fig["log_y"]:
        ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    if legend:
        ax.legend()
    return ax


class ParamCurve:
    """The response at a fixed frequency against one configuration key, through its folds
    (``railvib continue``).

    Attributes
    ----------
    key : str
        The configuration key continued in (``primary.beta``, ``damping.xi0``, …).
    omega : float
        The fixed frequency Ω (rad/s).
    value : ndarray
        The key's value at each point, in the order traced.
    fold : ndarray of bool
        The point is a fold (a turning point in the key).
    outputs : list of str
        The outputs' names.
    amplitude, max : dict of ndarray
        |first harmonic| and max |x(t)| of each output (``<name>_a1``, ``<name>_max``).
    stable : ndarray of bool or None
        Floquet stability of each point (None without stability).
    failure : str or None
        Why the continuation stopped early, when it did.
    """

    def __init__(self, columns: Dict[str, Any]):
        self._d = dict(columns)
        self.failure: Optional[str] = None

    def __getstate__(self):
        return {"d": self._d, "failure": self.failure}

    def __setstate__(self, s):
        self._d = s["d"]
        self.failure = s["failure"]

    def __getattr__(self, name):
        d = self.__dict__.get("_d")
        if d is not None and name in d and name not in ("record", "figures", "csv"):
            return d[name]
        raise AttributeError(name)

    def __len__(self) -> int:
        return len(self._d["value"])

    def __repr__(self) -> str:
        return (
            f"<railvib.ParamCurve: {len(self)} points in {self.key} at Ω = {self.omega:.6g} "
            f"rad/s, {int(np.sum(self.fold))} folds>"
        )

    @property
    def record(self) -> dict:
        """The content of ``continue.json``."""
        return json.loads(self._d["record"])

    @property
    def folds(self) -> List[dict]:
        """The folds in the key, as ``continue.json`` lists them."""
        return self.record.get("folds", [])

    def to_pandas(self):
        """A DataFrame of ``continue.csv``: the library's own table, read back exactly
        (shortest round-trip decimals)."""
        return _csv_frame(self._d["csv"])

    def plot(self, ax=None, *, label=None, color=None, legend: bool = True):
        """Draw the curve as ``continue.png`` draws it: unstable stretches dashed, folds
        marked. Returns the axes."""
        return plot_figure(self._d["figures"][0], ax, label=label, color=color, legend=legend)


class SpeedMap:
    """An output's amplitude over running speed × wavelength (or × wheel order), with the
    bistable cells marked (``railvib map``).

    Attributes
    ----------
    speed_kmh : ndarray
        The speeds of the columns (km/h).
    rows : ndarray
        The rows' wavelengths (m) or wheel orders.
    row_header : str
        ``wavelength_m`` or ``order``.
    output : str
        The quantity mapped.
    value, min_value : ndarray, shape (rows, speeds)
        The largest and smallest amplitude among the solutions in each cell (m for an
        output, SI units for an engineering quantity).
    solutions, stable_solutions : ndarray, shape (rows, speeds)
        How many solutions each cell has, and of those how many are stable (counted where
        there are two or more).
    not_computed_solutions : ndarray, shape (rows, speeds)
        Of those, how many could not be labelled: their multipliers could not be computed.
    bistable : ndarray of bool, shape (rows, speeds)
        More than one stable solution.
    failures : list of (str or None)
        Per row, why its continuation stopped early, when it did.
    wall_time : float
        Seconds for the whole map.
    """

    def __init__(self, d: Dict[str, Any]):
        self._d = dict(d)

    def __getstate__(self):
        return {"d": self._d}

    def __setstate__(self, s):
        self._d = s["d"]

    def __getattr__(self, name):
        d = self.__dict__.get("_d")
        if d is not None and name in d and name != "csv":
            return d[name]
        raise AttributeError(name)

    @property
    def shape(self) -> Tuple[int, int]:
        """(rows, speeds)."""
        return tuple(self._d["value"].shape)

    def __repr__(self) -> str:
        r, n = self.shape
        return (
            f"<railvib.SpeedMap: {self.output} over {r} {self.row_header} × {n} speeds, "
            f"{int(np.sum(self.bistable))} bistable cells>"
        )

    def to_pandas(self):
        """A DataFrame of ``map.csv`` (one line per cell), read back exactly."""
        return _csv_frame(self._d["csv"])

    def plot(self, ax=None, *, log: bool = True, cmap: str = "viridis"):
        """Draw the map as ``map.png`` draws it: the value in colour (log scale by
        default), bistable cells marked with a white ×. Returns the axes."""
        import matplotlib.colors as mcolors
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        v = np.asarray(self.value, dtype=float)
        positive = v[v > 0]
        norm = None
        if log and positive.size:
            norm = mcolors.LogNorm(vmin=positive.min(), vmax=positive.max())
            v = np.where(v > 0, v, np.nan)
        mesh = ax.pcolormesh(
            self.speed_kmh, self.rows, v, shading="nearest", cmap=cmap, norm=norm
        )
        ax.figure.colorbar(mesh, ax=ax, label=self.output)
        i, j = np.nonzero(self.bistable)
        if i.size:
            ax.plot(
                np.asarray(self.speed_kmh)[j],
                np.asarray(self.rows)[i],
                "x",
                color="white",
                label="bistable",
            )
            ax.legend(loc="upper right")
        ax.set_xlabel("running speed (km/h)")
        ax.set_ylabel("wavelength (m)" if self.row_header == "wavelength_m" else "wheel order")
        return ax


def _csv_frame(data: bytes):
    """A DataFrame of one of the library's CSV tables. Numeric cells go through ``float()``,
    which inverts the writer's shortest round-trip representation exactly (empty cells are
    NaN); a column with any other text stays text."""
    import csv
    import io

    import pandas as pd

    rows = list(csv.reader(io.StringIO(data.decode("utf-8"))))
    header, body = rows[0], rows[1:]
    cols: Dict[str, Any] = {}
    for j, h in enumerate(header):
        cells = [r[j] for r in body]
        try:
            cols[h] = np.array([float(c) if c != "" else np.nan for c in cells])
        except ValueError:
            cols[h] = cells
    return pd.DataFrame(cols)
