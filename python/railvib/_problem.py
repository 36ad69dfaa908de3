"""Problems: a vehicle or a general system, loaded from a file, a dict or numpy arrays."""

from __future__ import annotations

import json
import math
import os
from typing import Any, Callable, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _railvib
from ._curve import Curve, ParamCurve, SpeedMap
from ._errors import ContinuationStopped, Interrupted

ProgressCallback = Callable[[float, float, int], Any]


def _toml_literal(value: Any) -> str:
    """A Python value as the right-hand side of a CLI override (``--set key=value``)."""
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_literal(v) for v in value) + "]"
    raise TypeError(f"cannot use {type(value).__name__} as an override value")


def _overrides(set: Optional[Union[Mapping[str, Any], Sequence[str]]]) -> list:
    if set is None:
        return []
    if isinstance(set, Mapping):
        return [f"{k}={_toml_literal(v)}" for k, v in set.items()]
    return [str(s) for s in set]


def _plain(obj: Any) -> Any:
    """numpy arrays, numpy scalars and scipy.sparse matrices as plain lists and numbers."""
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if hasattr(obj, "toarray") and hasattr(obj, "nnz"):  # scipy.sparse, converted to dense
        return _matrix(obj)
    if isinstance(obj, np.ndarray):
        if obj.ndim == 2 and obj.dtype.kind in "fiu":
            return _matrix(obj)
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    return obj


def _matrix(a: Any) -> list:
    """A square matrix (numpy array or scipy.sparse) as rows of floats; dense, as the
    library's solvers are."""
    if hasattr(a, "toarray"):
        a = a.toarray()
    a = np.ascontiguousarray(np.asarray(a, dtype=np.float64))
    if a.ndim != 2:
        raise ValueError(f"a matrix must be 2-D, got shape {a.shape}")
    return _railvib.matrix_rows(a)


