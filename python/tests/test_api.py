"""The rest of the API: verify, plots, progress, the released interpreter lock, docs."""

import threading
import time

import numpy as np
import pytest

import railvib
from conftest import DUFFING, assert_identical, read_csv, run_cli


def test_verify_matches_cli(tmp_path):
    out = tmp_path / "out"
    code, _, err = run_cli("verify", DUFFING, "--at", "1.2", "--out", out, "--quiet")
    assert code == 0, err
    _, cols = read_csv(out / "verify.csv")
    res = railvib.load(DUFFING).verify(1.2)
    assert len(res) == len(set(cols["solution"])) == 3, "three solutions at Ω = 1.2 (two folds)"
    # The CLI's CSV keeps the harmonics above 1e-6 of the largest; pick the same rows.
    rows = []
    for s in res:
        top = max(c["hb_amplitude"] for c in s["comparisons"])
        rows += [c for c in s["comparisons"] if c["harmonic"] == 0 or c["hb_amplitude"] >= 1e-6 * top]
    for k in ["hb_amplitude", "td_amplitude", "hb_phase", "td_phase", "difference"]:
        assert_identical([r[k] for r in rows], cols[k], k)


def test_verify_range_error():
    with pytest.raises(railvib.ConfigError, match="outside the continuation range"):
        railvib.load(DUFFING).verify(5.0)


def test_plot_draws_the_png_series(duffing_curve, default_curve):
    mpl = pytest.importorskip("matplotlib")
    mpl.use("Agg")
    c = duffing_curve
    fig = c.figures[0]
    ax = c.plot()
    lines = ax.get_lines()
    assert len(lines) == len(fig["series"])
    dashed = sum(1 for l in lines if l.get_linestyle() == "--")
    assert dashed == sum(s["dashed"] for s in fig["series"])
    assert dashed > 0, "the Duffing curve is unstable between its folds"
    folds = [m for m in fig["markers"] if m["shape"] == "circle"][0]
    assert len(folds["x"]) == int(c.fold.sum()) == 2
    # The plotted points are the rows of frc.csv: q_a1 against Ω.
    x = np.concatenate([s["x"] for s in fig["series"]])
    y = np.concatenate([s["y"] for s in fig["series"]])
    assert set(zip(x, y)) == set(zip(c.omega, c.amplitude["q"]))
    # A vehicle: γ_c and γ_b against ω/ω_c3.
    v = default_curve
    ax1 = v.plot()
    assert ax1.get_xlabel() == "ω / ω_c3" and ax1.get_ylabel().startswith("γ_c")
    x = np.concatenate([s["x"] for s in v.figures[0]["series"]])
    assert set(x) == set(v.columns["omega_norm"])
    ax2 = v.plot(panel=1, label="bogie", color="k")
    assert ax2.get_ylabel().startswith("γ_b")


def test_to_pandas_branches_and_bifurcations(default_curve, duffing_curve):
    c = default_curve
    df = c.to_pandas()
    assert len(df) == len(c) and df["branch"].max() == len(c.branches) - 1
    for b, br in enumerate(c.branches):
        assert c.omega[c.branch_slice(b)].size == br["points"]
    assert all(x["label"] in {"fold", "branch_point", "period_doubling", "neimark_sacker"} for x in c.bifurcations)
    assert c.record["problem"]["harmonics"] == 5
    d = duffing_curve
    assert [round(f["omega"], 12) for f in d.folds] == [round(w, 12) for w in d.omega[d.fold]]


def test_progress_callback_is_called():
    calls = []
    railvib.load(DUFFING).frc(stability=False, progress=lambda f, w, n: calls.append((f, w, n)))
    assert calls, "called at least once (the final call)"
    assert all(0.0 <= f <= 1.0 for f, _, _ in calls)
    assert calls[-1][0] == 1.0


def test_progress_tqdm_bar_runs():
    pytest.importorskip("tqdm")
    c = railvib.load(DUFFING).frc(stability=False, progress=True)
    assert len(c) > 0


def test_the_interpreter_runs_during_a_curve():
    # The default vehicle's curve (about a second): long enough for a ticker that runs every
    # 10 ms to tick many times, whatever the machine.
    p = railvib.load(None)
    done = threading.Event()
    ticks = 0

    def work():
        p.frc(stability=False)
        done.set()

    t = threading.Thread(target=work)
    t0 = time.perf_counter()
    t.start()
    while not done.wait(0.01):
        ticks += 1
    t.join()
    wall = time.perf_counter() - t0
    # Held for the whole run, the lock would keep this thread from waking until the curve is
    # done (no tick at all); released, it ticks every 10 ms or so.
    assert wall > 0.1 and ticks >= 3, (wall, ticks)


def test_help_and_docstrings():
    doc = railvib.Problem.frc.__doc__
    for word in ["single", "stability", "progress", "Curve", "ContinuationStopped", "Interrupted"]:
        assert word in doc
    assert "numpy" in railvib.System.__doc__ and "scipy.sparse" in railvib.System.__doc__
    assert "ω_c3" in railvib.Vehicle.__doc__


def test_vehicle_parameters_reach_the_model():
    a = railvib.Vehicle(preset="paper", beta=5.0, xi0=0.002, omega_s=1.0, omega_norm=(0.97, 1.05))
    v = a.config["vehicle"]
    assert v["primary"]["beta"] == 5.0 and v["damping"]["xi0"] == 0.002 and v["primary"]["omega_s"] == 1.0
    i = a.info
    w = i["vehicle"]["derived"]["omega_c3_rad_s"]
    # The builder multiplies the normalised range by ω_c3 (config::vehicle::continuation_from).
    assert i["omega_start"] == 0.97 * w and i["omega_end"] == 1.05 * w
