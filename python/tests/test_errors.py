"""Each kind of error maps to its exception class, with the message the CLI prints."""

import os
import pickle
import signal
import threading

import numpy as np
import pytest

import railvib
from conftest import DUFFING, run_cli

NEGATIVE = """[system]
mass = [[1.0]]
stiffness = [[-1.0]]
modal_damping = 0.01

[[force]]
dof = 0
amplitude = 1.0

[[output]]
name = "q"
dof = 0

[continuation]
omega_start = 0.5
omega_end = 1.5
"""

# One step length only, and two Newton iterations: the corrector fails at the first fold
# and the step cannot shrink (the CLI exits with 2 and keeps the points).
STUCK = {
    "continuation.min_step": 0.02,
    "continuation.step": 0.02,
    "continuation.max_step": 0.02,
    "continuation.newton.max_iterations": 2,
}


def cli_error(*args):
    code, _, err = run_cli("frc", *args, "--out", os.devnull + "-railvib-out", "--quiet")
    lines = [l for l in err.splitlines() if l.startswith("railvib: ")]
    return code, lines


def sets(d):
    out = []
    for k, v in d.items():
        out += ["--set", f"{k}={v}"]
    return out


def test_config_error_message_equals_cli():
    code, lines = cli_error(DUFFING, "--set", "continuation.omega_end=-1")
    assert code == 1
    with pytest.raises(railvib.ConfigError) as e:
        railvib.load(DUFFING, set={"continuation.omega_end": -1})
    assert lines == [f"railvib: error: {e.value}"]
    assert "continuation.omega_end" in str(e.value)
    again = pickle.loads(pickle.dumps(e.value))
    assert type(again) is railvib.ConfigError and str(again) == str(e.value)


def test_missing_file_is_a_config_error(tmp_path):
    missing = tmp_path / "none.toml"
    code, lines = cli_error(missing)
    assert code == 1
    with pytest.raises(railvib.ConfigError) as e:
        railvib.load(missing)
    assert lines == [f"railvib: error: {e.value}"]


def test_bad_vehicle_key_and_dict_key():
    with pytest.raises(railvib.ConfigError, match="primary"):
        railvib.Vehicle(beta=-3.0)
    with pytest.raises(railvib.ConfigError, match="<dict>"):
        railvib.load({"system": {"mass": [[1.0]], "stiffness": [[1.0]]}, "continuation": {"omega_start": 1.0, "omega_end": 2.0}, "bogus": 1})
    with pytest.raises(railvib.ConfigError, match="output"):
        railvib.System(np.eye(2), np.eye(2), outputs=[{"name": "x", "dof": 5}], omega=(0.5, 1.5))


def test_build_error_message_equals_cli(tmp_path):
    f = tmp_path / "negative.toml"
    f.write_text(NEGATIVE)
    code, lines = cli_error(f)
    assert code == 1
    with pytest.raises(railvib.BuildError) as e:
        railvib.load(f).frc()
    assert lines == [f"railvib: error: {e.value}"]
    assert "not positive semi-definite" in str(e.value)
    with pytest.raises(railvib.BuildError):
        railvib.load(f).modes()


def test_continuation_error_when_no_branch_starts():
    # A force of 1e20 on the Duffing example (response ~ (P/γ)^(1/3) ≈ 1e7) is beyond what the
    # robust start's extra iterations and homotopy reach from the linear response: no branch
    # starts (it fails for every amplitude from 1e16 up; 1e12 still starts).
    code, lines = cli_error(DUFFING, "--set", "force.0.amplitude=1e20")
    assert code == 1
    with pytest.raises(railvib.ContinuationError) as e:
        railvib.load(DUFFING, set={"force.0.amplitude": 1e20}).frc()
    assert lines == [f"railvib: error: {e.value}"]
    assert "the first point at 0.5 did not converge" in str(e.value)


def test_stopped_early_keeps_the_points_and_the_message():
    code, lines = cli_error(DUFFING, "--single", "--no-stability", *sets(STUCK))
    assert code == 2
    p = railvib.load(DUFFING, set=STUCK)
    with pytest.raises(railvib.ContinuationStopped) as e:
        p.frc(single=True, stability=False)
    assert lines[0] == f"railvib: {e.value}"
    assert len(e.value.curve) > 10 and e.value.curve.failure
    assert "min_step" in e.value.curve.failure
    c = p.frc(single=True, stability=False, allow_partial=True)
    assert c.failure == e.value.curve.failure
    assert c.branches[0]["stop"]["status"] == "failed"
    # The exception (with its curve) crosses process boundaries.
    again = pickle.loads(pickle.dumps(e.value))
    assert isinstance(again, railvib.ContinuationStopped) and len(again.curve) == len(c)


def test_exceptions_share_a_base():
    for cls in [railvib.ConfigError, railvib.BuildError, railvib.ContinuationError,
                railvib.ContinuationStopped, railvib.PostProcessingError]:
        assert issubclass(cls, railvib.RailvibError)
    assert issubclass(railvib.Interrupted, KeyboardInterrupt)


def slow_problem():
    # The paper preset with a fine step: seconds of tracing, long enough to interrupt.
    return railvib.Vehicle(preset="paper", beta=5.0, omega_norm=(0.95, 1.12),
                           set={"continuation.max_step": 0.001, "continuation.step": 0.001})


def test_ctrl_c_stops_cleanly_keeping_points():
    p = slow_problem()
    started = threading.Event()

    def ctrl_c():
        # SIGINT once the run is under way (its first progress report), as a user's Ctrl-C.
        if started.wait(120):
            os.kill(os.getpid(), signal.SIGINT)

    seen = []

    def progress(f, w, n):
        seen.append(n)
        started.set()

    threading.Thread(target=ctrl_c, daemon=True).start()
    with pytest.raises(railvib.Interrupted) as e:
        p.frc(stability=False, progress=progress)
    c = e.value.curve
    assert len(c) > 0 and seen, "points were traced before the interrupt"
    assert c.failure.startswith("interrupted")
    # Finite, converged data only: every kept point has a small residual.
    assert np.isfinite(c.omega).all() and (c.residual < 1e-6).all()
    assert any(b["stop"]["status"] == "failed" for b in c.branches) or c.failure == "interrupted"


def test_callback_exception_stops_the_run():
    class Stop(Exception):
        pass

    def cb(f, w, n):
        raise Stop("enough")

    with pytest.raises(Stop, match="enough"):
        slow_problem().frc(stability=False, progress=cb)