class Problem:
    """A resolved configuration: a vehicle or a general system, ready to run.

    Make one with :func:`railvib.load`, :class:`railvib.Vehicle` or :class:`railvib.System`.
    A problem pickles (its resolved configuration travels as TOML text), so it can be sent
    to worker processes.
    """

    def __init__(self, native: "_railvib.NativeProblem"):
        self._native = native

    # -- pickling -------------------------------------------------------------------------
    def __getstate__(self):
        return {"state": self._native.state()}

    def __setstate__(self, d):
        text, file, base = d["state"]
        self._native = _railvib.load_state(text, file, base)

    # -- facts ----------------------------------------------------------------------------
    @property
    def is_vehicle(self) -> bool:
        """True for a vehicle (preset or ``[vehicle]`` section)."""
        return self._native.is_vehicle()

    @property
    def info(self) -> dict:
        """DOFs, elements, outputs, harmonics, the continuation range (rad/s), the resolved
        configuration and, for a vehicle, its derived quantities (ω_c3, m_s, x0, W, P, K_p3)."""
        return self._native.info()

    @property
    def config(self) -> dict:
        """The resolved configuration, as the TOML tables it was built from."""
        return self.info["config"]

    def to_toml(self) -> str:
        """The resolved configuration as TOML text (``railvib frc`` reads it back)."""
        return self._native.state()[0]

    def with_set(self, set: Union[Mapping[str, Any], Sequence[str]]) -> "Problem":
        """A copy with ``key=value`` overrides applied (as ``--set``)."""
        text, file, base = self._native.state()
        return Problem(_railvib.load_state(text, file, base, _overrides(set)))

    def __repr__(self) -> str:
        i = self.info
        kind = "vehicle" if self.is_vehicle else "system"
        return (
            f"<railvib.Problem {kind} from {self._native.source()}: {i['dofs']} DOFs, "
            f"{i['elements']} nonlinear elements, H = {i['harmonics']}, "
            f"Ω ∈ [{i['omega_start']:.6g}, {i['omega_end']:.6g}] rad/s>"
        )

    # -- jobs -----------------------------------------------------------------------------
    def frc(
        self,
        *,
        single: bool = False,
        stability: bool = True,
        progress: Union[None, bool, ProgressCallback] = None,
        allow_partial: bool = False,
        title: Optional[str] = None,
    ) -> Curve:
        """Trace the frequency-response curve: every branch (``railvib frc``).

        Parameters
        ----------
        single:
            Trace only the branch that starts at ``omega_start`` (``--single``).
        stability:
            Floquet stability of every point (``--no-stability`` is ``stability=False``):
            fills ``Curve.stable``, ``max_multiplier`` and ``bifurcations``; unstable
            stretches are drawn dashed.
        progress:
            ``None``/``False``: quiet. ``True``: a tqdm bar (``tqdm.auto``) when tqdm is
            installed, else nothing. A callable: called as ``progress(fraction, omega,
            points)`` at most every 50 ms, with ``fraction`` ∈ [0, 1] the share of the Ω
            range covered by the current branch, ``omega`` in rad/s (NaN on the final call)
            and ``points`` the points traced so far. An exception raised by the callback
            stops the run and is re-raised.
        allow_partial:
            When a continuation stops early (step too small, a singular tangent), return
            the curve with ``Curve.failure`` set instead of raising
            :class:`railvib.ContinuationStopped`.
        title:
            Title of the plots (default: the configuration's file stem, or
            ``default vehicle``).

        Returns
        -------
        Curve
            Every output's first-harmonic amplitude, max |x(t)|, Fourier coefficients and
            the stability of every point as numpy arrays, in the row order of ``frc.csv``.

        Raises
        ------
        railvib.BuildError
            The problem cannot be set up (modal analysis, receptance).
        railvib.ContinuationError
            The first point did not converge: no branch at all.
        railvib.ContinuationStopped
            A branch stopped early; ``err.curve`` holds every point computed before.
        railvib.Interrupted
            Ctrl-C (``KeyboardInterrupt``) during the run; ``err.curve`` holds the points
            computed before.

        The interpreter lock is released while the curve is traced.
        """
        if title is None:
            title = _title_of(self._native.source(), self.is_vehicle)
        return _run(
            lambda cb: self._native.frc(single, stability, cb, title),
            Curve,
            progress,
            allow_partial,
        )

    def speed(
        self,
        from_kmh: float,
        to_kmh: float,
        *,
        single: bool = False,
        stability: bool = True,
        progress: Union[None, bool, ProgressCallback] = None,
        allow_partial: bool = False,
        title: Optional[str] = None,
    ) -> Curve:
        """The response over running speed, with every branch and stability
        (``railvib speed --from FROM --to TO``); vehicles only.

        The base frequency is Ω = c·v, with c from ``[vehicle.excitation]`` (2π/λ for a
        track profile of wavelength λ, 1/R for a wheel defect, the force's own frequency
        per speed otherwise). Returns a :class:`Curve` whose ``columns`` hold ``speed_kmh``
        beside ``omega_norm`` and γ, whose ``to_pandas()`` is ``speed.csv``, whose plot has
        km/h on the x axis, and whose ``crossings`` list the speeds where a harmonic of the
        base frequency meets B1–B5 or a surge mode (``speed_kmh``, ``harmonic``, ``mode``,
        ``frequency_hz``, ``excited``). Parameters, errors and interruption as
        :meth:`frc`; a bad speed range raises :class:`railvib.ConfigError`.
        """
        if title is None:
            title = _title_of(self._native.source(), self.is_vehicle)
        return _run(
            lambda cb: self._native.speed(
                float(from_kmh), float(to_kmh), single, stability, cb, title
            ),
            Curve,
            progress,
            allow_partial,
        )

    def continuation(
        self,
        key: str,
        start: float,
        end: float,
        *,
        at: float,
        rad_s: bool = False,
        stability: bool = True,
        progress: Union[None, bool, ProgressCallback] = None,
        allow_partial: bool = False,
        title: Optional[str] = None,
    ) -> ParamCurve:
        """The response at a fixed frequency against any numeric configuration key, from
        ``start`` to ``end``, through its folds, with stability
        (``railvib continue --param KEY=START:END --at AT``).

        ``at`` is ω/ω_c3 for a vehicle (rad/s with ``rad_s=True``) and rad/s for a general
        system. ``key`` is any numeric key (``primary.beta``, ``damping.xi0``, a force
        amplitude, an element coefficient). Returns a :class:`ParamCurve`, whose
        ``to_pandas()`` is ``continue.csv``. Errors and interruption as :meth:`frc`.
        """
        if title is None:
            title = _title_of(self._native.source(), self.is_vehicle)
        return _run(
            lambda cb: self._native.continuation(
                key, float(start), float(end), float(at), rad_s, stability, False, cb, title
            ),
            ParamCurve,
            progress,
            allow_partial,
        )

    def map(
        self,
        speed: Tuple[float, float, int],
        *,
        wavelength: Optional[Tuple[float, float, int]] = None,
        order: Optional[Tuple[int, int]] = None,
        output: Optional[str] = None,
        measure: str = "max",
        jobs: Optional[int] = None,
    ) -> "SpeedMap":
        """An output's amplitude over running speed × wavelength, or × wheel order, with
        the bistable cells marked (``railvib map --speed FROM:TO:N --wavelength FROM:TO:M``
        or ``--order FROM:TO``); vehicles only.

        ``speed`` is ``(from_kmh, to_kmh, n)``; give exactly one of ``wavelength``
        ``(from_m, to_m, m)`` or ``order`` ``(from, to)``. Each row is continued in speed
        with stability, rows in parallel on ``jobs`` threads (all cores by default).
        ``output`` is an output's name (default ``spring1_mid``, else ``spring1``) measured
        by ``measure`` (``max`` for max |x(t)|, ``a1`` for the first harmonic), or an
        engineering quantity in SI units (``coil_stress`` in Pa, ``spring1_force_max`` in
        N, ``carbody_acc_max`` in m/s², ``carbody_wz``, …). Returns a :class:`SpeedMap`
        whose ``to_pandas()`` is ``map.csv``. Bad ranges or names raise
        :class:`railvib.ConfigError`.
        """

        def triple(t):  # (FROM, TO, N) as the CLI's FROM:TO:N, exact decimals
            a, b, n = t
            return f"{float(a)!r}:{float(b)!r}:{int(n)}"

        w = triple(wavelength) if wavelength is not None else None
        o = f"{int(order[0])}:{int(order[1])}" if order is not None else None
        d = self._native.map(triple(speed), w, o, output, measure, jobs)
        return SpeedMap(d)

    def modes(self) -> dict:
        """Natural frequencies and mode shapes (``railvib modes``).

        Returns a dict of numpy arrays: ``omega`` (rad/s, ascending), ``frequency_hz``,
        ``damping_ratio``, ``shapes`` (mass-normalised, one mode per column), the counts
        ``retained`` and ``rigid_body_modes``; for a vehicle also ``omega_norm`` (ω/ω_c3),
        ``label`` and ``energy_share`` (where each mode's kinetic energy sits) and
        ``table1`` (B1–B5 beside the paper's Table 1: name, Hz, ω/ω_c3, paper).
        """
        return self._native.modes()

    def verify(
        self,
        omega: float,
        *,
        rad_s: bool = False,
        from_rest: bool = False,
        steps: Optional[int] = None,
        periods: Optional[int] = None,
    ) -> list:
        """Every harmonic-balance solution at ``omega`` against direct time integration of
        the full model, harmonic by harmonic (``railvib verify --at``).

        ``omega`` is ω/ω_c3 for a vehicle (rad/s with ``rad_s=True``) and rad/s for a
        general system. ``steps`` (≥ 16) is time steps per period, ``periods`` (≥ 2) the
        most periods integrated. Returns one dict per solution: ``omega``, ``branch``,
        ``stable``, ``periods``, ``converged``, ``first_harmonic_error`` (worst relative
        difference of the first-harmonic amplitude) and ``comparisons`` (per output and
        harmonic: HB and time-domain amplitude and phase).
        """
        return json.loads(self._native.verify(omega, rad_s, from_rest, steps, periods))


