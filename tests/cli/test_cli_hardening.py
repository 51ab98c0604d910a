"""The CLI under bad input and bad output locations (issue 15): one line, exit 2, before any
simulation; complete result sets; the reporting rough edges a new user hits."""

from __future__ import annotations

import errno
import json
import math
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import umsctl.simulation.runner as runner
from umsctl.__main__ import main
from umsctl.simulation import output_dir

ROOT = Path(__file__).resolve().parents[2]
CARTPOLE = str(ROOT / "sims" / "cartpole.toml")
PAPER = str(ROOT / "sims" / "paper_regulation.toml")


def one_line_error(capsys, argv, needle: str = "") -> str:
    assert main(argv) == 2
    captured = capsys.readouterr()
    err = captured.err
    assert err.count("\n") == 1 and err.startswith("umsctl: error: "), err
    assert needle in err, err
    return err


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if a controller is simulated (the output check must come first)."""
    def refuse(*args, **kwargs):
        raise AssertionError("simulated before checking --out")
    monkeypatch.setattr(runner, "run_controller", refuse)


# -- output locations ------------------------------------------------------------------------
def test_out_that_is_a_file_or_below_one_fails_before_simulating(capsys, tmp_path, no_simulation):
    a_file = tmp_path / "a_file"
    a_file.write_text("keep me")
    one_line_error(capsys, ["simulate", CARTPOLE, "--out", str(a_file)], f"--out {a_file}: is a file")
    one_line_error(capsys, ["compare", CARTPOLE, "--out", str(a_file / "sub")], f"{a_file} is a file")
    assert a_file.read_text() == "keep me"


def test_out_not_writable_fails_before_simulating(capsys, tmp_path, monkeypatch, no_simulation):
    original = Path.mkdir

    def denied(self, *args, **kwargs):          # as root, permissions cannot deny it
        if self.parent == tmp_path / "ro":
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(self))
        return original(self, *args, **kwargs)
    monkeypatch.setattr(Path, "mkdir", denied)
    one_line_error(capsys, ["simulate", CARTPOLE, "--out", str(tmp_path / "ro")],
                   f"--out {tmp_path / 'ro'}: cannot write there: Permission denied")


def test_full_disk_is_one_line_naming_the_file(capsys, tmp_path, monkeypatch):
    def full(path, write, binary=False):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    monkeypatch.setattr(output_dir, "atomic_write", full)
    one_line_error(capsys, ["simulate", CARTPOLE, "--controller", "LQR", "--t-final", "0.05",
                            "--out", str(tmp_path / "res")],
                   f"cannot write {tmp_path / 'res' / 'LQR.csv'}: No space left on device [errno 28]")
    assert os.listdir(tmp_path / "res") == []


def test_interrupt_during_the_figures_keeps_the_previous_set(capsys, tmp_path, monkeypatch):
    out = tmp_path / "res"
    assert main(["compare", CARTPOLE, "--t-final", "0.05", "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert {"LQR.csv", "metrics.json", "fig02_error_cart.png"} <= set(before)
    import umsctl.simulation.figures as figures
    calls = []
    original = figures._figure

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:            # Ctrl-C while the second figure is drawn
            raise KeyboardInterrupt
        return original(*args, **kwargs)
    monkeypatch.setattr(figures, "_figure", interrupted)
    assert main(["compare", CARTPOLE, "--t-final", "0.08", "--out", str(out)]) == 130
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before      # staging removed too
    manifest = json.loads(before["metrics.json"])
    assert sorted(Path(p).name for p in manifest["files"]) == sorted(before)


# -- labels ------------------------------------------------------------------------------------
def _scenario(tmp_path, extra: str = "", label: str = "LQR", sim: str = "t_final = 0.05\noutput_rate = 200") -> str:
    text = (f'[plant]\nmodel = "cartpole"\ncoordinates = "joint"\n[initial]\nstate = [0, 0, 0.1, 0]\n'
            f'[reference]\nkind = "regulation"\nstate = [0, 0, 0, 0]\n'
            f'[simulation]\n{sim}\n'
            f'[[controller]]\ntype = "lqr"\nlabel = {json.dumps(label)}\n{extra}')
    path = tmp_path / "s.toml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("label", ["../../../x", "/tmp/x", "sub/dir/x", ".hidden", "a b", "", "x" * 65,
                                   "con\x00trol"])
def test_unsafe_labels_are_refused_naming_file_and_label(capsys, tmp_path, label):
    path = _scenario(tmp_path, label=label)
    one_line_error(capsys, ["simulate", path, "--out", str(tmp_path / "res")], f"{path}: controller[0].label")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]    # nothing written anywhere


def test_labels_that_differ_only_in_case_are_one_file(capsys, tmp_path):
    path = _scenario(tmp_path, extra='[[controller]]\ntype = "pd"\nlabel = "lqr"\n')
    one_line_error(capsys, ["simulate", path], "unique (ignoring case")


# -- gains, numbers, work limits -------------------------------------------------------------
def test_gain_given_as_a_string_names_file_controller_and_key(capsys, tmp_path):
    path = _scenario(tmp_path, extra='[controller.gains]\nR = "abc"\n')
    one_line_error(capsys, ["simulate", path], f"{path}: controller[0] ('LQR').gains.R must be a number")


def test_gain_string_with_pi_is_a_number(capsys, tmp_path):
    path = _scenario(tmp_path, extra='[controller.gains]\nQ = [10, 1, "10*pi*pi", 1]\nR = "pi/31.4159"\n')
    assert main(["simulate", path, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["results"][0]["diverged"] is False


@pytest.mark.parametrize("sim,needle", [
    ("t_final = 1e9", "1e+12 samples, more than the limit of 1,000,000"),
    ("t_final = 0.05\noutput_rate = 1e9", "more than the limit of 1,000,000"),
    ("t_final = 0.05\ncontrol_rate = 1e10", "control samples, more than the limit of 1,000,000"),
    ('t_final = 0.05\nintegrator = "rk4"\ndt = 1e-12', "integrator steps (rk4), more than the limit of 100,000,000"),
    ('t_final = 0.05\nintegrator = "etd2"\ndt = 1e-12', "integrator steps (etd2), more than the limit of 100,000,000"),
    ('t_final = 0.05\nintegrator = "etd2"\njacobian_every = 0', "jacobian_every must be > 0"),
    ("t_final = 0.05\nmax_step = 1e-300", "t_final / max_step = 0.05 s / 1e-300 s asks for 5e+298 integrator steps"),
    ("t_final = 0.05\noutput_rate = 1", "must be >= 1/t_final = 20 Hz"),
    ("t_final = 1" + "0" * 400, "t_final must be a number within range"),
])
def test_work_beyond_the_limits_is_refused_at_once(capsys, tmp_path, sim, needle):
    one_line_error(capsys, ["simulate", _scenario(tmp_path, sim=sim)], needle)


def test_t_final_override_is_bounded_too(capsys, no_simulation):
    one_line_error(capsys, ["simulate", CARTPOLE, "--t-final", "1e9"], "--t-final 1e+09: t_final * output_rate")


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.one_of(st.integers(min_value=-10 ** 400, max_value=10 ** 400),
                          st.floats(allow_nan=True, allow_infinity=True),
                          st.sampled_from(["pi", "-pi/2", "1e400", "-1e999", "10**400", "9" * 400])),
                min_size=1, max_size=9))
def test_any_numbers_in_at_give_a_result_or_one_line(capsys, values):
    text = ",".join(str(v) for v in values)
    status = main(["linearize", "cartpole", f"--at={text}", "--json"])
    captured = capsys.readouterr()
    if status == 0:
        record = json.loads(captured.out)
        assert np.all(np.isfinite(record["A"])) and len(values) in (2, 4)
    else:
        assert status == 2 and captured.err.count("\n") == 1 and captured.err.startswith("umsctl: error:")


# -- reporting ---------------------------------------------------------------------------------
def test_compare_without_out_says_no_figures_were_written(capsys):
    assert main(["compare", CARTPOLE, "--t-final", "0.05"]) == 0
    assert "no files written" in capsys.readouterr().err


def test_help_is_no_leaked_docstring():
    r = subprocess.run([sys.executable, "-m", "umsctl", "--help"], capture_output=True, text=True, cwd=ROOT,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.returncode == 0
    assert "run_*" not in r.stdout and "argparse" not in r.stdout and "underactuated" in r.stdout


def test_negative_at_values_are_values_not_options(capsys):
    assert main(["linearize", "cartpole", "--at", "-0.5,0,-pi/8,0", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(record["x0"], [-0.5, 0.0, -math.pi / 8, 0.0])


@pytest.mark.parametrize("argv", [["simulate"], ["linearize"], ["nope"], ["modes", "sflfjm", "--n-modes", "x"],
                                  ["simulate", CARTPOLE, "--bogus"]])
def test_argparse_errors_are_one_line_exit_2(capsys, argv):
    with pytest.raises(SystemExit) as info:
        main(argv)
    captured = capsys.readouterr()
    assert info.value.code == 2 and captured.out == ""
    assert captured.err.count("\n") == 1 and captured.err.startswith("umsctl: error: "), captured.err


def test_runtime_warnings_never_add_lines_to_an_error(capsys, monkeypatch):
    import umsctl.cli as cli
    from umsctl.exceptions import ParameterError

    def warns_then_fails(args):
        with np.errstate(all="warn"):
            np.array([1.0]) / np.array([0.0])          # RuntimeWarning: divide by zero
        warnings.warn("overflow encountered", RuntimeWarning, stacklevel=2)
        raise ParameterError("the one line")
    monkeypatch.setattr(cli, "run_modes", warns_then_fails)
    one_line_error(capsys, ["modes", "sflfjm"], "the one line")


def test_warnings_of_a_successful_command_are_one_line_each(capsys):
    assert main(["linearize", "sflfjm", "--at", "1,0,0,0,0,0,0,0", "--json"]) == 0
    captured = capsys.readouterr()
    record = json.loads(captured.out)
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("umsctl: warning: x0 is not an equilibrium")
    assert record["equilibrium"] is False


def test_linearize_json_states_inputs_and_equilibrium(capsys):
    assert main(["linearize", "sflfjm", "--json"]) == 0
    captured = capsys.readouterr()
    record = json.loads(captured.out)
    assert captured.err == ""
    np.testing.assert_allclose(record["x0"], [math.pi / 2, 0, math.pi / 4, 0, 0, 0, 0, 0])
    assert record["inputs"] == ["theta_J"] and record["input_units"] == ["N m"] and record["tau0"] == [0.0]
    assert record["equilibrium"] is True and record["equilibrium_residual"] < 1e-12
    # q_r = 1 with theta_L = 0 twists the spring: the torque on theta_J cannot hold theta_L
    assert main(["linearize", "sflfjm", "--at", "1,0,0,0,0,0,0,0", "--json"]) == 0
    off = json.loads(capsys.readouterr().out)
    assert off["equilibrium"] is False and 1e-5 < off["equilibrium_residual"] < 1.0   # measured 3.3e-4


def test_linearize_names_the_torque_that_would_hold_the_point(capsys):
    """Pendubot with link 2 upright and link 1 tilted: held by a torque on joint 1 alone, which
    is dV/dq1 of the potential energy (Pinocchio's, by central differences: an independent path)."""
    import pinocchio as pin

    from umsctl.plant import load_plant

    assert main(["linearize", "pendubot", "--at", "0.3,0,-0.3,0", "--json"]) == 0
    captured = capsys.readouterr()
    record = json.loads(captured.out)
    assert record["equilibrium"] is False and "the torque that best holds q is" in captured.err
    model = load_plant("pendubot").model
    data = model.createData()
    q, h = np.array([0.3, -0.3]), 1e-6
    dV = [(pin.computePotentialEnergy(model, data, q + h * e) - pin.computePotentialEnergy(model, data, q - h * e))
          / (2 * h) for e in np.eye(2)]
    assert abs(dV[1]) < 1e-8                          # joint 2 needs no torque: link 2 is upright
    assert record["holding_tau"][0] == pytest.approx(dV[0], rel=1e-7)


def test_json_object_is_metrics_json_with_format_and_files(capsys, tmp_path):
    out = tmp_path / "res"
    assert main(["simulate", PAPER, "--controller", "LQR", "--t-final", "0.05", "--out", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    stored = json.loads((out / "metrics.json").read_text())
    for record in (printed, stored):
        assert record["format"] == "umsctl-results-2"
        assert sorted(Path(p).name for p in record["files"]) == sorted(p.name for p in out.iterdir())
    assert {k: v for k, v in printed.items() if k != "results"} == {k: v for k, v in stored.items() if k != "results"}


def test_animation_frames_are_bounded_before_simulating(capsys, tmp_path, no_simulation):
    one_line_error(capsys, ["simulate", CARTPOLE, "--html", str(tmp_path / "a.html"), "--fps", "1e12"],
                   "frames, more than the limit of 100,000")
    one_line_error(capsys, ["simulate", CARTPOLE, "--html", str(tmp_path / "no" / "a.html")],
                   f"folder {tmp_path / 'no'} does not exist")


@pytest.mark.slow
def test_sigkill_during_a_run_leaves_the_old_set_and_the_next_run_cleans_up(capsys, tmp_path):
    import signal
    import time

    out = tmp_path / "res"
    assert main(["simulate", CARTPOLE, "--controller", "LQR", "--t-final", "0.05", "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    proc = subprocess.Popen([sys.executable, "-m", "umsctl", "simulate", CARTPOLE, "--out", str(out)],
                            cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)},
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while not list(out.glob(".umsctl-staging-*")) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)                                   # somewhere in the simulation or the writing
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    assert main(["simulate", CARTPOLE, "--controller", "LQR", "--t-final", "0.05", "--out", str(out)]) == 0
    assert not list(out.glob(".*"))                   # the killed run's staging is gone