def _run(call, make, progress, allow_partial):
    """Runs a native job with a progress callback and turns its failure into the right
    exception (or, with ``allow_partial``, into ``result.failure``)."""
    callback = _progress_callback(progress)
    try:
        columns, failure = call(callback)
    finally:
        if hasattr(callback, "close"):
            callback.close()
    result = make(columns)
    if failure is not None:
        kind, message, exc = failure
        result.failure = message
        if kind == "interrupted":
            raise Interrupted(f"a continuation was interrupted: {message}", result) from None
        if kind == "callback" and exc is not None:
            raise exc
        if not allow_partial:
            raise ContinuationStopped(f"a continuation stopped early: {message}", result)
    return result


def _title_of(source: str, vehicle: bool) -> str:
    if source == "<default vehicle>":
        return "default vehicle"
    if source.startswith("<"):
        return ""
    return os.path.splitext(os.path.basename(source))[0]


class _TqdmProgress:
    """A tqdm bar fed by the observer: percent of the current branch, points and Ω."""

    def __init__(self):
        from tqdm.auto import tqdm

        self.bar = tqdm(total=1000, unit="‰", leave=False)
        self.pos = 0

    def __call__(self, fraction, omega, points):
        pos = int(fraction * 1000)
        if pos != self.pos:
            self.bar.n = pos
            self.pos = pos
        if omega == omega:
            self.bar.set_postfix_str(f"Ω = {omega:.6f} rad/s, {points} points", refresh=False)
        self.bar.refresh()

    def close(self):
        self.bar.close()


def _progress_callback(progress):
    if progress is None or progress is False:
        return None
    if progress is True:
        try:
            return _TqdmProgress()
        except ImportError:
            return None
    if callable(progress):
        return progress
    raise TypeError("progress must be None, a bool or a callable(fraction, omega, points)")


def load(
    source: Union[None, str, os.PathLike, Mapping[str, Any]] = None,
    set: Optional[Union[Mapping[str, Any], Sequence[str]]] = None,
    *,
    base: Union[None, str, os.PathLike] = None,
) -> Problem:
    """Load a configuration, as ``railvib frc [CONFIG] --set …`` does.

    ``source`` is a path to a TOML file, a dict with the same structure (numpy arrays and
    scipy.sparse matrices allowed), or ``None`` for the embedded default vehicle. ``set``
    overrides keys, as a dict ``{"primary.beta": 7}`` or a list of ``"key=value"``
    strings; for a vehicle the leading ``vehicle.`` may be left out. Matrix files named in a
    dict are read relative to ``base`` (default: the working directory).

    Raises :class:`railvib.ConfigError` with the CLI's message (file, key, allowed range).
    """
    overrides = _overrides(set)
    if source is None:
        return Problem(_railvib.load_default(overrides))
    if isinstance(source, Mapping):
        base = os.path.abspath(os.fspath(base) if base is not None else os.getcwd())
        return Problem(_railvib.load_dict(_plain(source), "<dict>", base, overrides))
    return Problem(_railvib.load_path(os.fspath(source), overrides))


def Vehicle(
    preset: str = "crh3",
    *,
    beta: Optional[float] = None,
    omega_s: Optional[float] = None,
    alpha: Optional[float] = None,
    xi0: Optional[float] = None,
    spring: Optional[str] = None,
    harmonics: Optional[int] = None,
    omega_norm: Optional[Sequence[float]] = None,
    set: Optional[Union[Mapping[str, Any], Sequence[str]]] = None,
) -> Problem:
    """The paper's vehicle (§2) on a preset, with its dimensionless parameters.

    ``preset``: ``"crh3"`` (default) or ``"paper"``. ``beta`` = K_p3 x0² / (8 K_pz) (paper
    Eq. 3), ``omega_s`` = ω̄/ω_c3 (surge of the primary spring), ``alpha`` = P/W, ``xi0`` the
    modal damping ratio, ``spring`` ``"dispersed"`` or ``"static"``, ``harmonics`` H,
    ``omega_norm = (start, end)`` the range in ω/ω_c3; ``set`` any other key
    (``{"body.mass": 4.2e4}``). The builder derives ω_c3, m_s, x0, W, P and K_p3
    (``Problem.info["vehicle"]``).
    """
    over: dict = {}
    for key, v in [
        ("vehicle.primary.beta", beta),
        ("vehicle.primary.omega_s", omega_s),
        ("vehicle.excitation.alpha", alpha),
        ("vehicle.damping.xi0", xi0),
        ("vehicle.primary.model", spring),
        ("harmonic_balance.harmonics", harmonics),
    ]:
        if v is not None:
            over[key] = v
    if omega_norm is not None:
        lo, hi = omega_norm
        over["continuation.omega_norm_start"] = float(lo)
        over["continuation.omega_norm_end"] = float(hi)
    overrides = [f"{k}={_toml_literal(v)}" for k, v in over.items()] + _overrides(set)
    return Problem(_railvib.load_dict({"preset": preset}, "<vehicle>", os.getcwd(), overrides))


def System(
    M: Any,
    K: Any,
    C: Any = None,
    *,
    modal_damping: Union[None, float, Sequence[float]] = None,
    forces: Sequence[Mapping[str, Any]] = (),
    elements: Sequence[Mapping[str, Any]] = (),
    outputs: Sequence[Mapping[str, Any]] = (),
    harmonics: Optional[int] = None,
    time_samples: Optional[int] = None,
    omega: Optional[Sequence[float]] = None,
    continuation: Optional[Mapping[str, Any]] = None,
    modal: Optional[Mapping[str, Any]] = None,
    set: Optional[Union[Mapping[str, Any], Sequence[str]]] = None,
) -> Problem:
    """A general system ``M ẍ + C ẋ + K x = p(t) − Σ b_l f_l(b_lᵀx, b_lᵀẋ)`` from matrices.

    ``M``, ``K`` and ``C`` are numpy arrays or scipy.sparse matrices (n × n, SI units;
    converted to dense: the solvers are dense). Give ``C`` (a viscous matrix) or
    ``modal_damping`` (one ratio, or one per mode), not both. Each entry of ``forces``,
    ``elements`` and ``outputs`` is a dict with the keys of a ``[[force]]``,
    ``[[nonlinear]]`` and ``[[output]]`` table: ``{"dof": 0, "amplitude": 0.18}``,
    ``{"kind": "cubic", "dofs": [0], "coefficient": 0.1}``, ``{"name": "q", "dof": 0}``.
    ``omega = (start, end)`` in rad/s; ``continuation`` and ``modal`` take any other key of
    those sections. Equivalent to the TOML file with the same matrices inline.
    """
    table: dict = {"system": {"mass": _matrix(M), "stiffness": _matrix(K)}}
    if C is not None:
        table["system"]["damping"] = _matrix(C)
    if modal_damping is not None:
        table["system"]["modal_damping"] = _plain(modal_damping)
    if forces:
        table["force"] = [_plain(f) for f in forces]
    if elements:
        table["nonlinear"] = [_plain(e) for e in elements]
    if outputs:
        table["output"] = [_plain(o) for o in outputs]
    hb: dict = {}
    if harmonics is not None:
        hb["harmonics"] = int(harmonics)
    if time_samples is not None:
        hb["time_samples"] = int(time_samples)
    if hb:
        table["harmonic_balance"] = hb
    cont = dict(_plain(continuation or {}))
    if omega is not None:
        lo, hi = omega
        cont["omega_start"] = float(lo)
        cont["omega_end"] = float(hi)
    table["continuation"] = cont
    if modal:
        table["modal"] = _plain(modal)
    return Problem(_railvib.load_dict(table, "<system>", os.getcwd(), _overrides(set)))
